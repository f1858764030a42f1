"""The sampler and reconstructor registries: one entry holds every fact, and everything reads it."""

import dataclasses
import importlib
import pkgutil
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings, strategies as st

import sparsescan as ss
from sparsescan.budget import budget, memory_model_of
from sparsescan.cli import main
from sparsescan.container import pack_frame, unpack_frame
from sparsescan.commands.common import RECONSTRUCTOR_OPTIONS, SAMPLER_OPTIONS
from sparsescan.experiments.spec_axes import SamplerSpec
from sparsescan.experiments.spec_fields import SpecError
from sparsescan.options import OptionError, OptionsRecord
from sparsescan.reconstruct.registry import RECONSTRUCTORS
from sparsescan.sampling.registry import SAMPLERS, KnnOptions, Sampler, register
from sparsescan.sensor import SimulatedLidar


def small_scene():
    depth = ss.load_scene("synthetic/planes?seed=1&shape=48x64").depth
    return ss.scene_from_array(depth, color=np.dstack([depth, 1 - depth, depth ** 2]))


def small_options(name, extra_ratio=0.05):
    """Options that make every sampler run quickly on ``small_scene``."""
    options = {"pilot_ratio": 0.1, "extra_ratio": extra_ratio} if name == "knn-additive" else {"ratio": 0.2}
    if name.startswith("twostage"):
        options["reconstructor"] = "nearest"
    return options


@pytest.mark.parametrize("name", sorted(SAMPLERS))
def test_every_entry_agrees_with_what_its_sampler_returns(name):
    entry = SAMPLERS[name]
    options = small_options(name)
    scene = small_scene()
    acq = ss.sample(scene, name, rng=2, **options)
    assert acq.sampler == name and acq.pattern_kind == entry.pattern_kind
    assert memory_model_of(name) == entry.memory_model
    again = ss.sample(scene, name, rng=3, **options)
    # A sampler that draws at random says so; one that does not gives one pattern whatever the seed.
    assert entry.randomised or np.array_equal(acq.indices, again.indices)
    assert issubclass(entry.options, OptionsRecord) and dataclasses.is_dataclass(entry.options)
    # The container rebuilds every pattern's positions from the entry (its layout, or the N-bit map).
    frame = unpack_frame(pack_frame(acq))
    assert np.array_equal(np.sort(frame.indices), np.sort(acq.indices))


def test_knn_streaming_memory_model_and_budget_come_from_its_entry():
    assert SamplerSpec("knn-streaming").memory_model == "knn" == SAMPLERS["knn-streaming"].memory_model
    assert budget("knn-streaming", chi=0.25).ratio == pytest.approx(budget("knn", chi=0.25).ratio)
    assert SamplerSpec("grid").deterministic and not SamplerSpec("knn-streaming").deterministic


def test_options_records_are_frozen_and_name_the_bad_field():
    record = KnnOptions(ratio=0.2, k=8)
    assert record.neighbourhood == "8nn"
    with pytest.raises(dataclasses.FrozenInstanceError):
        record.k = 4
    for bad, field in ((dict(ratio=1.5), "ratio"), (dict(ratio=0.2, k=5), "k"),
                       (dict(ratio=0.2, draw="best"), "draw"), (dict(ratio=0.2, iterations=0), "iterations"),
                       (dict(ratio=0.2, k=8, neighbourhood="square"), "neighbourhood")):
        with pytest.raises(ValueError, match=field):
            KnnOptions(**bad)
    for value in ("0.2", float("nan"), True, None):  # no finite real: the message still says the range
        with pytest.raises(ValueError, match=r"ratio must be a finite real number in \(0, 1\); got"):
            KnnOptions(ratio=value)


def test_an_option_a_sampler_does_not_take_is_refused_in_python_and_specs():
    with pytest.raises(ValueError, match="sampler 'grid' does not take alpha, k"):
        ss.sample(small_scene(), "grid", ratio=0.2, k=8, alpha=0.3)
    with pytest.raises(SpecError, match="does not take k"):
        ss.experiments.ExperimentSpec(name="x", scenes=("synthetic/planes",),
                                      samplers=(SamplerSpec("grid", params={"k": 8}),),
                                      budgets=(ss.experiments.Budget("xi", 0.1),),
                                      reconstructors=(ss.experiments.ReconstructorSpec("linear"),))


def test_cli_refuses_an_option_the_sampler_does_not_take():
    result = CliRunner().invoke(main, ["sample", "--sampler", "grid", "--ratio", "0.2", "--k", "8", "--alpha", "0.3"])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "--k, --alpha are not options of sampler 'grid'" in result.output
    result = CliRunner().invoke(main, ["run", "--sampler", "grid", "--ratio", "0.2", "--reconstructor", "linear",
                                       "--epsilon", "0.01"])
    assert result.exit_code == 2 and "--epsilon is not an option of reconstructor 'linear'" in result.output


