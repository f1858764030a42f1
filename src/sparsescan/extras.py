"""The optional parts of the package and the extra that installs each.

The library needs numpy, scipy, PyWavelets and imageio; the command line (click, tqdm), plotting
(matplotlib), point-cloud files (plyfile, pypcd4) and the Dask executor come as extras
(``pip install 'sparsescan[cli]'``, ``[plot]``, ``[pointcloud]``, ``[dask]``, or all of them with
``[all]``). A function that needs one imports it through :func:`import_extra`, so that a missing
package says which extra to install instead of failing with a bare ``ModuleNotFoundError``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: Top-level package -> the extra of pyproject.toml that installs it.
EXTRA_OF = {"click": "cli", "tqdm": "cli", "matplotlib": "plot", "plyfile": "pointcloud", "pypcd4": "pointcloud",
            "dask": "dask", "distributed": "dask"}


class MissingExtraError(ImportError):
    """An optional package a function needs is not installed; the message names the extra."""


def import_extra(module: str, *, purpose: str) -> ModuleType:
    """Import ``module`` (a package of an extra, or one of its submodules).

    Parameters
    ----------
    module : str
        The module to import, e.g. ``"matplotlib.pyplot"``.
    purpose : str
        What needs it, for the message ("writing figures").

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingExtraError
        When it is not installed: the message names the package and the extra to install.
    """
    package = module.partition(".")[0]
    if package not in EXTRA_OF:
        raise ValueError(f"module must belong to one of {', '.join(sorted(EXTRA_OF))}; got {module!r}")
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(f"{purpose} needs the package {package}: pip install 'sparsescan[{EXTRA_OF[package]}]' "
                                f"(or 'sparsescan[all]')") from None


__all__ = ["EXTRA_OF", "MissingExtraError", "import_extra"]
