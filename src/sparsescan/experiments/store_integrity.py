"""What a results store's rows must be before a report trusts them.

SQLite keeps any value in any column, so a store written by hand, damaged, or from elsewhere can
hold text where a number belongs, integers past any image, JSON nested a hundred thousand deep,
or a trial whose configuration no longer matches its hash. :func:`check_trial_row` and
:func:`stored_json` refuse each with a :class:`StoreError` naming the row and what is wrong, so
such a store is reported as damaged, never as if sound.
"""

from __future__ import annotations

import json
import math
from typing import Any

from .._validate import short_repr
from ..limits import MAX_IMAGE_SIDE
from .spec_hashing import canonical_json, config_hash
from .spec_limits import MAX_SEED
from .store_connection import StoreError
from .store_schema import _INPUT_COLUMNS, TRIAL_COLUMNS

#: The largest integer a count column may hold (SQLite's own largest; a count is never negative).
MAX_STORED_INTEGER = 2**63 - 1
#: The bounds of the integer columns that have their own (the rest: 0..MAX_STORED_INTEGER; a
#: custom trial function may count what it likes in ``samples``).
_INTEGER_BOUNDS = {"seed": (0, MAX_SEED), "height": (1, MAX_IMAGE_SIDE), "width": (1, MAX_IMAGE_SIDE),
                   "bits": (1, 16), "converged": (0, 1)}
#: The real columns that are shares, in [0, 1].
_SHARES = ("valid_fraction", "ratio_achieved", "ratio")
#: The columns that hold JSON text, and what their value must be.
_JSON_COLUMNS = {"config": dict, "sampler_params": dict, "reconstructor_options": dict, "extra": dict,
                 "crop": list}
#: How deep stored JSON may nest (a trial's config is three levels deep).
MAX_JSON_DEPTH = 32


def stored_json(text: object, *, what: str) -> Any:
    """The JSON value stored as ``text``, refused when it is no JSON or nests past MAX_JSON_DEPTH.

    Parameters
    ----------
    text
        The stored text.
    what
        What it is, for the message ("spec 'x'", "trial ... config").

    Returns
    -------
    object
        The parsed value.

    Raises
    ------
    StoreError
        Not a string, not JSON, or nested too deeply.
    """
    if not isinstance(text, str):
        raise StoreError(f"{what} is stored as {type(text).__name__}, not JSON text")
    depth = deepest = 0
    in_string = escaped = False
    for character in text:  # the nesting is measured before json recurses into it
        if in_string:
            if escaped:
                escaped = False
            elif character == "\\":
                escaped = True
            elif character == '"':
                in_string = False
            continue
        if character == '"':
            in_string = True
        elif character in "[{":
            depth += 1
            deepest = max(deepest, depth)
            if deepest > MAX_JSON_DEPTH:
                raise StoreError(f"{what} nests deeper than {MAX_JSON_DEPTH} levels: the store is damaged")
        elif character in "]}":
            depth -= 1
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise StoreError(f"{what} is not valid JSON ({str(exc)[:80]}): the store is damaged") from None


def check_trial_row(row: dict[str, Any], *, store: object) -> dict[str, Any]:
    """``row`` (one ``trials`` row) when every column holds what the layout says.

    Parameters
    ----------
    row
        The row as read, column name -> value.
    store
        The store's path, for the message.

    Returns
    -------
    dict
        ``row``.

    Raises
    ------
    StoreError
        A value of the wrong type, an integer outside its bounds, a share outside [0, 1], JSON
        that is damaged, or a configuration that does not match its hash or its input columns.
    """
    label = f"{store}: trial {str(row.get('config_hash'))[:12]!r} (seed {str(row.get('seed'))[:24]})"
    for name, declared in TRIAL_COLUMNS:
        value = row.get(name)
        if value is None:
            if "NOT NULL" in declared:
                raise StoreError(f"{label} has no {name}: the store is damaged")
            continue
        kind = declared.split()[0]
        if kind == "INTEGER":
            low, high = _INTEGER_BOUNDS.get(name, (0, MAX_STORED_INTEGER))
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise StoreError(f"{label} holds {short_repr(value)} in {name}, which must be an integer in "
                                 f"[{low}, {high}]: the store is damaged")
        elif kind == "REAL":
            if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
                raise StoreError(f"{label} holds {short_repr(value)} in {name}, which must be a number: "
                                 "the store is damaged")
            if name in _SHARES and not 0.0 <= value <= 1.0:
                raise StoreError(f"{label} holds {short_repr(value)} in {name}, which must lie in [0, 1]: "
                                 "the store is damaged")
        elif not isinstance(value, str):
            raise StoreError(f"{label} holds {short_repr(value)} in {name}, which must be text: the store is damaged")
    parsed = {name: stored_json(row[name], what=f"{label} {name}")
              for name in _JSON_COLUMNS if row.get(name) is not None}
    for name, value in parsed.items():
        if not isinstance(value, _JSON_COLUMNS[name]):
            raise StoreError(f"{label} {name} must be a JSON {_JSON_COLUMNS[name].__name__}; the store is damaged")
    config = parsed["config"]
    if config_hash(config) != row["config_hash"]:
        raise StoreError(f"{label}: its configuration does not match its hash (edited or damaged); "
                         "the store cannot be reported as sound")
    for name, _ in _INPUT_COLUMNS:
        stored = config.get(name)
        stored = canonical_json(stored) if isinstance(stored, (dict, list)) else stored
        if stored != row.get(name):
            raise StoreError(f"{label}: column {name} ({short_repr(row.get(name))}) differs from its configuration "
                             f"({short_repr(stored)}): the store is damaged")
    return row


__all__ = ["MAX_JSON_DEPTH", "MAX_STORED_INTEGER", "check_trial_row", "stored_json"]
