"""exopin: design and test controllers of gait-rehabilitation exoskeletons in simulation."""

import os as _os

# exopin's linear algebra is thousands of tiny (3×3 to 9×9) products and solves; a multi-threaded
# BLAS only adds overhead there, and on a loaded machine its spinning threads can stall a call for
# seconds. Unless the user chose otherwise, and if numpy is not loaded yet, use one thread.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

from exopin.errors import (  # noqa: E402 - after the thread settings
    ConfigError,
    ExopinError,
    ImpedanceError,
    InfeasibleImpedance,
    JointNotFound,
    OutputError,
    RobotError,
    RobotFileNotFound,
    SimulationDiverged,
    SolverError,
    TrajectoryError,
    UncertifiedImpedance,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "ExopinError",
    "ImpedanceError",
    "InfeasibleImpedance",
    "JointNotFound",
    "OutputError",
    "RobotError",
    "RobotFileNotFound",
    "SimulationDiverged",
    "SolverError",
    "TrajectoryError",
    "UncertifiedImpedance",
    "__version__",
]
