"""The filters of the ContourletSD transform: the 9-7 quincunx fan pair and the pyramid windows.

See :mod:`sparsescan.operators.contourlet` for what they follow and the choices made. Every
response is evaluated at integer frequency numerators over one denominator (:func:`frequency_grid`),
so that the ideal fans decide points on their edges exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pywt

__all__ = ["fan_bank", "frequency_grid", "pyramid_lowpass", "pyramid_highpass"]


def _zero_phase_chebyshev(taps: np.typing.ArrayLike) -> np.ndarray:
    """Chebyshev coefficients c with sum_n h[n] exp(-i w n) = sum_k c[k] T_k(cos w) (symmetric h)."""
    trimmed = np.trim_zeros(np.asarray(taps, dtype=np.float64))
    if trimmed.size % 2 == 0 or not np.allclose(trimmed, trimmed[::-1]):
        raise RuntimeError("expected an odd-length symmetric filter")
    half = trimmed.size // 2
    centred = trimmed[half:]
    return np.concatenate([[centred[0]], 2.0 * centred[1:]])


def _bezout_dual(analysis: np.ndarray, approximate: np.ndarray) -> np.ndarray:
    """The synthesis polynomial g with h(c) g(c) + h(-c) g(-c) = 2 exactly, of g's degree.

    The published 9/7 taps are rounded (the identity holds to ~2e-12 only, which would cap
    perfect reconstruction near 1e-11 after six DFB stages); solving the identity's even-degree
    coefficients for g restores it to rounding. The result must agree with the taps it refines.
    """
    def flip(p: np.ndarray) -> np.ndarray:
        return p * (-1.0) ** np.arange(p.size)

    size = approximate.size
    columns: list[np.ndarray] = []
    for unit in np.eye(size):
        prod: np.ndarray = np.polynomial.chebyshev.chebadd(np.polynomial.chebyshev.chebmul(analysis, unit),
                                               np.polynomial.chebyshev.chebmul(flip(analysis), flip(unit)))
        padded = np.zeros(analysis.size + size - 1)
        padded[:prod.size] = prod
        columns.append(padded)
    system = np.stack(columns, axis=1)[::2]          # odd degrees vanish identically
    target = np.zeros(system.shape[0])
    target[0] = 2.0
    refined = np.linalg.solve(system, target)
    if np.max(np.abs(refined - approximate)) > 1e-9:
        raise RuntimeError("the 9/7 synthesis taps do not match the analysis taps")
    return refined


_WAVELET = pywt.Wavelet("bior4.4")  # CDF 9/7
_CHEB_ANALYSIS = _zero_phase_chebyshev(_WAVELET.dec_lo)   # 9 taps
_CHEB_SYNTHESIS = _bezout_dual(_CHEB_ANALYSIS, _zero_phase_chebyshev(_WAVELET.rec_lo))  # 7 taps


def _poly(coeffs: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.polynomial.chebyshev.chebval(t, coeffs)


def fan_bank(k0: np.ndarray, k1: np.ndarray, den: int, *,
             kind: str = "9-7") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The quincunx fan filter bank at w = 2 pi (k0, k1) / den (rows, columns): (F0, F1, G0, G1).

    F are the analysis, G the synthesis responses. Frequencies come as integer numerators over one
    denominator so that the ideal pair can decide points on the fan edges exactly. Channel 0
    passes the fan |w1| <= |w0|, channel 1 the fan |w0| <= |w1|.

    "9-7": with ``t = (cos w1 - cos w0) / 2`` (the McClellan kernel modulated by (pi, 0)) and the
    1-D zero-phase polynomials P_h (9 taps) and P_g (7 taps) in cos w:
    analysis  F0 = P_h(t),  F1 = -exp(-i w0) P_g(-t);
    synthesis G0 = P_g(t),  G1 = -exp(+i w0) P_h(-t).
    Then G0 F0 + G1 F1 = 2 and G0 F0(w + (pi, pi)) + G1 F1(w + (pi, pi)) = 0: perfect
    reconstruction through quincunx decimation.

    "ideal": F0 = sqrt(2) c0, F1 = -exp(-i w0) sqrt(2) c1 with c0 (c1) 1 inside the first
    (second) fan, 0 outside and 1/sqrt(2) on the fan edges, and G = conj(F). Since the
    shift by (pi, pi) swaps the fans and maps edges to edges, c1(w) = c0(w + (pi, pi)) and
    c0**2 + c1**2 = 1: a paraunitary pair (hence a tight DFB) with real (even) responses. A 0/1
    choice on the edges cannot be both even and alias-free at (pi/2, pi/2).
    """
    w0 = (2.0 * np.pi / den) * k0
    rotation = np.exp(1j * w0)
    if kind == "ideal":
        half = den // 2
        a0 = np.abs((k0 + half) % den - half)
        a1 = np.abs((k1 + half) % den - half)
        edge = a1 == a0
        c0 = np.sqrt(2.0) * np.where(edge, np.sqrt(0.5), (a1 < a0).astype(np.float64))
        c1 = np.sqrt(2.0) * np.where(edge, np.sqrt(0.5), (a0 < a1).astype(np.float64))
        f0 = c0.astype(np.complex128)
        return f0, -np.conj(rotation) * c1, f0, -rotation * c1
    t = 0.5 * (np.cos((2.0 * np.pi / den) * k1) - np.cos(w0))
    h_plus, h_minus = _poly(_CHEB_ANALYSIS, t), _poly(_CHEB_ANALYSIS, -t)
    g_plus, g_minus = _poly(_CHEB_SYNTHESIS, t), _poly(_CHEB_SYNTHESIS, -t)
    return (h_plus.astype(np.complex128), -np.conj(rotation) * g_minus,
            g_plus.astype(np.complex128), -rotation * h_minus)


def frequency_grid(n_half: int, n_full: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Integer frequency numerators over a common denominator for a half x full spectrum.

    Axis 0 holds 0 .. n_half // 2 of an n_half-point DFT, axis 1 all n_full points in fftfreq
    order; w = 2 pi k / den with both k in the representative range |w| <= pi.
    """
    den = math.lcm(n_half, n_full)
    k0 = (np.arange(n_half // 2 + 1) * (den // n_half))[:, None]
    k1 = (np.rint(np.fft.fftfreq(n_full) * n_full).astype(np.int64) * (den // n_full))[None, :]
    return k0.astype(np.int64), k1, den


def pyramid_lowpass(w0: np.ndarray, w1: np.ndarray, *, cutoff: float, half_width: float) -> np.ndarray:
    """L(w0, w1) = l(w0) l(w1): the separable pyramid lowpass."""
    return _raised_cosine_lowpass(w0, cutoff, half_width) * _raised_cosine_lowpass(w1, cutoff, half_width)


def pyramid_highpass(w0: np.ndarray, w1: np.ndarray, *, cutoff: float, half_width: float) -> np.ndarray:
    """D = sqrt(1 - L**2), so that L**2 + D**2 = 1."""
    low = pyramid_lowpass(w0, w1, cutoff=cutoff, half_width=half_width)
    return np.sqrt(np.clip(1.0 - low * low, 0.0, 1.0))


def _raised_cosine_lowpass(w: np.ndarray, cutoff: float, half_width: float) -> np.ndarray:
    """1-D window l(w) with l**2 a raised cosine: 1 below cutoff - half_width, 0 above cutoff + half_width."""
    a = np.abs(w)
    lo = cutoff - half_width
    ramp = np.clip((a - lo) / (2.0 * half_width), 0.0, 1.0)
    return np.sqrt(0.5 * (1.0 + np.cos(np.pi * ramp)))
