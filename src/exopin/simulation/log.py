"""The record of one closed-loop run: every signal on the control grid, saved as ``NAME.npz``."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from exopin.cli.common import atomic_path


@dataclass(eq=False)
class RunLog:
    """Signals of one run, sampled at every control tick t_k = k·dt (arrays of shape (K, n)).

    Attributes:
        controller: the controller's name.
        joint_names: the active joints.
        period: the gait period T [s].
        t: time [s], shape (K,).
        q, qd: true joint angles [rad] and velocities [rad/s] of the plant.
        q_d, qd_d, qdd_d: the therapist's desired trajectory θ_d and its derivatives.
        q_r, qd_r: the reference the controller tracks (θ_r for IMP-*, θ_d otherwise).
        q_h: the patient's intended trajectory θ_h (θ_d for a passive patient).
        tau: the applied (saturated) torque [N·m]; tau_cmd: the torque the controller asked for.
        tau_e: the true interaction torque [N·m]; tau_d: the disturbance [N·m].
        z1, z2, z3: the observer's estimates of θ, θ̇ and the lumped term ψ.
        wall_time_s: the wall-clock time of the run [s].
        extra: controller-specific signals (e.g. ASMC's sliding variable ``S``).
        events: the safety supervisor's events, as dicts (kind, joint, time, stop, value); see
            :mod:`exopin.control.supervisor`. Empty when nothing happened or no supervisor ran.
    """

    controller: str
    joint_names: tuple[str, ...]
    period: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    q_r: np.ndarray
    qd_r: np.ndarray
    q_h: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    tau_e: np.ndarray
    tau_d: np.ndarray
    z1: np.ndarray
    z2: np.ndarray
    z3: np.ndarray
    effort_limit: np.ndarray
    wall_time_s: float = 0.0
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)

    @property
    def stops(self) -> list[dict]:
        """The events that stopped the robot (at most one per condition and tick)."""
        return [e for e in self.events if e["stop"]]

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return float(self.t[1] - self.t[0])

    def steady(self) -> np.ndarray:
        """Boolean mask of the ticks after the first gait cycle."""
        return self.t >= self.period

    def save(self, path: str | Path) -> None:
        """Write the log as an ``.npz`` (atomically).

        Not compressed: zlib shrinks a log of floating-point signals by a fifth only, and takes
        many times as long as the write itself; a reproduction writes fourteen of them.
        """
        arrays = {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if f.name not in ("extra", "controller", "joint_names", "events")
        }
        arrays["events"] = np.array(json.dumps(self.events))
        arrays["controller"] = np.array(self.controller)
        arrays["joint_names"] = np.array(self.joint_names)
        for key, value in self.extra.items():
            arrays[f"extra_{key}"] = value
        with atomic_path(path) as tmp:
            np.savez(tmp, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> RunLog:
        """Read a log written by :meth:`save`."""
        with np.load(path) as data:
            kwargs = {}
            extra = {}
            for key in data.files:
                if key.startswith("extra_"):
                    extra[key[len("extra_") :]] = data[key]
                else:
                    kwargs[key] = data[key]
        kwargs["controller"] = str(kwargs["controller"])
        kwargs["joint_names"] = tuple(str(x) for x in kwargs["joint_names"])
        kwargs["period"] = float(kwargs["period"])
        kwargs["wall_time_s"] = float(kwargs["wall_time_s"])
        kwargs["events"] = json.loads(str(kwargs["events"])) if "events" in kwargs else []
        return cls(extra=extra, **kwargs)
