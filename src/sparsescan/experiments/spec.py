"""Experiment specifications: a declared grid of scenes x samplers x budgets x reconstructors x trials.

A spec expands into *trials*: each trial is a JSON-serialisable ``config`` dict plus an integer
``seed``. The config holds every input that changes the result, canonicalised (sorted keys, no
whitespace) and hashed with sha256; ``(config_hash, seed)`` is the trial's key in the results store,
so the same inputs are never computed twice and different inputs can never share a row.

A budget is either a sampling ratio ``xi`` or a target compression ratio ``chi``. A ``chi`` budget
is converted through the memory model (``sparsescan.budget.max_ratio``, Table IV) of the sampler's
storage family ("grid", "irregular" or "knn"); where the model says the memory cannot hold any
sample (``None``) the cell is *infeasible*: no trial is run and the report prints N/A.

Specs load from TOML (:func:`load_spec`) or are built in Python (:class:`ExperimentSpec`); the
paper's presets live in :mod:`sparsescan.experiments.presets`.
"""

from __future__ import annotations

import os
import tomllib

# The spec is split by concern (spec_limits, spec_fields, spec_hashing, spec_axes, spec_grid); this
# module reads specs from TOML.
from ..files import FileRefusedError, read_input
from .spec_fields import SpecError
from .spec_grid import ExperimentSpec
from .spec_limits import MAX_SPEC_BYTES



def load_spec(path: str | os.PathLike[str]) -> ExperimentSpec:
    """Read a spec from a TOML file.

    Parameters
    ----------
    path
        The TOML file (at most ``MAX_SPEC_BYTES``; the documentation's "Experiments" page shows
        its layout).

    Returns
    -------
    ExperimentSpec
        The checked spec.

    Raises
    ------
    SpecError
        The file cannot be read, is too large, is not TOML, or a field is wrong: the message
        names the file and the field.
    """
    try:
        text = read_input(path, what="spec file", max_bytes=MAX_SPEC_BYTES)
    except FileRefusedError as exc:
        raise SpecError(str(exc)) from None
    return spec_from_toml(text, source=str(path))


def spec_from_toml(text: bytes | str, *, source: str = "spec") -> ExperimentSpec:
    """Read a spec from TOML text.

    Parameters
    ----------
    text
        The TOML document (bytes are read as UTF-8).
    source
        What to call it in error messages (a file name).

    Returns
    -------
    ExperimentSpec
        The checked spec.

    Raises
    ------
    SpecError
        Text that is not TOML, or a wrong field; the message names ``source`` and the field.
    """
    try:
        if isinstance(text, bytes):
            text = text.decode("utf-8")
        data = tomllib.loads(text)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise SpecError(f"{source} is not valid TOML: {exc}") from None
    except RecursionError:
        raise SpecError(f"{source} is not valid TOML: values are nested too deeply") from None
    return ExperimentSpec.from_dict(data, source=source)
