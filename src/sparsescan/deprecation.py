"""Every deprecated name the library and the command line still accept, in one table.

Each :class:`Deprecation` says which old name stands for which new one, the release that
deprecated it (``since``) and the release that removes it (``until``). The options records
(:meth:`sparsescan.options.OptionsRecord.from_options`), ``sparsescan.sample``'s method keyword,
the kernel's keyword functions and the command line's hidden flags (``--shape`` ...) all read
:data:`DEPRECATIONS`; nothing else renames a keyword. A test fails once the package version
reaches an ``until``, so that a removal is not forgotten.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from ._validate import warn_at_caller

_T = TypeVar("_T")


class DeprecatedNameConflict(ValueError, TypeError):
    """Both a deprecated name and its new name were given (a ValueError and a TypeError, as an
    unexpected keyword would be)."""


@dataclass(frozen=True)
class Deprecation:
    """``old`` is the deprecated name of ``new``: accepted, with a DeprecationWarning, from release
    ``since`` until release ``until``, which removes it."""

    old: str
    new: str
    since: str
    until: str

    def message(self, old: str | None = None, new: str | None = None) -> str:
        """The warning, with the names shown as ``old`` and ``new`` (default: as keywords, ``shape=``;
        the command line shows its flags)."""
        old = f"{self.old}=" if old is None else old
        new = f"{self.new}=" if new is None else new
        return f"{old} is deprecated since sparsescan {self.since} and will be removed in {self.until}; use {new}"


#: Old name -> its deprecation. The first three are NAMES.md's renamings of sampler options
#: (``shape=``/``--shape`` ...); ``sampler=`` is the old method keyword of ``sparsescan.sample``.
#: All four ship first in the release after 0.1.0 (the changelog's Unreleased section).
DEPRECATIONS: Mapping[str, Deprecation] = {entry.old: entry for entry in (
    Deprecation("shape", "neighbourhood", since="0.2.0", until="0.3.0"),
    Deprecation("representatives", "draw", since="0.2.0", until="0.3.0"),
    Deprecation("pilot_fraction", "alpha", since="0.2.0", until="0.3.0"),
    Deprecation("sampler", "method", since="0.2.0", until="0.3.0"),
)}


def rename_deprecated(options: Mapping[str, Any], names: Collection[str]) -> dict[str, Any]:
    """``options`` with each deprecated keyword whose new name is one of ``names`` renamed to it
    (a DeprecationWarning each, pointed at the caller's line).

    Parameters
    ----------
    options : mapping
        Keyword options as given.
    names : collection of str
        The names the receiver takes (a record's fields, a function's keywords).

    Returns
    -------
    dict
        A new dict; keywords that are neither deprecated nor renamed into ``names`` are left as
        they are (the receiver refuses what it does not take).

    Raises
    ------
    DeprecatedNameConflict
        When an old name and its new name are both given.
    """
    out = dict(options)
    for old in [name for name in out if name in DEPRECATIONS]:
        entry = DEPRECATIONS[old]
        if entry.new not in names:
            continue
        if entry.new in out:
            raise DeprecatedNameConflict(f"give {entry.new}= only; {old}= is its deprecated alias")
        warn_at_caller(entry.message(), DeprecationWarning)
        out[entry.new] = out.pop(old)
    return out


def renamed_keyword(value: _T | None, old_value: _T | None, *, old_name: str, default: _T) -> _T:
    """The value of a keyword also given under its deprecated name ``old_name`` (a key of
    :data:`DEPRECATIONS`), for a function with explicit keywords (the kernel's).

    Parameters
    ----------
    value, old_value
        What was given under the new name and under ``old_name`` (None: not given).
    old_name : str
        The deprecated name.
    default
        The value when neither was given.

    Returns
    -------
    object
        The value to use.

    Raises
    ------
    DeprecatedNameConflict
        When both were given with different values.
    """
    if old_value is None:
        return default if value is None else value
    entry = DEPRECATIONS[old_name]
    warn_at_caller(entry.message(), DeprecationWarning)
    if value is not None and value != old_value:
        raise DeprecatedNameConflict(f"{entry.new}={value!r} and its deprecated alias {old_name}={old_value!r} "
                                     f"disagree; pass {entry.new}= only")
    return old_value


__all__ = ["DEPRECATIONS", "DeprecatedNameConflict", "Deprecation", "rename_deprecated", "renamed_keyword"]
