"""Options records: the frozen dataclasses that carry a sampler's or a reconstructor's options.

Each field is declared with :func:`option`, which says what the field is (its Python type, what
values are allowed, its help line); the record checks every field against that in
``__post_init__`` and raises ``ValueError``/``TypeError`` naming the field and what is allowed.
The registries (``sparsescan.sampling.registry``, ``sparsescan.reconstruct.registry``) hold one
record type per method (a sampler's is declared beside its function), and the CLI generates its
options from the same declarations, so a choice is written once.

Deprecated aliases (one release, NAMES.md): a record lists ``DEPRECATED = {"old": "new"}``;
:meth:`OptionsRecord.from_options` renames an old keyword with a ``DeprecationWarning``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from typing import Any, ClassVar, Self, TypedDict

from ._validate import short_repr, warn_at_caller

#: What a field may hold, by the ``check`` name given to :func:`option`.
CHECKS = ("any", "fraction", "positive", "nonnegative", "positive_int", "nonnegative_int", "choice", "flag",
          "text", "mapping")

#: Renamings of one release (NAMES.md), shared by every record that has the new name.
DEPRECATED_NAMES = {"shape": "neighbourhood", "representatives": "draw", "pilot_fraction": "alpha"}


class OptionError(ValueError, TypeError):
    """An option a method does not take, or one it needs and was not given.

    Both a ValueError (a bad argument to ``sample``/``reconstruct``) and a TypeError (an
    unexpected or missing keyword, as Python itself reports one), so callers that catch either
    keep working.
    """


class OptionDeclaration(TypedDict, total=False):
    """The keyword part of an :func:`option` declaration, for declarations shared by several records."""

    help: str
    check: str
    choices: tuple[Any, ...]
    optional: bool
    cli: bool | str
    maximum: int


def option(default: Any = dataclasses.MISSING, *, help: str, check: str = "any", choices: tuple[Any, ...] = (),
           optional: bool = False, cli: bool | str = True, maximum: int | None = None) -> Any:
    """A record field: ``check`` names the rule, ``choices`` the allowed values of a "choice",
    ``optional`` lets None through (the method picks), ``cli`` False keeps it off the command line
    (arrays, mappings) and a string names its flag where the field's own name would collide;
    ``maximum`` bounds an integer count (a limit of :mod:`sparsescan.limits`)."""
    if check not in CHECKS:
        raise ValueError(f"check must be one of {CHECKS}; got {check!r}")
    metadata = {"help": help, "check": check, "choices": tuple(choices), "optional": optional, "cli": cli,
                "maximum": maximum}
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def _is_real(value: object) -> bool:
    # The exact-type test first: the ABC check is slow, and records are built on every sample().
    return type(value) in (float, int) or (isinstance(value, numbers.Real) and not isinstance(value, bool))


def _is_int(value: object) -> bool:
    return type(value) is int or (isinstance(value, numbers.Integral) and not isinstance(value, bool))


def check_field(where: str, value: Any, metadata: Mapping[str, Any]) -> Any:
    """``value`` checked against a field's declaration; returns it normalised (int, float, str)."""
    check = metadata["check"]
    if value is None and metadata["optional"]:
        return None
    if check == "any":
        return value
    if check == "choice":
        choices = metadata["choices"]
        if isinstance(value, bool) or value not in choices:
            allowed = ", ".join(repr(c) for c in choices)
            suffix = " or None" if metadata["optional"] else ""
            raise ValueError(f"{where} must be one of {allowed}{suffix}; got {short_repr(value)}")
        return value
    if check == "flag":
        if not isinstance(value, bool):
            raise TypeError(f"{where} must be True or False; got {short_repr(value)}")
        return value
    if check == "text":
        if not isinstance(value, str) or not value:
            raise TypeError(f"{where} must be a non-empty string; got {short_repr(value)}")
        return value
    if check == "mapping":
        if not isinstance(value, Mapping):
            raise TypeError(f"{where} must be a mapping of keyword options; got {type(value).__name__}")
        return dict(value)
    if check in ("positive_int", "nonnegative_int"):
        low, high = 1 if check == "positive_int" else 0, metadata.get("maximum")
        if not _is_int(value) or value < low or (high is not None and value > high):
            allowed = f">= {low}" if high is None else f"in [{low}, {high}] (sparsescan.limits)"
            raise ValueError(f"{where} must be an integer {allowed}; got {short_repr(value)}")
        return int(value)
    try:
        real = float(value) if _is_real(value) else math.nan
    except OverflowError:  # an int or Fraction past the largest float
        real = math.inf
    if not math.isfinite(real):
        allowed = _REAL_RANGES.get(check, "")
        raise ValueError(f"{where} must be a finite real number{allowed}; got {short_repr(value)}")
    value = real
    if check == "fraction" and not 0.0 < value < 1.0:
        raise ValueError(f"{where} must be in (0, 1); got {short_repr(value)}")
    if check == "positive" and not value > 0.0:
        raise ValueError(f"{where} must be > 0; got {short_repr(value)}")
    if check == "nonnegative" and not value >= 0.0:
        raise ValueError(f"{where} must be >= 0; got {short_repr(value)}")
    return value


