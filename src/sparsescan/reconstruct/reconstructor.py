"""What a reconstructor is: its entry (:class:`Reconstructor`), declared once, beside its solver.

A solver's file declares its options record (real defaults, which its keyword signature reads
back, so each default is written once) and, after the solver, its entry::

    L1_TV2 = Reconstructor("l1-tv2", l1_tv2, L1TV2Options, "L1 of second differences ...",
                           iterative=True, total_iterations=True, fixed={"variant": "L1"})

:mod:`sparsescan.reconstruct.registry` lists the entries; ``reconstruct()``, the CLI's
``--reconstructor`` and its options, experiment specs and the two-stage sampler's intermediate
step read them.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validate import short_repr
from ..acquisition import Acquisition
from ..limits import check_image_size, check_memory
from ..options import OptionError, OptionsRecord


@dataclass(frozen=True)
class NoOptions(OptionsRecord):
    """A method without options (the interpolations)."""


@dataclass(frozen=True)
class Reconstructor:
    """One reconstruction method.

    ``function(acquisition, callback=..., **fixed, **options)`` returns ``(depth,
    ReconstructionInfo)``; ``options`` is its options record type; ``iterative`` says whether it
    has iterations to cap or draw a progress bar of; ``total_iterations`` whether it knows its
    iteration total up front (the ADMM solvers count per scale); ``fixed`` the options the
    method's name fixes (l1-tv2 / l1-tv2-diag: the variant), refused if given.
    """

    name: str
    function: Callable[..., Any]
    options: type[OptionsRecord]
    description: str
    iterative: bool = False
    total_iterations: bool = False
    fixed: Mapping[str, Any] = field(default_factory=dict)
    option_names: frozenset[str] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.options, type) and issubclass(self.options, OptionsRecord)):
            raise TypeError(f"reconstructor {self.name!r}: options must be an OptionsRecord dataclass")
        object.__setattr__(self, "option_names", frozenset(self.options.field_names()))

    def options_from(self, options: Mapping[str, Any]) -> OptionsRecord:
        """The checked options record of ``options`` (an option the method does not take refused).

        Parameters
        ----------
        options : mapping
            Keyword options.

        Returns
        -------
        OptionsRecord
            The method's checked record.

        Raises
        ------
        OptionError
            An option the method does not take or one its name fixes.
        ValueError, TypeError
            A value outside what the field allows (naming it).
        """
        for name in self.fixed:
            if name in options:
                raise OptionError(f"the {name} is chosen by the method name: {self.name!r} fixes "
                                  f"{name}={self.fixed[name]!r}")
        return self.options.from_options(options, owner=f"reconstructor {self.name!r}")

    def signature(self) -> inspect.Signature:
        """The keyword signature of this method's options, generated from its record.

        Returns
        -------
        inspect.Signature
            Keyword-only parameters with the record's defaults and types.
        """
        return self.options.signature()

    def run(self, acquisition: Acquisition, record: OptionsRecord, callback: Callable[..., Any] | None = None
            ) -> tuple[Any, Any]:
        """Reconstruct ``acquisition`` with the checked options ``record``.

        Parameters
        ----------
        acquisition : Acquisition
            The samples.
        record : OptionsRecord
            The checked options (:meth:`options_from`).
        callback : callable or None
            The progress callback (``sparsescan.reconstruct``'s module docstring).

        Returns
        -------
        tuple
            ``(depth, ReconstructionInfo)``.

        Raises
        ------
        OptionError
            When ``record`` is not this method's options record.
        ValueError
            An acquisition no sampler could have made (:func:`check_samples`), one whose image
            needs more than the memory budget (``sparsescan.limits.check_memory``), or an
            estimate that is not finite everywhere (a penalty so large that the iteration
            overflows, ``gamma=1e308``): named, never returned.
        """
        self.options.require(record, owner=f"reconstructor {self.name!r}")
        check_samples(acquisition)
        check_memory(*acquisition.shape, stage=self.name, what=f"{self.name} reconstruction")
        options = record.as_kwargs()
        given = ", ".join(f"{name}={short_repr(value)}" for name, value in options.items()
                          if isinstance(value, (int, float, str)))
        try:
            depth, info = self.function(acquisition, callback=callback, **self.fixed, **options)
        except ArithmeticError as exc:  # a penalty that underflows to 0 (penalty_decay=5e-324), ...
            raise ValueError(f"{self.name} diverged: {type(exc).__name__} ({exc}) with {given}; use weights and "
                             "penalties nearer the defaults") from None
        if not np.isfinite(depth).all():
            raise ValueError(f"{self.name} diverged: {int(np.count_nonzero(~np.isfinite(depth)))} pixels of its "
                             f"estimate are not finite ({given}); use smaller weights or penalties")
        return depth, info


def check_samples(acquisition: Acquisition) -> None:
    """Refuse an acquisition no sampler could have made, before anything is allocated for it: an
    image over :mod:`sparsescan.limits`, an index outside it, or a value outside the normalised
    depth range [0, 1] (NaN marks a no-return).

    Parameters
    ----------
    acquisition
        The samples to reconstruct from.

    Raises
    ------
    ValueError
        The first of these defects, with what is allowed.
    """
    height, width = check_image_size(*acquisition.shape, what="acquisition image")
    indices, values = acquisition.indices, acquisition.values
    if indices.size == 0:
        raise ValueError("the acquisition holds no samples")
    low, high = int(indices.min()), int(indices.max())
    if low < 0 or high >= height * width:
        raise ValueError(f"acquisition indices must lie in [0, {height * width}) for shape {height}x{width}; "
                         f"got range [{low}, {high}]")
    known = values[~np.isnan(values)]
    outside = int(np.count_nonzero(~((known >= 0.0) & (known <= 1.0))))  # inf is outside
    if outside:
        raise ValueError(f"{outside} of {values.size} sample values lie outside the normalised depth range [0, 1] "
                         f"(min {known.min():.6g}, max {known.max():.6g}); NaN marks a no-return")


__all__ = ["NoOptions", "Reconstructor", "check_samples"]
