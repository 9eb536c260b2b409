"""The optional dependencies of the studies, imported when a study needs them.

Simulating and designing need only exopin's core dependencies. Tuning (Optuna) and running a
study on a Dask cluster (``dask.distributed``) need the ``studies`` extra,
``pip install 'exopin[studies]'``; no module imports them at module level, so that everything else
works without them, and a study that needs one that is missing says which extra to install.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from exopin.errors import MissingExtra

#: The command that installs the studies' optional dependencies.
STUDIES_INSTALL = "pip install 'exopin[studies]'"


def import_studies_module(name: str, purpose: str) -> ModuleType:
    """Import an optional dependency of the studies, or say how to install it.

    Args:
        name: the module (``"optuna"``, ``"distributed"``).
        purpose: what needs it, as the message's subject (``"tuning (exopin tune)"``).

    Returns:
        The imported module.

    Raises:
        MissingExtra: the module is not installed (or cannot be imported); the message names
            the extra and the command that installs it.

    Example:
        >>> import_studies_module("json", "a doctest").__name__
        'json'
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise MissingExtra(
            f"{purpose} needs the studies extra: {STUDIES_INSTALL} ({name} is not installed: {exc})"
        ) from exc
