"""The 2-D orthonormal discrete wavelet transform (PyWavelets, ``mode="periodization"``).

[13] uses db2 with 2 levels. With periodic extension an orthogonal wavelet gives an orthonormal
transform only when every level halves an even length, so each side must be a multiple of
2**levels. Other sizes (463 x 370 is one) are zero-padded at the bottom and right to the next
multiple first:

    W = W_p P,   P: zero padding (H, W) -> (H', W'),   W_p: orthonormal DWT on (H', W').

P^T is cropping and P^T P = I, so W^T W = P^T W_p^T W_p P = I: W is an isometry (a Parseval
frame with H'W' / HW coefficients per pixel). Its adjoint ``crop(waverec2(.))`` is therefore also
its exact left inverse (perfect reconstruction), and forward / adjoint are exact adjoints by
construction. This is what the ADMM x-step needs: W^T W = I keeps it diagonal in the Fourier
domain. Zero padding adds at most 2**levels - 1 rows and columns of coefficients that see a jump
to zero at the border; with the lowpass unpenalised and [13]'s small lambda1 it costs nothing
measurable, and any other extension (symmetric, replicate) would break W^T W = I.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
import warnings

import numpy as np
import pywt

from .._validate import check_positive_int
from ..limits import MAX_WAVELET_LEVELS
from .base import ImageOperator, check_image_shape

__all__ = ["Wavelet2D"]


class Wavelet2D(ImageOperator):
    """W: (H, W) image -> flat coefficient vector [cA_L, (cH, cV, cD)_L, ..., (cH, cV, cD)_1].

    ``lowpass_slice`` selects the approximation coefficients cA_L (left unpenalised by [13]'s W1);
    ``padded_shape`` is the size the DWT runs on.
    """

    def __init__(self, shape: tuple[int, int], *, wavelet: str = "db2", levels: int = 2) -> None:
        image_shape = check_image_shape(shape)
        if not isinstance(wavelet, str) or wavelet not in pywt.wavelist(kind="discrete"):
            raise ValueError(f"wavelet must be the name of a PyWavelets discrete wavelet "
                             f"(e.g. 'db2', 'sym4', 'coif1'); got {wavelet!r}")
        self._wavelet = pywt.Wavelet(wavelet)
        if not self._wavelet.orthogonal:
            raise ValueError(f"wavelet must be orthogonal (db*, sym*, coif*, haar) so that the transform "
                             f"is orthonormal; {wavelet!r} is biorthogonal")
        self.levels = check_positive_int(levels, name="levels", maximum=MAX_WAVELET_LEVELS)
        block = 2 ** self.levels
        height, width = image_shape
        self.padded_shape = (-(-height // block) * block, -(-width // block) * block)
        self.wavelet = wavelet
        # pywt warns when a level is deeper than the filter "fits"; periodization stays
        # orthonormal there (the filter wraps), so the warning is noise for this operator.
        max_level = min(pywt.dwt_max_level(n, self._wavelet.dec_len) for n in self.padded_shape)
        self._quiet = self.levels > max_level
        with self._maybe_quiet():
            template = pywt.wavedec2(np.zeros(self.padded_shape), self._wavelet, mode="periodization",
                                     level=self.levels)
        _, self._slices, self._shapes = pywt.ravel_coeffs(template)
        lowpass = template[0].size
        self.lowpass_slice = slice(0, lowpass)
        super().__init__(image_shape, (self.padded_shape[0] * self.padded_shape[1],))

    @property
    def is_padded(self) -> bool:
        return self.padded_shape != self.shape_in

    def _maybe_quiet(self) -> contextlib.AbstractContextManager[None]:
        return _silenced_user_warnings() if self._quiet else contextlib.nullcontext()

    def forward(self, x: np.ndarray) -> np.ndarray:
        x = self._check_in(x)
        if self.is_padded:
            padded = np.zeros(self.padded_shape)
            padded[: x.shape[0], : x.shape[1]] = x
            x = padded
        with self._maybe_quiet():
            coeffs = pywt.wavedec2(x, self._wavelet, mode="periodization", level=self.levels)
        return pywt.ravel_coeffs(coeffs)[0]

    def adjoint(self, c: np.ndarray) -> np.ndarray:
        c = self._check_out(c)
        coeffs = pywt.unravel_coeffs(c, self._slices, self._shapes, output_format="wavedec2")
        with self._maybe_quiet():
            image = pywt.waverec2(coeffs, self._wavelet, mode="periodization")
        if self.is_padded:
            image = np.ascontiguousarray(image[: self.shape_in[0], : self.shape_in[1]])
        return image

    def inverse(self, c: np.ndarray) -> np.ndarray:
        """W^T, the exact left inverse (W^T W = I): the image whose coefficients are nearest to ``c``."""
        return self.adjoint(c)

    #: W^T W = c I with c = 1 (Parseval), the constant the ADMM x-step divides by.
    frame_bound = 1.0


@contextlib.contextmanager
def _silenced_user_warnings() -> Iterator[None]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        yield
