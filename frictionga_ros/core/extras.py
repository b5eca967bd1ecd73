"""The optional features and the one guard of their imports.

``pip install .`` is what the graph, the bag, the report and its figures and the in-process
runs need. Each feature below needs packages of its own, installed with the extra it names
(``pip install '.[mujoco]'``; scripts/test.sh installs them all). :func:`need` imports a
feature's module, or raises :class:`MissingExtra`, one line naming the feature, the package
and the command that installs it; the ``frictionga`` command turns it into that line and
exit status 2, before any node starts.
"""
from __future__ import annotations

import importlib

from .spec import ParameterError

#: feature -> (what it is, the module it imports, the PyPI package, the extra)
FEATURES = {
    "mujoco": ("the MuJoCo plant (engine: mujoco)", "mujoco", "mujoco", "mujoco"),
    "parquet": ("sweeps (their Parquet store)", "pyarrow", "pyarrow", "sweep"),
    "dask": ("sweeps on a Dask cluster (--dask)", "distributed", "dask[distributed]", "sweep"),
    "live": ("the live view (the viewer node, frictionga run --live, frictionga play)",
             "foxglove", "foxglove-sdk", "live"),
}


class MissingExtra(ParameterError):
    """An optional feature was asked for without its packages installed."""


def need(feature: str):
    """The module ``feature`` imports (FEATURES), imported; MissingExtra if it is missing."""
    what, module, package, extra = FEATURES[feature]
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(f"{what} needs the package {package}, which is not installed: "
                           f"pip install 'frictionga_ros[{extra}]' (from a checkout: pip "
                           f"install -e '.[{extra}]')") from None


def for_params(p) -> None:
    """What a parameter set's run needs of the features: MissingExtra before it starts."""
    if getattr(p, "engine", "native") == "mujoco":
        need("mujoco")
