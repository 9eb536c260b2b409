"""exopin: design and test controllers of gait-rehabilitation exoskeletons in simulation.

The public API (:mod:`exopin.api`) in one namespace:

- :class:`Scenario`, :func:`simulate`, :class:`Results`: build a scenario from the shipped defaults,
  TOML files and keywords; run controllers in it; get their logs, metrics, figures, animation.
- :func:`load_robot`, :func:`load_config`: an exoskeleton from a URDF or example-robot-data; a
  validated configuration.
- :func:`design_impedance`, :class:`ImpedanceTargets`, :func:`certify`, :func:`load_design`:
  design a variable impedance that satisfies the Theorem-2 conditions, and check any profile.
- :data:`CONTROLLER_NAMES` and the project's exceptions (:mod:`exopin.errors`).

>>> import exopin
>>> exopin.CONTROLLER_NAMES
('imp-asmc', 'imp-smc', 'imp-ctc', 'asmc', 'smc', 'ctc', 'astsm')

Names other than the exceptions are imported on first use (``import exopin`` stays light).
"""

import os as _os

# exopin's linear algebra is thousands of tiny (3×3 to 9×9) products and solves; a multi-threaded
# BLAS only adds overhead there, and on a loaded machine its spinning threads can stall a call for
# seconds. Unless the user chose otherwise, and if numpy is not loaded yet, use one thread.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

from typing import TYPE_CHECKING  # noqa: E402

from exopin.errors import (  # noqa: E402 - after the thread settings
    ConfigError,
    ExopinError,
    ImpedanceError,
    InfeasibleImpedance,
    JointNotFound,
    MissingExtra,
    OutputError,
    RobotError,
    RobotFileNotFound,
    SimulationDiverged,
    SolverError,
    TrajectoryError,
    UncertifiedImpedance,
)

#: The public names imported on first use, and the module of each.
_LAZY = {
    "KEYWORDS": "exopin.api",
    "Results": "exopin.api",
    "Scenario": "exopin.api",
    "simulate": "exopin.api",
    "load_robot": "exopin.model.robot",
    "Robot": "exopin.model.robot",
    "load_config": "exopin.io.config",
    "CONTROLLER_NAMES": "exopin.scenario.controllers",
    "design_impedance": "exopin.impedance.search",
    "ImpedanceTargets": "exopin.impedance.targets",
    "ImpedanceDesign": "exopin.impedance.result",
    "load_design": "exopin.impedance.result",
    "certify": "exopin.impedance.certificate",
}

if TYPE_CHECKING:  # for type checkers and documentation tools, which do not run __getattr__
    from exopin.api import KEYWORDS, Results, Scenario, simulate
    from exopin.impedance.certificate import certify
    from exopin.impedance.result import ImpedanceDesign, load_design
    from exopin.impedance.search import design_impedance
    from exopin.impedance.targets import ImpedanceTargets
    from exopin.io.config import load_config
    from exopin.model.robot import Robot, load_robot
    from exopin.scenario.controllers import CONTROLLER_NAMES


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("exopin")
    except PackageNotFoundError:  # a source tree on PYTHONPATH, not installed
        return "0+unknown"


__version__ = _version()


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'exopin' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "CONTROLLER_NAMES",
    "ConfigError",
    "ExopinError",
    "ImpedanceDesign",
    "ImpedanceError",
    "ImpedanceTargets",
    "InfeasibleImpedance",
    "JointNotFound",
    "KEYWORDS",
    "MissingExtra",
    "OutputError",
    "Results",
    "Robot",
    "RobotError",
    "RobotFileNotFound",
    "Scenario",
    "SimulationDiverged",
    "SolverError",
    "TrajectoryError",
    "UncertifiedImpedance",
    "__version__",
    "certify",
    "design_impedance",
    "load_config",
    "load_design",
    "load_robot",
    "simulate",
]
