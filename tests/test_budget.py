"""The memory model against the paper's exact numbers: Table IV, Example 1 (eq. 22-23, 33)."""

import math

import pytest
from hypothesis import given, settings, strategies as st

from sparsescan.budget import (budget, budget_table, compression_ratio, format_percent, max_ratio,
                               memory_bits, require_ratio)

CHIS = (0.05, 0.10, 0.15, 0.20, 0.25)
# Table IV, transcribed: the sampling ratio xi for each target compression ratio chi (n = 8, alpha = 0.5).
TABLE_IV = {
    "grid": ("5%", "10%", "15%", "20%", "25%"),
    "oracle": ("N/A", "N/A", "2.5%", "7.5%", "12.5%"),
    "twostage": ("N/A", "N/A", "2.5%", "7.5%", "12.5%"),
    "knn": ("4.71%", "9.41%", "14.12%", "18.82%", "23.53%"),
}


@pytest.mark.parametrize("method", TABLE_IV)
def test_table_iv_to_the_printed_digits(method):
    printed = tuple(format_percent(max_ratio(method, chi)) for chi in CHIS)
    assert printed == TABLE_IV[method]


def test_budget_table_layout():
    rows = budget_table(CHIS)
    assert [r["method"] for r in rows] == ["grid", "oracle", "twostage", "knn"]
    assert rows[3]["ratios"][4] == pytest.approx(0.25 * 8 / 8.5)


def test_example_1():
    # 512 x 512 at 8 bits in 64 KB: N = 262144 pixels (32 KB of one-bit map), C = 64 KB.
    size = 512 * 512
    capacity = 64 * 1024 * 8
    assert compression_ratio(capacity, bits=8, size=size) == pytest.approx(0.25)
    assert budget("twostage", capacity_bits=capacity, size=size).ratio == pytest.approx(0.125)  # eq. 22
    assert budget("grid", capacity_bits=capacity, size=size).ratio == pytest.approx(0.25)  # eq. 23
    knn = budget("knn", capacity_bits=capacity, size=size, alpha=0.5).ratio  # eq. 33
    assert round(100 * knn, 1) == 23.5
    assert knn == pytest.approx(64 / (8.5 * 32))


def test_memory_bits_equations():
    n, xi, size, alpha = 8, 0.2, 1000, 0.5
    assert memory_bits("grid", xi, bits=n, size=size) == pytest.approx(n * xi * size)  # eq. 20
    assert memory_bits("oracle", xi, bits=n, size=size) == pytest.approx(n * xi * size + size)  # eq. 15
    assert memory_bits("knn", xi, bits=n, size=size, alpha=alpha) == pytest.approx(n * xi * size + alpha * xi * size)


@given(chi=st.floats(0.001, 1.0), bits=st.integers(1, 16), alpha=st.floats(1 / 9, 0.95),
       method=st.sampled_from(["grid", "oracle", "knn"]))
def test_max_ratio_fills_the_memory_exactly(chi, bits, alpha, method):
    k = 4 if alpha >= 0.2 else 8  # the k that takes this alpha (eq. 29)
    xi = max_ratio(method, chi, bits=bits, alpha=alpha, k=k)
    size = 10_000
    if xi is None:
        assert method == "oracle" and chi <= 1 / bits
        return
    if xi < 1.0:
        used = memory_bits(method, xi, bits=bits, size=size, alpha=alpha, k=k)
        assert used == pytest.approx(chi * bits * size, rel=1e-9)


@pytest.mark.parametrize("k, alpha", [(4, 0.15), (4, 0.2 - 1e-9), (8, 0.1), (8, 1 / 9 - 1e-9)])
def test_knn_budget_refuses_an_alpha_the_sampler_refuses(k, alpha):
    # eta = (1 - alpha) / (k alpha) <= 1 needs alpha >= 1/(1+k) (eq. 29), for the sampler's k.
    with pytest.raises(ValueError, match=f"smallest feasible alpha for k={k}"):
        max_ratio("knn", 0.25, alpha=alpha, k=k)
    with pytest.raises(ValueError, match=f"smallest feasible alpha for k={k}"):
        memory_bits("knn", 0.1, size=100, alpha=alpha, k=k)


def test_budget_of_alpha_015_needs_k8_as_the_sampler_does():
    from sparsescan.sampling.knn import KnnOptions

    with pytest.raises(ValueError, match="alpha=0.15 with k=4"):
        budget("knn", chi=0.25, alpha=0.15)
    with pytest.raises(ValueError, match="alpha=0.15 with k=4"):
        KnnOptions(ratio=0.2, alpha=0.15)
    assert budget("knn", chi=0.25, alpha=0.15, k=8).ratio == pytest.approx(0.25 * 8 / 8.15)
    KnnOptions(ratio=0.2, alpha=0.15, k=8)


@settings(max_examples=200, deadline=None)
@given(alpha=st.floats(min_value=1e-6, max_value=1 - 1e-6), k=st.sampled_from([4, 8]))
def test_budget_and_sampler_accept_the_same_alphas(alpha, k):
    from sparsescan.sampling.knn import KnnOptions

    def accepted(make):
        try:
            make()
        except ValueError:
            return False
        return True

    assert accepted(lambda: max_ratio("knn", 0.25, alpha=alpha, k=k)) == \
        accepted(lambda: KnnOptions(ratio=0.2, alpha=alpha, k=k))


def test_knn_budget_takes_every_alpha_the_sampler_takes():
    from sparsescan.budget import smallest_feasible_alpha

    for k in (4, 8):
        assert max_ratio("knn", 0.25, alpha=smallest_feasible_alpha(k), k=k) is not None


def test_budget_is_ordered_grid_knn_irregular():
    for chi in CHIS:
        grid, knn, irregular = (max_ratio(m, chi) for m in ("grid", "knn", "oracle"))
        assert grid > knn > (irregular or 0.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(method="grid", chi=-0.1), "chi"),
    (dict(method="grid", chi=math.nan), "chi"),
    (dict(method="wavelet", chi=0.1), "method"),
    (dict(method="knn", chi=0.1, bits=0), "bits"),
    (dict(method="knn", chi=0.1, alpha=1.5), "alpha"),
])
def test_bad_input_names_the_parameter(kwargs, message):
    method = kwargs.pop("method")
    with pytest.raises((ValueError, TypeError), match=message):
        max_ratio(method, **kwargs)


def test_infeasible_budget_is_a_clear_error():
    assert max_ratio("oracle", 0.10) is None
    with pytest.raises(ValueError, match="infeasible"):
        require_ratio("oracle", 0.10)
    with pytest.raises(ValueError, match="exactly one"):
        budget("grid")


@pytest.mark.parametrize("size", [2**26 + 1, 10**160, 10**400])
def test_a_size_over_the_image_limit_is_a_clear_error_not_an_overflow(size):
    with pytest.raises(ValueError, match="must be at most 67108864"):
        budget("knn", chi=0.1, size=size)
    with pytest.raises(ValueError, match="must be at most 67108864"):
        memory_bits("grid", 0.1, size=size)
    with pytest.raises(ValueError, match="must be at most 67108864"):
        compression_ratio(1000.0, size=size)


def test_the_largest_image_has_a_budget():
    record = budget("knn", chi=0.25, size=2**26)
    assert record.memory_bits == pytest.approx(record.capacity_bits)
