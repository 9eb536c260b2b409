"""Target impedance schedules over the gait cycle, bounds, and the clinical default.

A target is what the therapist asks for; the design (:mod:`exopin.impedance.design`) returns the
certified profile closest to it. Each of M_d*, C_d*, K_d* is a :class:`MatrixSchedule`: symmetric
positive-definite n×n matrices at given phases, joined by periodic linear interpolation (a convex
combination of positive-definite matrices stays positive definite). Phase convention of the gait:
φ = 0 at heel strike, stance ≈ 0–60 %, swing ≈ 60–100 %.

**The default: stiff in stance, compliant in swing.** The reasoning, after the rehabilitation
literature the paper's introduction cites: in stance the leg carries the body, and a robot that
yields there lets a weak knee buckle or the hip collapse, so guidance must be firm; in swing the
limb is unloaded, and a robot that imposes its own trajectory there makes the patient passive,
while assist-as-needed training (the Lokomat and LOPES line of work) asks the robot to let an
able patient lead the swing (hip flexion, knee flexion for foot clearance) and to help only when
they deviate a lot. The Lokomat did this by switching between a position and a force loop at the
stance/swing transition (paper §1, ref 28); a variable impedance does it without the switch. The
stiffness therefore drops after mid-stance to a swing value, and rises again in terminal swing so
that the leg is stiff at the next heel strike (loading response); damping follows, keeping the
damping ratio ζ = C/(2√(KM)) near 0.6–0.7, and the virtual inertia is lowered in swing so that
the leg feels lighter to the patient. Magnitudes suit the default leg (joint inertias ≈ 1–3 kg·m²):
natural frequencies √(K/M) of 1.5–3 Hz, well below the bandwidth of a 1 kHz inner loop.

Given the robot, each joint's schedule comes from its role
(:func:`exopin.model.roles.identify_joints`: found from the geometry, so any joint naming works):
hip flexion → sagittal hip, hip abduction or rotation → frontal hip, knee → knee, ankle → ankle, no
role → generic (:func:`exopin.model.roles.default_rules` gives them; pass them as ``rules``).
Without the robot, joints are matched by name (lower case), first rule that applies:

====================================  ===================  ===============================
substring in the joint name           schedule             K_d* stance → swing [N·m/rad]
====================================  ===================  ===============================
``abduction``, ``adduction``,         frontal hip          500 → 350 (lateral stability)
``hip_roll``, ``hip_yaw``
``knee``                              knee                 350 → 80
``ankle``, ``plantar``, ``dorsi``     ankle                200 → 50
``flexion``, ``extension``, ``hip``   sagittal hip         400 → 150
anything else                         generic              300 → 150
====================================  ===================  ===============================
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from exopin.errors import ImpedanceError

PROFILE_NAMES = ("M_d", "C_d", "K_d")
PROFILE_UNITS = {"M_d": "kg·m²", "C_d": "N·m·s/rad", "K_d": "N·m/rad"}

#: Default bounds λ_min ≥ lo, λ_max ≤ hi of each profile at every phase.
DEFAULT_BOUNDS = {"M_d": (0.05, 10.0), "C_d": (0.5, 300.0), "K_d": (5.0, 3000.0)}
#: Default relative tolerance: (1 − tol) X̂* ⪯ X ⪯ (1 + tol) X̂* around the target's spline fit.
DEFAULT_TOLERANCE = {"M_d": 0.5, "C_d": 0.5, "K_d": 0.5}
#: Default weights of each profile's distance to its target.
DEFAULT_WEIGHTS = {"M_d": 1.0, "C_d": 1.0, "K_d": 1.0}

_PERIODIC_RTOL = 1e-9


class MatrixSchedule:
    """Symmetric matrices at phases, joined by periodic linear interpolation.

    Args:
        phase: strictly increasing phases in [0, 1], shape (q,). If both 0 and 1 are given, the
            values there must be equal (the schedule is periodic); otherwise the last point is
            joined to the first across φ = 1.
        values: the matrices, shape (q, n, n), symmetric positive definite.
        name: the profile it targets, for messages.
    """

    def __init__(self, phase: ArrayLike, values: ArrayLike, name: str = "X"):
        phase = np.array(phase, dtype=float).ravel()
        values = np.array(values, dtype=float)
        if values.ndim != 3 or values.shape[0] != len(phase) or values.shape[1] != values.shape[2]:
            raise ImpedanceError(
                f"target {name}: expected one n×n matrix per phase ({len(phase)} phases), got "
                f"values of shape {values.shape}"
            )
        if len(phase) == 0 or not np.all(np.isfinite(phase)) or not np.all(np.isfinite(values)):
            raise ImpedanceError(f"target {name}: phases and values must be finite and non-empty")
        if phase[0] < 0.0 or phase[-1] > 1.0 or np.any(np.diff(phase) <= 0.0):
            raise ImpedanceError(
                f"target {name}: phases must increase strictly within [0, 1], got {phase.tolist()}"
            )
        if phase[0] == 0.0 and phase[-1] == 1.0 and len(phase) > 1:
            gap = np.abs(values[-1] - values[0]).max()
            if gap > _PERIODIC_RTOL * max(np.abs(values).max(), 1.0):
                raise ImpedanceError(
                    f"target {name} is not periodic: its value at phase 1 differs from its value "
                    f"at phase 0 by up to {gap:.4g} {PROFILE_UNITS.get(name, '')}; a gait "
                    "schedule must end where it starts (give equal values, or drop phase 1)"
                )
            phase, values = phase[:-1], values[:-1]
        asym = np.abs(values - np.swapaxes(values, 1, 2)).max()
        if asym > 1e-9 * max(np.abs(values).max(), 1.0):
            i = int(np.argmax(np.abs(values - np.swapaxes(values, 1, 2)).max(axis=(1, 2))))
            raise ImpedanceError(
                f"target {name} is not symmetric at phase {phase[i]:.3f} (|X − Xᵀ| up to "
                f"{asym:.3g}): impedance matrices must be symmetric"
            )
        values = 0.5 * (values + np.swapaxes(values, 1, 2))
        eig = np.linalg.eigvalsh(values)
        if np.any(eig[:, 0] <= 0.0):
            i = int(np.argmin(eig[:, 0]))
            raise ImpedanceError(
                f"target {name} is not positive definite at phase {phase[i]:.3f} (smallest "
                f"eigenvalue {eig[i, 0]:.4g} {PROFILE_UNITS.get(name, '')}): every impedance "
                "matrix must be symmetric positive definite"
            )
        self.name = name
        self.phase = phase
        self.values = values
        self.eigenvalue_range = (float(eig[:, 0].min()), float(eig[:, -1].max()))

    @property
    def n(self) -> int:
        """Matrix size."""
        return self.values.shape[1]

    @property
    def is_diagonal(self) -> bool:
        """True when every matrix of the schedule is diagonal."""
        off = self.values - np.einsum("kii->ki", self.values)[:, :, None] * np.eye(self.n)
        return bool(np.all(off == 0.0))

    @classmethod
    def constant(cls, matrix: ArrayLike, name: str = "X") -> MatrixSchedule:
        """A constant target."""
        return cls([0.0], np.asarray(matrix, dtype=float)[None], name)

    @classmethod
    def diagonal(
        cls, schedules: Sequence[tuple[ArrayLike, ArrayLike]], name: str = "X"
    ) -> MatrixSchedule:
        """A diagonal target from one scalar schedule (phases, values) per joint.

        The joint schedules may use different phases: they are merged on the union of the
        phases, where each stays piecewise linear, so the merged schedule is the same function.
        """
        parts = []
        for phase, value in schedules:
            one = cls(phase, np.asarray(value, dtype=float).reshape(-1, 1, 1), name)
            parts.append(one)
        union = np.unique(np.concatenate([p.phase for p in parts]))
        diag = np.stack([p(union)[:, 0, 0] for p in parts], axis=1)
        return cls(union, diag[:, :, None] * np.eye(len(parts)), name)

    def __call__(self, phase: ArrayLike) -> np.ndarray:
        """The target at the phases (modulo 1), shape (k, n, n)."""
        phase = np.mod(np.asarray(phase, dtype=float).ravel(), 1.0)
        if len(self.phase) == 1:
            return np.broadcast_to(self.values[0], (len(phase), self.n, self.n)).copy()
        flat = self.values.reshape(len(self.phase), -1)
        out = np.stack(
            [np.interp(phase, self.phase, flat[:, j], period=1.0) for j in range(flat.shape[1])],
            axis=1,
        )
        return out.reshape(len(phase), self.n, self.n)


#: Default per-joint schedules: (phase knots, M_d*, C_d*, K_d*) for each rule.
DEFAULT_SCHEDULES: dict[str, tuple[tuple[float, ...], tuple, tuple, tuple]] = {
    # frontal-plane hip: stiff throughout (mediolateral stability), mild modulation
    "abduction": ((0.0, 0.50, 0.65, 0.80), (2.0, 2.0, 1.5, 1.5), (40, 40, 30, 30),
                  (500, 500, 350, 350)),
    # knee: firm support in stance, the patient leads swing flexion, stiffen for heel strike
    "knee": ((0.0, 0.45, 0.60, 0.75), (1.0, 1.0, 0.6, 0.6), (25, 25, 10, 10),
             (350, 350, 80, 80)),
    # ankle (passive on the default leg): stance push-off support, compliant in swing
    "ankle": ((0.0, 0.55, 0.65, 0.80), (0.3, 0.3, 0.2, 0.2), (10, 10, 4, 4),
              (200, 200, 50, 50)),
    # sagittal hip: firm in stance, patient-led swing
    "hip": ((0.0, 0.50, 0.65, 0.80), (1.5, 1.5, 1.0, 1.0), (30, 30, 15, 15),
            (400, 400, 150, 150)),
    "generic": ((0.0, 0.50, 0.65, 0.80), (1.0, 1.0, 0.8, 0.8), (25, 25, 15, 15),
                (300, 300, 150, 150)),
}  # fmt: skip

_RULES = (
    (("abduction", "adduction", "hip_roll", "hip_yaw", "hiproll", "hipyaw"), "abduction"),
    (("knee",), "knee"),
    (("ankle", "plantar", "dorsi"), "ankle"),
    (("flexion", "extension", "hip"), "hip"),
)


def default_rule(joint_name: str) -> str:
    """The key of :data:`DEFAULT_SCHEDULES` used for a joint (see the module docstring)."""
    lower = joint_name.lower()
    for words, rule in _RULES:
        if any(w in lower for w in words):
            return rule
    return "generic"


def default_joint_schedule(
    joint_name: str, profile: str, rule: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The default (phases, values) of one profile (``"M_d"``, ``"C_d"``, ``"K_d"``) of a joint.

    Args:
        joint_name: the joint.
        profile: ``"M_d"``, ``"C_d"`` or ``"K_d"``.
        rule: a key of :data:`DEFAULT_SCHEDULES` (the joint's role); None: by name
            (:func:`default_rule`).
    """
    key = default_rule(joint_name) if rule is None else rule
    if key not in DEFAULT_SCHEDULES:
        raise ImpedanceError(
            f"joint {joint_name!r}: no default schedule {key!r}; schedules: "
            + ", ".join(DEFAULT_SCHEDULES)
        )
    phase, *values = DEFAULT_SCHEDULES[key]
    return np.array(phase), np.array(values[PROFILE_NAMES.index(profile)], dtype=float)


