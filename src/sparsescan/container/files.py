"""Frames as files: write one, read one (refusing a file larger than any valid frame unread)."""

from __future__ import annotations

import os

from ..acquisition import Acquisition
from ..files import FileRefusedError, read_input, write_output_bytes
from .codec import Frame, pack_frame, unpack_frame
from .header import MAX_FRAME_BYTES, FrameFormatError


def write_frame(path: str | os.PathLike[str], acquisition: Acquisition, *, bits: int = 8) -> int:
    """Write ``acquisition`` to ``path`` as a frame (see :func:`pack_frame`).

    Parameters
    ----------
    path
        The file to write (replaced when it exists).
    acquisition
        The samples of one frame.
    bits
        Bits per stored sample n, 1..16.

    Returns
    -------
    int
        The number of bytes written.
    """
    return write_output_bytes(path, pack_frame(acquisition, bits=bits), what="frame file")


def read_frame(path: str | os.PathLike[str]) -> Frame:
    """Read and decode the frame at ``path`` (see :func:`unpack_frame`).

    Parameters
    ----------
    path
        A ``.ssf`` file.

    Returns
    -------
    Frame
        The decoded frame.

    Raises
    ------
    FrameFormatError
        A file larger than any valid frame (refused unread), anything but a regular file (a pipe,
        a device, a folder, a link loop: :func:`sparsescan.files.read_input`), or any defect of
        its content.
    """
    try:
        data = read_input(path, what="frame file", max_bytes=MAX_FRAME_BYTES)
    except FileRefusedError as exc:
        raise FrameFormatError(str(exc)) from None
    return unpack_frame(data)
