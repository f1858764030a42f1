"""Restriction S, periodic differences D and the orthonormal wavelet W: adjoints, symbols, inverses."""

import numpy as np
import pytest

from sparsescan.operators.base import dot_test, operator_norm
from sparsescan.operators.differences import PeriodicGradient
from sparsescan.operators.restriction import Restriction
from sparsescan.operators.wavelet import Wavelet2D

SHAPES = [(16, 16), (13, 21), (1, 7), (37, 46)]


# --- Restriction ---------------------------------------------------------------------------------

@pytest.mark.parametrize("shape", SHAPES)
def test_restriction_dot_test(shape):
    size = shape[0] * shape[1]
    indices = np.random.default_rng(1).choice(size, max(1, size // 3), replace=False)
    assert dot_test(Restriction(shape, indices), rtol=1e-12) <= 1e-12


def test_restriction_picks_and_scatters():
    x = np.arange(12.0).reshape(3, 4)
    op = Restriction((3, 4), [5, 0, 11])
    np.testing.assert_array_equal(op.forward(x), [5.0, 0.0, 11.0])
    back = op.adjoint(np.array([1.0, 2.0, 3.0]))
    expected = np.zeros((3, 4))
    expected.flat[[5, 0, 11]] = [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(back, expected)
    np.testing.assert_array_equal(op.mask, expected > 0)


def test_restriction_adjoint_accumulates_repeats():
    op = Restriction((2, 2), [3, 3, 1])
    np.testing.assert_array_equal(op.adjoint(np.array([1.0, 2.0, 5.0])), [[0.0, 5.0], [0.0, 3.0]])
    np.testing.assert_array_equal(op.gram_diagonal(), [[0.0, 1.0], [0.0, 2.0]])
    dot_test(op)


def test_restriction_validates():
    with pytest.raises(ValueError, match=r"indices must be in \[0, 12\)"):
        Restriction((3, 4), [0, 12])
    with pytest.raises(ValueError, match="indices must be a 1-D"):
        Restriction((3, 4), [[0, 1]])
    with pytest.raises(TypeError, match="integers"):
        Restriction((3, 4), [0.5])
    with pytest.raises(ValueError, match="shape must be a pair"):
        Restriction((3, 0), [0])
    with pytest.raises(ValueError, match="expects input of shape"):
        Restriction((3, 4), [0]).forward(np.zeros((4, 3)))


# --- Periodic differences ------------------------------------------------------------------------

@pytest.mark.parametrize("shape", SHAPES)
def test_periodic_gradient_dot_test(shape):
    assert dot_test(PeriodicGradient(shape), rtol=1e-12) <= 1e-12


def test_periodic_gradient_wraps_around():
    x = np.array([[0.0, 1.0, 3.0], [10.0, 20.0, 40.0]])
    d = PeriodicGradient(x.shape).forward(x)
    np.testing.assert_array_equal(d[0], [[1.0, 2.0, -3.0], [10.0, 20.0, -30.0]])
    np.testing.assert_array_equal(d[1], [[10.0, 19.0, 37.0], [-10.0, -19.0, -37.0]])
    # A constant image has no gradient, and the range of D^T is orthogonal to constants.
    np.testing.assert_array_equal(PeriodicGradient((4, 5)).forward(np.full((4, 5), 0.3)), 0.0)
    y = np.random.default_rng(0).standard_normal((2, 4, 5))
    assert abs(PeriodicGradient((4, 5)).adjoint(y).sum()) < 1e-12


@pytest.mark.parametrize("shape", [(8, 8), (7, 10), (5, 1)])
@pytest.mark.parametrize("half", [True, False])
def test_periodic_gradient_symbol_matches_the_dft(shape, half):
    op = PeriodicGradient(shape)
    x = np.random.default_rng(2).standard_normal(shape)
    symbol = op.symbol(half=half)
    transform = (lambda a: np.fft.rfft2(a)) if half else (lambda a: np.fft.fft2(a))
    d = op.forward(x)
    for component in range(2):
        np.testing.assert_allclose(transform(d[component]), symbol[component] * transform(x), atol=1e-10)
    # D^T D is the circulant whose eigenvalues are gram_symbol.
    gram = op.gram_symbol(half=half)
    np.testing.assert_allclose(gram, np.abs(symbol[0]) ** 2 + np.abs(symbol[1]) ** 2, atol=1e-12)
    np.testing.assert_allclose(transform(op.adjoint(d)), gram * transform(x), atol=1e-10)


def test_periodic_gradient_norm_bound():
    op = PeriodicGradient((16, 16))
    # The checkerboard reaches the bound exactly on even sizes.
    assert operator_norm(op, iterations=500) == pytest.approx(op.norm_bound, rel=1e-3)


# --- Orthonormal wavelet -------------------------------------------------------------------------

@pytest.mark.parametrize("shape", [(16, 16), (13, 21), (370 // 10, 463 // 10), (4, 4), (9, 3)])
@pytest.mark.parametrize("wavelet,levels", [("db2", 2), ("haar", 1), ("db4", 3), ("sym4", 2), ("coif1", 2)])
def test_wavelet_dot_test_and_perfect_reconstruction(shape, wavelet, levels):
    op = Wavelet2D(shape, wavelet=wavelet, levels=levels)
    dot_test(op, rtol=1e-12)
    x = np.random.default_rng(3).standard_normal(shape)
    c = op.forward(x)
    assert np.max(np.abs(op.inverse(c) - x)) <= 1e-10
    # Isometry: ||W x|| = ||x|| (Parseval), even through the zero padding.
    assert np.linalg.norm(c) == pytest.approx(np.linalg.norm(x), rel=1e-12)
    assert all(side % 2 ** levels == 0 for side in op.padded_shape)
    assert op.shape_out == (op.padded_shape[0] * op.padded_shape[1],)


def test_wavelet_pads_only_when_needed():
    assert Wavelet2D((16, 20)).padded_shape == (16, 20) and not Wavelet2D((16, 20)).is_padded
    assert Wavelet2D((370, 463)).padded_shape == (372, 464)
    assert Wavelet2D((370, 463), levels=3).padded_shape == (376, 464)


def test_wavelet_lowpass_holds_a_constant_image():
    op = Wavelet2D((16, 24), wavelet="db2", levels=2)
    c = op.forward(np.full((16, 24), 0.7))
    assert op.lowpass_slice == slice(0, (16 // 4) * (24 // 4))
    np.testing.assert_allclose(c[op.lowpass_slice], 0.7 * 4.0)  # 2 levels of sqrt(2)^2 gain
    assert np.max(np.abs(c[op.lowpass_slice.stop:])) < 1e-12


def test_wavelet_matches_pywavelets_without_padding():
    import pywt

    x = np.random.default_rng(4).standard_normal((32, 16))
    expected, _, _ = pywt.ravel_coeffs(pywt.wavedec2(x, "db2", mode="periodization", level=2))
    np.testing.assert_array_equal(Wavelet2D(x.shape).forward(x), expected)


def test_wavelet_validates():
    with pytest.raises(ValueError, match="wavelet must be the name"):
        Wavelet2D((8, 8), wavelet="nope")
    with pytest.raises(ValueError, match="wavelet must be orthogonal"):
        Wavelet2D((8, 8), wavelet="bior2.2")
    with pytest.raises(ValueError, match=r"levels must be an integer in \[1, 12\]"):
        Wavelet2D((8, 8), levels=0)
    with pytest.raises(ValueError, match="adjoint expects input of shape"):
        Wavelet2D((8, 8)).adjoint(np.zeros(10))


# --- the scipy LinearOperator abstraction ------------------------------------------------------

import scipy.sparse.linalg as spla  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from sparsescan.operators.base import (AdjointOperator, BlockDiag, HStack, ImageOperator, VStack,  # noqa: E402
                                       check_image_shape)
from sparsescan.operators.second_order import TV2  # noqa: E402


def _every_operator(shape):
    size = shape[0] * shape[1]
    indices = np.random.default_rng(4).choice(size, size // 4, replace=False)
    return [Restriction(shape, indices), PeriodicGradient(shape), Wavelet2D(shape), TV2(shape),
            TV2(shape, variant="L1-diag")]


@pytest.mark.parametrize("shape", [(12, 10), (9, 14)])
def test_every_operator_is_a_scipy_linear_operator_with_dtype_shape_and_flat_maps(shape):
    gen = np.random.default_rng(0)
    for op in _every_operator(shape):
        assert isinstance(op, spla.LinearOperator) and isinstance(op, ImageOperator)
        assert op.dtype == np.float64
        assert op.shape == (int(np.prod(op.shape_out)), int(np.prod(op.shape_in)))
        x, y = gen.standard_normal(op.shape_in), gen.standard_normal(op.shape_out)
        np.testing.assert_array_equal(op.matvec(x.ravel()), op.forward(x).ravel())
        np.testing.assert_array_equal(op.rmatvec(y.ravel()), op.adjoint(y).ravel())
        np.testing.assert_array_equal(op @ x.ravel(), op.forward(x).ravel())
        for transposed in (op.H, op.T):
            assert isinstance(transposed, AdjointOperator) and transposed.shape_in == op.shape_out
            np.testing.assert_array_equal(transposed.forward(y), op.adjoint(y))
            assert transposed.H is op
            dot_test(transposed, rtol=1e-12)
        dot_test(spla.aslinearoperator(op) * 1.0, rtol=1e-12)  # the flat path of dot_test


def test_operators_compose_with_scipy_arithmetic():
    shape = (16, 16)
    wavelet, gradient = Wavelet2D(shape), PeriodicGradient(shape)
    x = np.random.default_rng(2).standard_normal(shape)
    np.testing.assert_allclose((wavelet.H @ wavelet).matvec(x.ravel()), x.ravel(), atol=1e-12)  # Parseval
    gram = gradient.H @ gradient + 0.5 * spla.aslinearoperator(np.eye(x.size))
    expected = gradient.adjoint(gradient.forward(x)) + 0.5 * x
    np.testing.assert_allclose(gram.matvec(x.ravel()), expected.ravel(), atol=1e-12)
    dot_test(gram, rtol=1e-12)


def test_stacked_operators_solve_a_least_squares_problem_in_scipy():
    """lsqr on [S; D] against numpy's lstsq on the dense matrix the operator builds itself."""
    shape = (7, 9)
    gen = np.random.default_rng(3)
    indices = gen.choice(63, 20, replace=False)
    stacked = VStack([Restriction(shape, indices), PeriodicGradient(shape)])
    assert stacked.shape == (20 + 2 * 63, 63)
    rhs = np.concatenate([gen.random(20), np.zeros(2 * 63)])
    dense = stacked @ np.eye(63)
    expected = np.linalg.lstsq(dense, rhs, rcond=None)[0]
    found = spla.lsqr(stacked, rhs, atol=1e-14, btol=1e-14, iter_lim=2000)[0]
    np.testing.assert_allclose(found, expected, atol=1e-8)
    gram = stacked.H @ stacked
    solved, status = spla.cg(gram, stacked.rmatvec(rhs), rtol=1e-12, maxiter=2000)
    assert status == 0
    np.testing.assert_allclose(solved, expected, atol=1e-7)


def test_norm_from_scipy_svds_matches_the_symbol_bound():
    op = PeriodicGradient((16, 16))
    largest = spla.svds(op, k=1, return_singular_vectors=False)[0]
    assert largest == pytest.approx(op.norm_bound, rel=1e-8)


@pytest.mark.parametrize("shape", [(6, 5), (9, 12)])
def test_stacks_pass_the_dot_test_and_split_back(shape):
    parts = _every_operator(shape)
    stack = VStack(parts)
    dot_test(stack, rtol=1e-12)
    x = np.random.default_rng(5).standard_normal(shape)
    for part, block in zip(parts, stack.split(stack.forward(x))):
        np.testing.assert_array_equal(block, part.forward(x))
    adjoints = [p.H for p in parts]
    horizontal = HStack(adjoints)
    assert horizontal.shape == stack.H.shape
    dot_test(horizontal, rtol=1e-12)
    y = np.random.default_rng(6).standard_normal(stack.shape_out)
    np.testing.assert_allclose(horizontal.forward(y), stack.adjoint(y), atol=1e-12)
    diagonal = BlockDiag(parts)
    dot_test(diagonal, rtol=1e-12)
    assert diagonal.shape == (stack.shape[0], len(parts) * shape[0] * shape[1])


def test_tv2_is_the_vstack_of_its_second_differences():
    op = TV2((8, 11), variant="L1-diag")
    assert isinstance(op, VStack) and len(op.parts) == 3
    z = np.random.default_rng(7).standard_normal((8, 11))
    np.testing.assert_array_equal(op.forward(z), np.concatenate([p.forward(z).ravel() for p in op.parts]))


def test_stacks_refuse_mismatched_parts():
    with pytest.raises(ValueError, match="share one input shape"):
        VStack([PeriodicGradient((4, 5)), PeriodicGradient((5, 4))])
    with pytest.raises(ValueError, match="share one output shape"):
        HStack([PeriodicGradient((4, 5)), Wavelet2D((4, 5))])
    with pytest.raises(ValueError, match="at least one operator"):
        BlockDiag([])
    with pytest.raises(TypeError, match="ImageOperator"):
        VStack([spla.aslinearoperator(np.eye(3))])
    with pytest.raises(ValueError, match="expects input of shape"):
        VStack([PeriodicGradient((4, 5))]).forward(np.zeros((5, 4)))


def test_the_one_shape_check():
    assert check_image_shape((3, 4)) == (3, 4)
    assert check_image_shape(np.array([3, 4])) == (3, 4)
    with pytest.raises(TypeError, match="shape must be a pair"):
        check_image_shape(5)
    for bad in [(3,), (3, 4, 5), (3.0, 4), (True, 4)]:
        with pytest.raises(ValueError, match="shape must be a pair"):
            check_image_shape(bad)
    with pytest.raises(ValueError, match=r"shape\[1\] \(W\) is 2"):
        check_image_shape((5, 2), minimum=3)
    with pytest.raises(ValueError, match=r"shape\[0\] \(H\) is 0"):
        PeriodicGradient((0, 4))


@settings(max_examples=30, deadline=None)
@given(height=st.integers(1, 12), width=st.integers(1, 12), seed=st.integers(0, 2**16))
def test_dot_test_holds_for_any_shape(height, width, seed):
    size = height * width
    indices = np.random.default_rng(seed).choice(size, max(1, size // 2), replace=False)
    ops = [Restriction((height, width), indices), PeriodicGradient((height, width)), Wavelet2D((height, width))]
    if min(height, width) >= 3:
        ops.append(TV2((height, width), variant="L1-diag"))
    for op in ops + [VStack(ops)]:
        dot_test(op, rng=seed, rtol=1e-11)
