"""Options records: the frozen dataclasses that carry a sampler's or a reconstructor's options.

Each field is declared with :func:`option`, which says what the field is (its Python type, what
values are allowed, its help line); the record checks every field against that in
``__post_init__`` and raises ``ValueError``/``TypeError`` naming the field and what is allowed.
The registries (``sparsescan.sampling.registry``, ``sparsescan.reconstruct.registry``) hold one
record type per method (a sampler's is declared beside its function), and the CLI generates its
options from the same declarations, so a choice is written once.

A record is the single source of its method's options: their defaults (real values, so that
a signature, a CLI flag's ``[default: ...]`` and a docs table all show what runs), checks, help
lines and which of them a sampler stores in ``Acquisition.params`` (:meth:`OptionsRecord.stored`).
Deprecated keywords are renamed from the one table of :mod:`sparsescan.deprecation`.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import numbers
from collections.abc import Mapping
from typing import Any, ClassVar, Self, TypedDict

from ._validate import short_repr
from .deprecation import rename_deprecated

#: What a field may hold, by the ``check`` name given to :func:`option`.
CHECKS = ("any", "fraction", "positive", "nonnegative", "positive_int", "nonnegative_int", "choice", "flag",
          "text", "mapping")

#: Whether a sampler stores a field in ``Acquisition.params``: always; never (how it ran, not what
#: it measured: the engine, a solver's iteration cap); or only when it is not the default (an
#: option added later, so that frames and results written before it existed read the same).
STORED = ("always", "never", "unless_default")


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
    stored: str
    maximum: int


def option(default: Any = dataclasses.MISSING, *, help: str, check: str = "any", choices: tuple[Any, ...] = (),
           optional: bool = False, cli: bool | str = True, stored: str = "always", maximum: int | None = None) -> Any:
    """A record field: ``check`` names the rule, ``choices`` the allowed values of a "choice",
    ``optional`` lets None through (the method picks), ``cli`` False keeps it off the command line
    (arrays, mappings) and a string names its flag where the field's own name would collide;
    ``stored`` (one of :data:`STORED`) whether a sampler records it in its params; ``maximum``
    bounds an integer count (a limit of :mod:`sparsescan.limits`)."""
    if check not in CHECKS:
        raise ValueError(f"check must be one of {CHECKS}; got {check!r}")
    if stored not in STORED:
        raise ValueError(f"stored must be one of {STORED}; got {stored!r}")
    metadata = {"help": help, "check": check, "choices": tuple(choices), "optional": optional, "cli": cli,
                "stored": stored, "maximum": maximum}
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


#: Records made from plain values (:func:`_plain_key`), kept: a record is frozen and its checks
#: depend on nothing but the values, so a loop that samples or reconstructs with the same
#: keywords on every frame pays for the checks once (the k-NN dispatch 4.0-4.1 -> 1.2 us:
#: benchmarks/bench_sample_dispatch.py). At most this many are kept; then they are dropped.
_CHECKED_RECORDS: dict[tuple[Any, ...], Any] = {}
_CHECKED_RECORDS_KEPT = 256
_PLAIN_TYPES = (bool, int, float, str, type(None))


def _plain_key(cls: type, options: Mapping[str, Any]) -> tuple[Any, ...] | None:
    """What identifies a record of ``cls`` made from ``options``, when every value is a plain
    bool, int, float, str or None (a float by its bits, so that -0.0 and 0.0 differ); None for
    anything else (an array, a mapping, an object that could change after it was checked)."""
    key: list[Any] = [cls]
    for name, value in options.items():
        kind = type(value)
        if kind not in _PLAIN_TYPES:
            return None
        key.append((name, kind, value.hex() if kind is float else value))
    return tuple(key)


class OptionsRecord:
    """Base of the options records (each a ``@dataclass(frozen=True)``)."""

    # Declared (not set) so that type checkers see every record as a dataclass, which each
    # subclass is (``@dataclass(frozen=True)`` sets it); the base itself is none.
    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    def __post_init__(self) -> None:
        values = self.__dict__
        checked = {}
        for name, metadata, default, checked_default in type(self)._field_checks():
            value = values[name]
            # A field left at its default (the very object) takes the default's check, made once
            # per class: the same object passes the same check; most fields of a record are.
            checked[name] = checked_default if value is default else check_field(name, value, metadata)
        # The instance's own dict: the generated frozen __init__ refuses attribute assignment.
        values.update(checked)
        self.check()

    @classmethod
    def _field_checks(cls) -> tuple[tuple[str, Mapping[str, Any], Any, Any], ...]:
        """(name, declaration, default, the default as its check returns it) per field, computed
        once per class; a required field, or a default its own check refuses, gets a default no
        value can be (so it is checked every time, and refused as before)."""
        checks = cls.__dict__.get("_FIELD_CHECKS")
        if checks is None:
            unmatched = object()
            rows = []
            for item in dataclasses.fields(cls):
                default, checked = unmatched, unmatched
                if item.default is not dataclasses.MISSING:
                    try:
                        default, checked = item.default, check_field(item.name, item.default, item.metadata)
                    except (ValueError, TypeError):
                        default, checked = unmatched, unmatched
                rows.append((item.name, item.metadata, default, checked))
            checks = tuple(rows)
            type.__setattr__(cls, "_FIELD_CHECKS", checks)
        return checks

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
    def from_options(cls, options: Mapping[str, Any], *, owner: str) -> Self:
        """The record of ``options``; an unknown keyword is refused naming what ``owner`` takes.

        Parameters
        ----------
        options : mapping
            Keyword options; a deprecated name (:mod:`sparsescan.deprecation`) is renamed with a
            DeprecationWarning.
        owner : str
            Who takes them, for the messages ("sampler 'knn'").

        Returns
        -------
        OptionsRecord
            The checked record; for plain values (bool, int, float, str, None) the same frozen
            record each time they are the same.

        Raises
        ------
        OptionError
            An option the record does not take, or a required one missing.
        ValueError, TypeError
            A value outside what its field allows (naming it).
        """
        key = _plain_key(cls, options)
        if key is not None:
            record = _CHECKED_RECORDS.get(key)
            if record is not None:
                return record
        _, names, required = cls._plan()
        if not names.issuperset(options):
            key = None  # a deprecated name warns on every call
            options = rename_deprecated(options, names)
            unknown = sorted(set(options) - names)
            if unknown:
                raise OptionError(f"{owner} does not take {', '.join(unknown)}; it takes "
                                  f"{', '.join(cls.field_names()) or 'no options'}")
        missing = [name for name in required if name not in options]
        if missing:
            raise OptionError(f"{owner} needs {', '.join(missing)}")
        record = cls(**options)
        if key is not None:
            if len(_CHECKED_RECORDS) >= _CHECKED_RECORDS_KEPT:
                _CHECKED_RECORDS.clear()
            _CHECKED_RECORDS[key] = record
        return record

    @classmethod
    def signature(cls) -> inspect.Signature:
        """The keyword signature these options make, generated from the fields.

        Returns
        -------
        inspect.Signature
            Keyword-only parameters with the fields' defaults (none for a required one) and types.
        """
        return inspect.Signature([
            inspect.Parameter(item.name, inspect.Parameter.KEYWORD_ONLY, annotation=item.type,
                              default=inspect.Parameter.empty if item.default is dataclasses.MISSING else item.default)
            for item in dataclasses.fields(cls)])

    @classmethod
    def require(cls, record: object, *, owner: str) -> None:
        """Refuse anything but a record of this type, for a method that trusts its checked record.

        Parameters
        ----------
        record : object
            What the method was handed.
        owner : str
            The method, for the message ("sampler 'knn'").

        Raises
        ------
        OptionError
            When ``record`` is no ``cls``.
        """
        if not isinstance(record, cls):
            raise OptionError(f"{owner} runs with a {cls.__name__} record (its entry's options_from, or the "
                              f"keyword function: sparsescan.sample / reconstruct); got {type(record).__name__}")

    def as_kwargs(self) -> dict[str, Any]:
        """The options as keyword arguments (a new shallow dict: no deep copy of arrays)."""
        kwargs = self.__dict__.get("_kwargs")
        if kwargs is None:
            kwargs = {name: getattr(self, name) for name, _ in type(self)._plan()[0]}
            object.__setattr__(self, "_kwargs", kwargs)  # the record is frozen: computed once
        return dict(kwargs)

    def stored(self) -> dict[str, Any]:
        """The options a sampler records in ``Acquisition.params``, by each field's ``stored``.

        Returns
        -------
        dict
            Field name -> value (a new dict).
        """
        stored = self.__dict__.get("_stored")
        if stored is None:
            rules = type(self).__dict__.get("_STORED_RULES")
            if rules is None:  # (name, keep always, default) of the stored fields: once per class
                rules = tuple((item.name, item.metadata["stored"] == "always", item.default)
                              for item in dataclasses.fields(self) if item.metadata["stored"] != "never")
                type.__setattr__(type(self), "_STORED_RULES", rules)
            values = self.__dict__
            stored = {name: values[name] for name, always, default in rules if always or values[name] != default}
            object.__setattr__(self, "_stored", stored)
        return dict(stored)


#: What each check allows, as the docs table says it.
_ALLOWED = {"any": "any", "fraction": "in (0, 1)", "positive": "> 0", "nonnegative": ">= 0",
            "positive_int": "integer >= 1", "nonnegative_int": "integer >= 0", "flag": "true or false",
            "text": "text", "mapping": "mapping"}


def options_table(record: type[OptionsRecord]) -> str:
    """The Markdown table of ``record``'s options: name, default, what is allowed, whether a
    sampler stores it, and the help line, all read from the declarations (the docs site's
    options page is built from it).

    Parameters
    ----------
    record : type
        An options record.

    Returns
    -------
    str
        A Markdown table (a line saying there are none for a record without fields).
    """
    items = dataclasses.fields(record)
    if not items:
        return "No options.\n"
    lines = ["| option | default | allowed | stored | description |", "| --- | --- | --- | --- | --- |"]
    for item in items:
        meta = item.metadata
        default = "required" if item.default is dataclasses.MISSING else f"`{item.default!r}`"
        allowed = (" \\| ".join(f"`{choice!r}`" for choice in meta["choices"]) if meta["check"] == "choice"
                   else _ALLOWED[meta["check"]])
        if meta["optional"]:
            allowed += " or `None`"
        stored = {"always": "yes", "never": "no", "unless_default": "unless default"}[meta["stored"]]
        lines.append(f"| `{item.name}` | {default} | {allowed} | {stored} | {meta['help']} |")
    return "\n".join(lines) + "\n"


def cli_fields(record: type[OptionsRecord]) -> list[dataclasses.Field[Any]]:
    """The fields of ``record`` offered on the command line."""
    return [item for item in dataclasses.fields(record)
            if item.metadata.get("cli", True) is not False]


__all__ = ["CHECKS", "STORED", "OptionDeclaration", "OptionError", "OptionsRecord", "check_field", "cli_fields",
           "option", "options_table"]
