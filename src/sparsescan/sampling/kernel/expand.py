"""The k-NN expanding operator (Sec. IV-A, Fig. 3; docs/kernel.md §6); mirrors expand.rs.

Reading of Fig. 3: "4-NN square" takes the four diagonal neighbours (the corners of a square
around the representative), "4-NN diamond" the four axial ones, "8-NN" all eight. Neighbours are
the immediate ones in the full-resolution image. Where two representatives' neighbourhoods meet,
a pixel is measured once, so S2 can hold fewer than k * |S_eta| pixels (the shortfall of Table V).
"""

from __future__ import annotations

import numpy as np

from ..._validate import check_choice

#: Neighbour offsets (d_row, d_col) of each neighbourhood, in emission order.
OFFSETS: dict[str, tuple[tuple[int, int], ...]] = {
    "square": ((-1, -1), (-1, 1), (1, -1), (1, 1)),
    "diamond": ((-1, 0), (0, -1), (0, 1), (1, 0)),
    "8nn": ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)),
}
NEIGHBOURHOODS = tuple(OFFSETS)


def resolve_neighbourhood(k: int, neighbourhood: str | None, *, name: str = "neighbourhood") -> str:
    """Check that k and the neighbourhood agree (k = 4: square or diamond; k = 8: 8nn); None
    picks the default, square for k = 4 and 8nn for k = 8. ``name`` is the keyword the caller
    was given it as, for the messages."""
    if isinstance(k, bool) or k not in (4, 8):
        raise ValueError(f"k must be 4 or 8; got {k!r}")
    if neighbourhood is None:
        return "square" if k == 4 else "8nn"
    check_choice(neighbourhood, name=name, choices=NEIGHBOURHOODS)
    if len(OFFSETS[neighbourhood]) != k:
        allowed = "'square' or 'diamond'" if k == 4 else "'8nn'"
        raise ValueError(f"{name} {neighbourhood!r} has {len(OFFSETS[neighbourhood])} neighbours "
                         f"but k={k}; for k={k} use {allowed}")
    return neighbourhood


def expand_representatives(selected: np.typing.ArrayLike, rows: np.typing.ArrayLike, cols: np.typing.ArrayLike, neighbourhood: str,
                           size: tuple[int, int]) -> np.typing.NDArray[np.int64]:
    """S2: the k-NN expansion of the selected representatives.

    Representatives are visited in raster order of the pilot grid and their neighbours in the
    neighbourhood's offset order; a neighbour is skipped when outside the image, on the pilot
    grid, or already emitted. Returns flat indices in emission order.
    """
    check_choice(neighbourhood, name="neighbourhood", choices=NEIGHBOURHOODS)
    height, width = size
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    selected = np.asarray(selected, dtype=bool).reshape(rows.size, cols.size)
    rep_r, rep_c = np.nonzero(selected)
    offsets = np.asarray(OFFSETS[neighbourhood], dtype=np.int64)
    r = (rows[rep_r][:, None] + offsets[None, :, 0]).ravel()
    c = (cols[rep_c][:, None] + offsets[None, :, 1]).ravel()
    inside = (r >= 0) & (r < height) & (c >= 0) & (c < width)
    r, c = r[inside], c[inside]
    on_pilot_row = np.zeros(height, dtype=bool)
    on_pilot_row[rows] = True
    on_pilot_col = np.zeros(width, dtype=bool)
    on_pilot_col[cols] = True
    keep = ~(on_pilot_row[r] & on_pilot_col[c])
    flat = r[keep] * width + c[keep]
    # Keep each pixel's first emission, in emission order (the reference may sort; the kernel
    # decides "already emitted" from the neighbours of earlier representatives instead).
    _, first = np.unique(flat, return_index=True)
    return flat[np.sort(first)]