def schedule_rules(
    joint_names: Sequence[str], rules: Mapping[str, str] | None = None
) -> tuple[str, ...]:
    """The :data:`DEFAULT_SCHEDULES` key of each joint: ``rules[joint]``, else by name."""
    rules = rules or {}
    return tuple(rules.get(j) or default_rule(j) for j in joint_names)


@dataclass(frozen=True)
class ImpedanceTargets:
    """What the design aims at: target schedules, bounds, tolerances and weights.

    Attributes:
        joint_names: the joints, in the order of the matrices.
        M_d, C_d, K_d: target schedules [kg·m²], [N·m·s/rad], [N·m/rad].
        bounds: per profile (lo, hi), or one pair for all: lo I ⪯ X(φ) ⪯ hi I at every phase
            (hard; enforced on the spline coefficients, hence everywhere by the convex-hull
            property).
        tolerance: per profile (or one number), the relative band (1 − tol) X̂* ⪯ X ⪯
            (1 + tol) X̂* around the spline fit X̂* of the target, at every phase (hard; ``inf``
            for none). A target that the conditions cannot follow within it is infeasible.
        weights: per profile (or one number), the weight of its squared distance to the target.
    """

    joint_names: tuple[str, ...]
    M_d: MatrixSchedule
    C_d: MatrixSchedule
    K_d: MatrixSchedule
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=lambda: DEFAULT_BOUNDS)
    tolerance: Mapping[str, float] = field(default_factory=lambda: DEFAULT_TOLERANCE)
    weights: Mapping[str, float] = field(default_factory=lambda: DEFAULT_WEIGHTS)

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint_names", tuple(str(j) for j in self.joint_names))
        n = len(self.joint_names)
        for attr, default in (
            ("bounds", DEFAULT_BOUNDS),
            ("tolerance", DEFAULT_TOLERANCE),
            ("weights", DEFAULT_WEIGHTS),
        ):
            value = getattr(self, attr)
            if not isinstance(value, Mapping):  # one value for the three profiles
                value = dict.fromkeys(PROFILE_NAMES, value)
            unknown = set(value) - set(PROFILE_NAMES)
            if unknown:
                raise ImpedanceError(
                    f"{attr} has unknown profile {sorted(unknown)[0]!r}; use M_d, C_d, K_d"
                )
            object.__setattr__(self, attr, {**default, **dict(value)})
        for name in PROFILE_NAMES:
            sched = self.schedule(name)
            if sched.n != n:
                raise ImpedanceError(
                    f"target {name} is {sched.n}×{sched.n} but there are {n} joints "
                    f"({', '.join(self.joint_names)})"
                )
            lo, hi = self.bounds[name]
            if not (0.0 < lo < hi):
                raise ImpedanceError(
                    f"bounds of {name} must satisfy 0 < lower < upper, got [{lo}, {hi}]"
                )
            elo, ehi = sched.eigenvalue_range
            if elo < lo or ehi > hi:
                raise ImpedanceError(
                    f"target {name} has eigenvalues in [{elo:.4g}, {ehi:.4g}] "
                    f"{PROFILE_UNITS[name]}, outside its bounds [{lo:.4g}, {hi:.4g}]: change the "
                    f"target or widen bounds.{name}"
                )
            tol = self.tolerance[name]
            if not (tol > 0.0):
                raise ImpedanceError(f"tolerance of {name} must be positive (or inf), got {tol}")
            if not (np.isfinite(self.weights[name]) and self.weights[name] >= 0.0):
                raise ImpedanceError(f"weight of {name} must be >= 0, got {self.weights[name]}")

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def schedule(self, name: str) -> MatrixSchedule:
        """The target schedule of ``"M_d"``, ``"C_d"`` or ``"K_d"``."""
        return getattr(self, name)

    @property
    def is_diagonal(self) -> bool:
        """True when every target is diagonal (the joints are then uncoupled)."""
        return all(self.schedule(name).is_diagonal for name in PROFILE_NAMES)

    def sample(self, phase: ArrayLike) -> dict[str, np.ndarray]:
        """The three targets at the phases, each (k, n, n)."""
        return {name: self.schedule(name)(phase) for name in PROFILE_NAMES}

    def fingerprint(self) -> list:
        """A JSON-able description of the targets (used to key caches)."""
        out: list = [list(self.joint_names)]
        for name in PROFILE_NAMES:
            s = self.schedule(name)
            out.append([name, s.phase.tolist(), s.values.tolist()])
            out.append([list(self.bounds[name]), self.tolerance[name], self.weights[name]])
        return out

    @classmethod
    def default(
        cls,
        joint_names: Sequence[str],
        schedule: Callable[[str, str], tuple[np.ndarray, np.ndarray]] | None = None,
        rules: Mapping[str, str] | None = None,
        **kwargs: Any,
    ) -> ImpedanceTargets:
        """The clinical default targets for the joints (module docstring).

        Args:
            joint_names: the joints.
            schedule: ``(joint, profile) -> (phases, values)``; None: :func:`default_joint_schedule`
                with the rule of ``rules``.
            rules: the :data:`DEFAULT_SCHEDULES` key of some or all joints (their roles,
                :func:`exopin.model.roles.default_rules`); the others by name.
            **kwargs: bounds, tolerance, weights.
        """
        joint_names = tuple(joint_names)
        if schedule is None:
            chosen = dict(zip(joint_names, schedule_rules(joint_names, rules), strict=True))

            def schedule(j: str, name: str) -> tuple[np.ndarray, np.ndarray]:
                return default_joint_schedule(j, name, chosen[j])

        profiles = {
            name: MatrixSchedule.diagonal([schedule(j, name) for j in joint_names], name)
            for name in PROFILE_NAMES
        }
        return cls(joint_names, **profiles, **kwargs)