def test_every_library_option_is_reachable_from_the_cli():
    flags = {option.name for option in SAMPLER_OPTIONS} | {"ratio", "pilot_ratio"}
    for entry in SAMPLERS.values():
        for item in dataclasses.fields(entry.options):
            assert item.name in flags or item.metadata["cli"] is False, (entry.name, item.name)
    flags = {option.name for option in RECONSTRUCTOR_OPTIONS}
    for entry in RECONSTRUCTORS.values():
        for item in dataclasses.fields(entry.options):
            assert item.name in flags or item.metadata["cli"] is False, (entry.name, item.name)
    help_text = CliRunner().invoke(main, ["run", "--help"], terminal_width=200).output
    for flag in ("--engine", "--solver", "--draw", "--neighbourhood", "--tau", "--mode", "--epsilon", "--lambda1"):
        assert flag in help_text
    for name in list(SAMPLERS) + list(RECONSTRUCTORS):
        assert name in help_text


def test_cli_options_reach_the_library():
    result = CliRunner().invoke(main, ["sample", "--sampler", "knn", "--ratio", "0.2", "--engine", "numpy",
                                       "--solver", "bisection", "--draw", "deterministic", "--json"])
    assert result.exit_code == 0, result.output
    assert '"engine": "numpy"' in result.output
    result = CliRunner().invoke(main, ["sample", "--sampler", "knn", "--ratio", "0.2", "--representatives",
                                       "deterministic", "--json"])
    assert result.exit_code == 0 and "--representatives is deprecated" in result.output


def test_timing_takes_the_generated_options_without_declaring_its_own():
    result = CliRunner().invoke(main, ["timing", "--sampler", "grid", "--sampler", "knn", "--k", "8", "--json"])
    assert result.exit_code == 0, result.output
    result = CliRunner().invoke(main, ["timing", "--sampler", "grid", "--k", "8"])
    assert result.exit_code == 2 and "--k is not an option of any sampler chosen" in result.output


def test_a_new_sampler_is_one_entry():
    from sparsescan.sampling.grid import GridOptions, grid_layout
    from sparsescan.sampling.sampler import declares

    def keyword_function(lidar, *, ratio):
        raise AssertionError("never called")

    with pytest.raises(TypeError, match=r"function must take \(lidar, options record, rng\)"):
        Sampler("grid-copy", keyword_function, GridOptions, "none", "grid", False, help="A copy.", layout=grid_layout)

    @declares("grid-copy", GridOptions, pattern_kind="none", memory_model="grid", randomised=False,
              layout=grid_layout, help="A copy.")
    def entry(lidar, options, rng):
        return SAMPLERS["grid"].function(lidar, options, rng)

    assert isinstance(entry, Sampler) and entry.label == "grid-copy"

    @declares("grid-acquisition", GridOptions, pattern_kind="none", memory_model="grid", randomised=False,
              layout=grid_layout, help="Returns what Sampler.run builds.")
    def returns_an_acquisition(lidar, options, rng):
        return SAMPLERS["grid"].run(lidar, options, rng)

    with pytest.raises(TypeError, match="must return a SamplerResult .* got Acquisition"):
        returns_an_acquisition.run(SimulatedLidar(small_scene()), GridOptions(ratio=0.1))
    register(entry)
    try:
        assert memory_model_of("grid-copy") == "grid"
        acq = ss.sample(small_scene(), "grid-copy", ratio=0.1)
        assert acq.samples == ss.sample(small_scene(), "grid", ratio=0.1).samples
        with pytest.raises(ValueError, match="already registered"):
            register(entry)
    finally:
        del SAMPLERS["grid-copy"]


