"""Where exopin's shipped data is: in the repository checkout, or inside the installed package.

The repository keeps the exoskeleton URDFs in ``urdf/`` and the example configurations in
``configs/`` at its top level. A wheel carries both under ``exopin/share/``, in the same layout
(``[tool.setuptools.package-dir]`` in ``pyproject.toml`` maps ``exopin.share.urdf`` to ``urdf/``
and ``exopin.share.configs`` to ``configs/``). :func:`shipped_root` is the folder that holds them
either way, so that a path written as ``urdf/exo_leg_3dof.urdf`` or ``configs/rule_gains.toml`` (the
way the configurations and the documentation name them) means the same file from a checkout, an
editable install or an installed wheel, whatever the working directory.

The shipped defaults (``exopin/configs/``) and the gait data (``exopin/data/``, read with
:mod:`importlib.resources`) live inside the package in the repository too; they need no lookup.

Nothing is ever written to these folders: caches go to the user's cache directory
(:func:`exopin.impedance.default.cache_dir`), outputs to the folder a command is given.
"""

from __future__ import annotations

from pathlib import Path

#: The folder of the ``exopin`` package (``src/exopin`` in a checkout).
PACKAGE_DIR = Path(__file__).resolve().parents[1]
#: Where a wheel puts ``urdf/`` and ``configs/``.
INSTALLED_ROOT = PACKAGE_DIR / "share"
#: The checkout's top level, when the package is run from one (``src/exopin`` -> the repository).
CHECKOUT_ROOT = PACKAGE_DIR.parents[1]


def shipped_root() -> Path:
    """The folder holding the shipped ``urdf/`` and ``configs/``.

    Returns:
        ``exopin/share`` of an installed wheel if it has them, else the checkout's top level if it
        has them (a source tree or an editable install). If neither has them (a broken install),
        ``exopin/share``: a lookup then fails with an error that names the file it looked for.

    Example:
        >>> (shipped_root() / "urdf" / "exo_leg_3dof.urdf").is_file()
        True
    """
    for root in (INSTALLED_ROOT, CHECKOUT_ROOT):
        if (root / "urdf").is_dir():
            return root
    return INSTALLED_ROOT


def urdf_dir() -> Path:
    """The folder of the shipped exoskeleton URDFs (``urdf/``)."""
    return shipped_root() / "urdf"


def example_configs_dir() -> Path:
    """The folder of the shipped example configurations (``configs/``)."""
    return shipped_root() / "configs"


def shipped_file(relative: str | Path) -> Path | None:
    """The shipped file at a path relative to :func:`shipped_root`, or None if there is none.

    Args:
        relative: a relative path such as ``"urdf/exo_leg_2dof_sagittal.urdf"`` or
            ``"configs/rule_gains.toml"``; an absolute path is never looked up (None).

    Returns:
        The file's absolute path if it exists (and is a file), else None.

    Example:
        >>> shipped_file("configs/rule_gains.toml").name
        'rule_gains.toml'
        >>> shipped_file("configs/no_such_file.toml") is None
        True
    """
    path = Path(relative).expanduser()
    if path.is_absolute():
        return None
    candidate = shipped_root() / path
    return candidate if candidate.is_file() else None
