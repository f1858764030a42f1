"""The worked example of docs/adding-a-sampler.md: a sampler added as one file plus one entry."""

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings, strategies as st

import sparsescan as ss
from sparsescan.budget import budget
from sparsescan.cli import main
from sparsescan.container import pack_frame, unpack_frame
from sparsescan.options import options_table
from sparsescan.sampling.jittered import cell_edges


def scene(shape=(60, 80)):
    return ss.scene_from_array(np.random.default_rng(0).random(shape))


@settings(max_examples=40, deadline=None)
@given(height=st.integers(1, 90), width=st.integers(1, 90), ratio=st.floats(0.01, 0.99), seed=st.integers(0, 99))
def test_one_sample_in_every_cell(height, width, ratio, seed):
    acq = ss.sample(scene((height, width)), "jittered", ratio=ratio, rng=seed)
    step = np.sqrt(1 / ratio)
    rows_edges, cols_edges = cell_edges(height, step), cell_edges(width, step)
    rows, cols = np.divmod(acq.indices, width)
    cell = (np.searchsorted(rows_edges, rows, side="right") - 1) * (cols_edges.size - 1) \
        + np.searchsorted(cols_edges, cols, side="right") - 1
    assert np.array_equal(cell, np.arange((rows_edges.size - 1) * (cols_edges.size - 1)))
    assert np.unique(acq.indices).size == acq.samples


def test_the_example_works_everywhere_the_entry_reaches():
    aloe = scene((120, 160))
    acq = ss.sample(aloe, "jittered", ratio=0.1, rng=1)
    assert abs(acq.ratio_achieved - 0.1) < 0.01 and acq.pattern_bits == aloe.size
    assert not np.array_equal(acq.indices, ss.sample(aloe, "jittered", ratio=0.1, rng=2).indices)
    assert budget("jittered", chi=0.25).ratio == pytest.approx(0.125)  # irregular: eq. 17
    frame = unpack_frame(pack_frame(acq))
    assert np.array_equal(np.sort(frame.indices), np.sort(acq.indices))
    result = CliRunner().invoke(main, ["sample", "--sampler", "jittered", "--ratio", "0.1", "--json"])
    assert result.exit_code == 0 and '"sampler": "jittered"' in result.output
    refused = CliRunner().invoke(main, ["sample", "--sampler", "jittered", "--ratio", "0.1", "--k", "8"])
    assert refused.exit_code == 2 and "--k is not an option of sampler 'jittered'" in refused.output
    spec = ss.experiments.SamplerSpec("jittered")
    assert spec.memory_model == "irregular" and not spec.deterministic
    seeded = CliRunner().invoke(main, ["sample", "--sampler", "jittered", "--ratio", "0.1", "--seed", "3", "--json"])
    assert seeded.exit_code == 0, seeded.output
    # The loop's way: the record checked once, then entry.run frame after frame.
    entry = ss.SAMPLERS["jittered"]
    record = entry.options_from({"ratio": 0.1})
    looped = [entry.run(ss.SimulatedLidar(aloe), record, seed) for seed in (1, 2)]
    assert np.array_equal(looped[0].indices, acq.indices) and not np.array_equal(looped[1].indices, acq.indices)
    assert "ratio" in str(entry.signature()) and "| `ratio` | required |" in options_table(entry.options)
