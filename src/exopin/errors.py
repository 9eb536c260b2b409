"""The project's exceptions.

Every error a user can cause (a bad URDF, a trajectory with NaN, an infeasible impedance target,
an unknown configuration key) raises a subclass of :class:`ExopinError` whose message says what is
wrong and what to do. Each class also subclasses the matching built-in exception, so that
``except ValueError`` keeps working for callers who do not know exopin.
"""

from __future__ import annotations


class ExopinError(Exception):
    """Base class of every exception raised by exopin on purpose."""


class RobotError(ExopinError, ValueError):
    """A robot model that cannot be loaded or is not physically valid."""


class RobotFileNotFound(RobotError, FileNotFoundError):
    """A URDF (or a mesh it names) that does not exist."""


class JointNotFound(RobotError):
    """A joint name that the model does not have.

    Attributes:
        name: the name that was asked for.
        available: the joint names the model has.
    """

    def __init__(self, name: str, available: list[str] | tuple[str, ...]):
        self.name = name
        self.available = list(available)
        super().__init__(
            f"joint {name!r} does not exist in the model; available joints: "
            + ", ".join(self.available)
        )

    def __reduce__(self):  # picklable, so that it crosses from a worker process intact
        return type(self), (self.name, self.available)


class TrajectoryError(ExopinError, ValueError):
    """A gait reference that cannot be read or does not fit the robot."""


class ConfigError(ExopinError, ValueError):
    """A configuration value or key that is wrong (unknown key, wrong type, out of range)."""


class ImpedanceError(ExopinError, ValueError):
    """An impedance profile or target that is not valid (not symmetric, not positive definite)."""


class InfeasibleImpedance(ImpedanceError):
    """An impedance design problem that has no solution under the requested conditions."""


class UncertifiedImpedance(ImpedanceError):
    """An impedance profile whose stability certificate fails (at the period it is used with)."""


class OutputError(ExopinError, OSError):
    """An output path that cannot be written (a file where a folder is wanted, no permission)."""


class SolverError(ExopinError, RuntimeError):
    """A numerical solver that failed or is not available."""


class MissingExtra(ExopinError, ImportError):
    """An optional dependency that a feature needs is not installed (install the extra it names)."""


class SimulationDiverged(ExopinError, RuntimeError):
    """A closed-loop run whose state became non-finite or ran away.

    Attributes:
        controller: the name of the controller that was running.
        time: the simulated time [s] at which the divergence was detected.
        detail: what ran away, and what to try.
    """

    def __init__(self, controller: str, time: float, detail: str):
        self.controller = controller
        self.time = time
        self.detail = detail
        super().__init__(f"controller {controller!r} diverged at t = {time:.3f} s: {detail}")

    def __reduce__(self):  # picklable, so that it crosses from a worker process intact
        return type(self), (self.controller, self.time, self.detail)