def test_reconstruct_is_callable_twice_after_importing_every_submodule():
    code = """
import importlib, pkgutil
import sparsescan
for module in pkgutil.walk_packages(sparsescan.__path__, "sparsescan."):
    if module.name != "sparsescan.__main__":
        importlib.import_module(module.name)
scene = sparsescan.load_scene("synthetic/planes?seed=1&shape=32x40")
acq = sparsescan.sample(scene, "grid", ratio=0.2)
first = sparsescan.reconstruct(acq, method="linear")[0]
second = sparsescan.reconstruct(acq, method="nearest")[0]
import sparsescan.reconstruct as module
third = module.reconstruct(acq, method="linear")[0]
assert module.METHODS and (first == third).all() and second.shape == (32, 40)
print("ok")
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr


def test_reconstructor_entries_run_through_reconstruct():
    acq = ss.sample(small_scene(), "grid", ratio=0.2)
    for name, entry in RECONSTRUCTORS.items():
        options = {"max_iterations": 2} if entry.iterative else {}
        depth, info = ss.reconstruct(acq, method=name, **options)
        assert depth.shape == acq.shape and np.isfinite(depth).all()
    with pytest.raises(TypeError, match="reconstructor 'linear' does not take tol"):
        ss.reconstruct(acq, method="linear", tol=0.1)
    with pytest.raises(ValueError, match="tol must be in"):
        ss.reconstruct(acq, method="l1-tv2", tol=2.0)


def test_nothing_else_lists_the_samplers():
    # Every module but the registry names a sampler only by reading it.
    sources = []
    for module in pkgutil.walk_packages(ss.__path__, "sparsescan."):
        if module.name in ("sparsescan.sampling.registry", "sparsescan.__main__"):
            continue
        spec = importlib.util.find_spec(module.name)
        if spec and spec.origin and spec.origin.endswith(".py"):
            sources.append((module.name, open(spec.origin, encoding="utf-8").read()))
    listing = '"knn-additive", "knn-streaming"'
    assert not [name for name, text in sources if listing in text]


@settings(max_examples=60, deadline=None)
@given(value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5), st.booleans(),
                       st.text(max_size=3), st.none()))
def test_a_fraction_field_accepts_exactly_the_open_unit_interval(value):
    inside = (isinstance(value, (int, float)) and not isinstance(value, bool)
              and np.isfinite(value) and 0 < value < 1)
    if inside:
        assert KnnOptions(ratio=value).ratio == float(value)
    else:
        with pytest.raises(ValueError, match="ratio"):
            KnnOptions(ratio=value)


def test_option_errors_are_both_value_and_type_errors():
    with pytest.raises(OptionError):
        SAMPLERS["grid"].options_from({"ratio": 0.2, "k": 4})
    with pytest.raises(OptionError, match="needs ratio"):
        SAMPLERS["grid"].options_from({})
    assert issubclass(OptionError, ValueError) and issubclass(OptionError, TypeError)


def test_records_are_checked_on_every_call_and_keep_their_own_kwargs():
    entry = SAMPLERS["knn"]
    first = entry.options_from({"ratio": 0.2, "k": 8})
    # The same plain values give the record made the first time (frozen, checked then).
    assert entry.options_from({"ratio": 0.2, "k": 8}) is first
    kwargs = first.as_kwargs()
    kwargs["ratio"] = 0.9  # the caller's dict is its own
    assert first.as_kwargs()["ratio"] == 0.2
    entry.options_from({"ratio": 0.2, "iterations": 1})
    with pytest.raises(ValueError, match="iterations"):
        entry.options_from({"ratio": 0.2, "iterations": True})
    for _ in range(2):
        with pytest.raises(ValueError, match="ratio"):
            entry.options_from({"ratio": 1.5})


def test_a_record_is_reused_only_for_the_same_plain_values_of_the_same_types():
    entry = SAMPLERS["knn"]
    record = entry.options_from({"ratio": 0.2, "alpha": 0.5})
    assert entry.options_from({"ratio": 0.2, "alpha": 0.5}) is record
    # numpy's float equals 0.2 but is not a plain float: checked anew, the same values.
    other = entry.options_from({"ratio": np.float64(0.2), "alpha": 0.5})
    assert other is not record and other == record
    assert entry.options_from({"ratio": 0.2, "k": 4}) is not entry.options_from({"ratio": 0.2, "k": 4.0})
    # A float by its bits: -0.0 and 0.0 are told apart (both refused for a ratio, on every call).
    for value in (0.0, -0.0, 0.0):
        with pytest.raises(ValueError, match="ratio"):
            entry.options_from({"ratio": value})
    with pytest.raises(ValueError, match="iterations"):
        entry.options_from({"ratio": 0.2, "iterations": True})
    assert entry.options_from({"ratio": 0.2, "iterations": 1}).iterations == 1


def test_a_deprecated_option_name_warns_on_every_call_not_only_the_first():
    entry = SAMPLERS["knn"]
    for _ in range(2):
        with pytest.warns(DeprecationWarning, match="representatives= is deprecated"):
            record = entry.options_from({"ratio": 0.2, "representatives": "deterministic"})
        assert record.draw == "deterministic"


@pytest.mark.parametrize("name", sorted(SAMPLERS))
def test_sample_and_entry_run_measure_the_same_frame(name):
    # The two public ways to sample: sparsescan.sample for people, entry.run for loops.
    entry = SAMPLERS[name]
    options = small_options(name, extra_ratio=0.1)
    scene = small_scene()
    by_keywords = ss.sample(scene, name, rng=3, **options)
    by_record = entry.run(SimulatedLidar(scene), entry.options_from(options), 3)
    assert by_record.indices.tolist() == by_keywords.indices.tolist()
    assert by_record.params == by_keywords.params and by_record.sampler == by_keywords.sampler == name


@pytest.mark.parametrize("name", sorted(SAMPLERS))
def test_every_sampler_takes_rng_and_stores_the_params_its_record_declares(name):
    entry = SAMPLERS[name]
    options = small_options(name, extra_ratio=0.1)
    acq = ss.sample(small_scene(), name, rng=np.random.default_rng(5), **options)  # deterministic ones too
    record = entry.options_from(options)
    for key, value in record.stored().items():
        # Two-stage stores "no options" (None in its record) as the empty mapping it ran with.
        assert acq.params[key] == ({} if key == "reconstructor_options" and value is None else value), key
    not_stored = {item.name for item in dataclasses.fields(record) if item.metadata["stored"] == "never"}
    assert not not_stored & set(acq.params)
    # The signature is the record's, with rng: every required field is required there too.
    signature = entry.signature()
    assert list(signature.parameters) == [*record.field_names(), "rng"]
    assert {n for n, p in signature.parameters.items() if p.default is p.empty} == set(entry.options._plan()[2])


def test_a_loop_over_samplers_with_one_seed_does_not_fail_on_the_grid():
    scene = small_scene()
    for name in ("grid", "knn", "random"):
        assert ss.sample(scene, name, ratio=0.2, rng=7).sampler == name
    result = CliRunner().invoke(main, ["sample", "--sampler", "grid", "--ratio", "0.2", "--seed", "3", "--json"])
    assert result.exit_code == 0, result.output
    result = CliRunner().invoke(main, ["sample", "--sampler", "grid", "--ratio", "0.2", "--k", "8"])
    assert result.exit_code == 2 and "--k is not an option of sampler 'grid'; it takes --ratio, --seed" in result.output


@pytest.mark.parametrize("name", sorted(SAMPLERS))
@pytest.mark.parametrize("rng", ["7", -1, 1.5, True])
def test_every_sampler_refuses_a_bad_rng_even_one_it_would_not_use(name, rng):
    entry = SAMPLERS[name]
    record = entry.options_from(small_options(name, extra_ratio=0.1))
    with pytest.raises(TypeError, match="rng must be a numpy Generator, a non-negative int seed or None"):
        entry.run(SimulatedLidar(small_scene()), record, rng)


def test_the_cli_refuses_a_negative_seed_naming_it():
    result = CliRunner().invoke(main, ["sample", "--sampler", "grid", "--ratio", "0.2", "--seed", "-1"])
    assert result.exit_code == 2 and "Invalid value for '--seed'" in result.output


def test_the_method_keyword_is_method_and_sampler_is_its_deprecated_name():
    scene = small_scene()
    by_position = ss.sample(scene, "grid", ratio=0.2)
    assert ss.sample(scene, method="grid", ratio=0.2).indices.tolist() == by_position.indices.tolist()
    with pytest.warns(DeprecationWarning, match="sampler= is deprecated since sparsescan 0.2.0.*use method="):
        old = ss.sample(scene, sampler="grid", ratio=0.2)
    assert old.indices.tolist() == by_position.indices.tolist()


def test_run_refuses_another_sampler_s_record():
    record = SAMPLERS["grid"].options_from({"ratio": 0.2})
    with pytest.raises(TypeError, match="sampler 'knn' runs with a KnnOptions record .* got GridOptions"):
        SAMPLERS["knn"].run(SimulatedLidar(small_scene()), record, 0)
    for name, entry in SAMPLERS.items():  # every sampler refuses what is not its record
        with pytest.raises(TypeError, match=f"runs with a {entry.options.__name__} record .* got dict"):
            entry.run(SimulatedLidar(small_scene()), {"ratio": 0.2}, 0)
    assert not callable(SAMPLERS["grid"])  # no third way: sample() or entry.run()


def test_library_warnings_point_at_the_caller_s_line():
    import warnings

    flat = ss.scene_from_array(np.full((64, 64), 0.5))
    calls = [lambda: ss.sample(small_scene(), "knn", ratio=0.2, shape="square", rng=1),
             lambda: SAMPLERS["knn"].options_from({"ratio": 0.2, "representatives": "random"}),
             lambda: ss.sample(flat, "knn-streaming", ratio=0.2, rng=1)]  # spends under its budget
    for call in calls:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            call()
        assert caught and all(w.filename == __file__ for w in caught), [(w.filename, w.message) for w in caught]


def test_the_docs_options_table_is_the_record():
    from sparsescan.options import options_table

    for entry in [*SAMPLERS.values(), *RECONSTRUCTORS.values()]:
        table = options_table(entry.options)
        rows = [line for line in table.splitlines() if line.startswith("| `")]
        assert [row.split("`")[1] for row in rows] == list(entry.options.field_names())
        for row, item in zip(rows, dataclasses.fields(entry.options)):
            expected = "required" if item.default is dataclasses.MISSING else f"`{item.default!r}`"
            assert f"| {expected} |" in row and item.metadata["help"] in row
