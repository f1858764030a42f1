"""Every sampler the library has, listed once: the registry of the entries their files declare.

An entry (:class:`~sparsescan.sampling.sampler.Sampler`, declared beside its function with
``@declares``) gives the sampling function, its options record, the pattern kind it stores
(Sec. III-B: none, representatives, full), its memory model (eq. 20 "grid", eq. 15 "irregular",
eq. 31 "knn"), whether it draws at random, how a decoder rebuilds its positions from the stored
pattern code (``layout``), how an experiment budget enters its options, and its help line.

``sparsescan.sample``, the CLI (its ``--sampler`` choices and every sampler option), experiment
specs and trials, ``budget``, ``timing``, the frame container and the reports read this table;
nothing else lists samplers. Adding a sampler is one file plus three lines here: its import, its
name in the list below, its record in ``__all__`` (docs/adding-a-sampler.md).
"""

from __future__ import annotations

from .._validate import add_entry
from ..budget import register_memory_model
from .grid import GridOptions, grid_sampler
from .jittered import JitteredOptions, jittered_sampler
from .knn import KnnAdditiveOptions, KnnOptions, knn_additive_sampler, knn_sampler
from .oracle import OracleOptions, oracle_sampler
from .random import RandomOptions, random_sampler
from .sampler import PatternLayout, Sampler
from .streaming import KnnStreamingOptions, knn_streaming_sampler
from .temporal import TemporalOptions, temporal_sampler
from .temporal_knn import TemporalKnnOptions, temporal_knn_sampler
from .twostage import TwoStageOptions, twostage_rgb_sampler, twostage_sampler

SAMPLERS: dict[str, Sampler] = {}


def register(entry: Sampler) -> Sampler:
    """Add ``entry`` to the registry (and its memory model to ``sparsescan.budget``).

    Parameters
    ----------
    entry : Sampler
        The new sampler's entry.

    Returns
    -------
    Sampler
        ``entry``.

    Raises
    ------
    TypeError
        When ``entry`` is no Sampler.
    ValueError
        When a sampler of that name is registered already.
    """
    add_entry(SAMPLERS, entry, kind=Sampler, what="sampler")
    register_memory_model(entry.name, entry.memory_model)
    return entry


for _entry in (grid_sampler, random_sampler, jittered_sampler, oracle_sampler, knn_sampler, knn_additive_sampler,
               knn_streaming_sampler, temporal_sampler, temporal_knn_sampler, twostage_sampler, twostage_rgb_sampler):
    register(_entry)


def sampler(name: str) -> Sampler:
    """The entry of ``name``; a ValueError lists the registered samplers.

    Parameters
    ----------
    name : str
        A registered sampler.

    Returns
    -------
    Sampler
        Its entry.

    Raises
    ------
    ValueError
        When ``name`` is not registered.
    """
    try:
        return SAMPLERS[name]
    except (KeyError, TypeError):
        raise ValueError(f"sampler must be one of {', '.join(SAMPLERS)}; got {name!r}") from None


__all__ = ["GridOptions", "JitteredOptions", "KnnAdditiveOptions", "KnnOptions", "KnnStreamingOptions",
           "OracleOptions", "PatternLayout", "RandomOptions", "SAMPLERS", "Sampler", "TemporalKnnOptions",
           "TemporalOptions", "TwoStageOptions", "register", "sampler"]