#: What a real-valued check allows, for the message when the value is no finite real at all.
_REAL_RANGES = {"fraction": " in (0, 1)", "positive": " > 0", "nonnegative": " >= 0"}


class OptionsRecord:
    """Base of the options records (each a ``@dataclass(frozen=True)``)."""

    #: Old keyword -> new field, accepted with a DeprecationWarning for one release.
    DEPRECATED: ClassVar[Mapping[str, str]] = {}
    # Declared (not set) so that type checkers see every record as a dataclass, which each
    # subclass is (``@dataclass(frozen=True)`` sets it); the base itself is none.
    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    def __post_init__(self) -> None:
        for name, metadata in type(self)._plan()[0]:
            object.__setattr__(self, name, check_field(name, getattr(self, name), metadata))
        self.check()

    @classmethod
    def _plan(cls) -> tuple[tuple[tuple[str, Mapping[str, Any]], ...], frozenset[str], tuple[str, ...]]:
        """(field name, declaration) pairs, all names, required names: computed once per class."""
        plan = cls.__dict__.get("_PLAN")
        if plan is None:
            fields = dataclasses.fields(cls)
            plan = (tuple((item.name, item.metadata) for item in fields),
                    frozenset(item.name for item in fields),
                    tuple(item.name for item in fields if item.default is dataclasses.MISSING))
            type.__setattr__(cls, "_PLAN", plan)
        return plan

    def check(self) -> None:
        """Checks across fields (override); single-field rules come from the declarations."""

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(name for name, _ in cls._plan()[0])

    @classmethod
    def from_options(cls, options: Mapping[str, Any], *, owner: str, names: frozenset[str] | None = None) -> Self:
        """The record of ``options``; an unknown keyword is refused naming what ``owner`` takes."""
        _, all_names, required = cls._plan()
        names = all_names if names is None else names
        # A frame loop asks for the same options frame after frame: a record (frozen) is checked
        # once per distinct set of plain values given under their own names, and shared.
        own_names = names.issuperset(options)
        key = _record_key(cls, names, options) if own_names else None
        record = _RECORDS.get(key) if key is not None else None
        if record is not None:
            return record  # type: ignore[return-value]
        if not own_names:
            options = rename_deprecated(options, cls.DEPRECATED)
            unknown = sorted(set(options) - names)
            if unknown:
                raise OptionError(f"{owner} does not take {', '.join(unknown)}; it takes "
                                f"{', '.join(cls.field_names()) or 'no options'}")
        missing = [name for name in required if name not in options]
        if missing:
            raise OptionError(f"{owner} needs {', '.join(missing)}")
        record = cls(**options)
        if key is not None:
            if len(_RECORDS) >= _RECORDS_KEPT:
                _RECORDS.clear()
            _RECORDS[key] = record
        return record

    def as_kwargs(self) -> dict[str, Any]:
        """The options as keyword arguments (a new shallow dict: no deep copy of arrays)."""
        kwargs = self.__dict__.get("_kwargs")
        if kwargs is None:
            kwargs = {name: getattr(self, name) for name, _ in type(self)._plan()[0]}
            object.__setattr__(self, "_kwargs", kwargs)  # the record is frozen: computed once
        return dict(kwargs)


_RECORDS: dict[tuple[Any, ...], OptionsRecord] = {}
_RECORDS_KEPT = 256
#: Values a shared record may be keyed on: immutable, and told apart by type (True == 1 == 1.0).
_PLAIN = (str, int, float, bool, type(None))


def _record_key(cls: type, names: frozenset[str], options: Mapping[str, Any]) -> tuple[Any, ...] | None:
    """(record type, names taken, (name, type, value) in order) when every value is plain, else None."""
    key: list[Any] = [cls, names]
    for name, value in options.items():
        kind = type(value)
        if kind not in _PLAIN:
            return None
        key.append((name, kind, value))
    return tuple(key)


def rename_deprecated(options: Mapping[str, Any], aliases: Mapping[str, str]) -> dict[str, Any]:
    """``options`` with each deprecated keyword renamed to its new name (a DeprecationWarning each);
    giving both the old and the new name is an error."""
    out = dict(options)
    for old, new in aliases.items():
        if old in out:
            if new in out:
                raise OptionError(f"give {new}= only; {old}= is its deprecated alias")
            warn_at_caller(f"{old}= is deprecated and will be removed in the next release; use {new}=",
                           DeprecationWarning)
            out[new] = out.pop(old)
    return out


def cli_fields(record: type[OptionsRecord]) -> list[dataclasses.Field[Any]]:
    """The fields of ``record`` offered on the command line."""
    return [item for item in dataclasses.fields(record)
            if item.metadata.get("cli", True) is not False]


__all__ = ["CHECKS", "DEPRECATED_NAMES", "OptionDeclaration", "OptionError", "OptionsRecord", "check_field", "cli_fields", "option",
           "rename_deprecated"]
