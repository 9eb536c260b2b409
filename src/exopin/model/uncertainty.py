"""Perturbed copies of a model: the "true" plant that the controllers never see.

See docs/method/plant.md#parametric-uncertainty.

Every link mass, centre-of-mass offset, rotational inertia and joint placement (link length) is
scaled by (1 + δ) with |δ| ≤ the requested level, one δ per parameter, drawn from a seeded
generator. The nominal model is never modified.

Rotational inertias are perturbed through the principal *second moments of the mass distribution*
s_k = ½ tr(I) − I_k (the diagonal of ∫ r rᵀ dm in the principal frame), each scaled by its own
(1 + δ_k) > 0. Any set of positive s_k is a physical body, so the perturbed inertia is always
physically valid (positive and obeying the triangle inequality; Wensing, Kim & Slotine 2017, "Linear
matrix inequalities for physically consistent inertial parameter identification"), while every
principal moment I_k = s_i + s_j still changes by a factor within [1 − level, 1 + level]. Scaling
the moments I_k directly would break the triangle inequality of slender links such as the thigh.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from exopin.errors import ConfigError

Mode = Literal["uniform", "extreme"]


@dataclass(frozen=True, eq=False)
class Perturbation:
    """A perturbed model and the factors drawn for it.

    Attributes:
        model: the perturbed ("true") model.
        level: the uncertainty level, a fraction (0.2 = ±20 %).
        mode: ``"uniform"`` (δ uniform in [−level, level]) or ``"extreme"`` (δ = ±level).
        deltas: the δ drawn, per joint name and parameter group (``mass``, ``com`` (3,),
            ``second_moments`` (3,), ``placement`` (3,)).
    """

    model: pin.Model
    level: float
    mode: str
    deltas: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)


def perturb_model(
    nominal: pin.Model,
    level: float = 0.2,
    rng: np.random.Generator | int | None = 0,
    mode: Mode = "uniform",
) -> Perturbation:
    """Return a perturbed copy of ``nominal``; ``nominal`` itself is left untouched.

    Args:
        nominal: the nominal Pinocchio model.
        level: the largest relative change |δ| of every parameter, a fraction in [0, 1).
        rng: a numpy Generator, or a seed for one.
        mode: ``"uniform"`` draws δ uniformly in [−level, level]; ``"extreme"`` draws δ = ±level
            with random signs (a vertex of the uncertainty box: the worst-case option).

    Returns:
        The :class:`Perturbation` with the perturbed model and the δ drawn.
    """
    if not (0.0 <= level < 1.0) or not np.isfinite(level):
        raise ConfigError(f"uncertainty level {level} must be a fraction in [0, 1), e.g. 0.2")
    if mode not in ("uniform", "extreme"):
        raise ConfigError(f"uncertainty mode {mode!r} must be 'uniform' or 'extreme'")
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)

    def draw(size: int) -> np.ndarray:
        if mode == "uniform":
            return rng.uniform(-level, level, size)
        return level * rng.choice((-1.0, 1.0), size)

    model = pin.Model(nominal)
    deltas: dict[str, dict[str, np.ndarray]] = {}
    for i in range(1, model.njoints):
        d = {
            "mass": draw(1),
            "com": draw(3),
            "second_moments": draw(3),
            "placement": draw(3),
        }
        inertia = model.inertias[i]
        mass = inertia.mass * (1.0 + d["mass"][0])
        lever = np.array(inertia.lever) * (1.0 + d["com"])
        model.inertias[i] = pin.Inertia(mass, lever, _scale_second_moments(inertia.inertia, d))
        placement = model.jointPlacements[i]
        model.jointPlacements[i] = pin.SE3(
            placement.rotation, np.array(placement.translation) * (1.0 + d["placement"])
        )
        deltas[model.names[i]] = d
    return Perturbation(model=model, level=float(level), mode=mode, deltas=deltas)


def _scale_second_moments(inertia: np.ndarray, d: dict[str, np.ndarray]) -> np.ndarray:
    """Scale the principal second moments of a rotational inertia (about the CoM)."""
    inertia = np.array(inertia)
    moments, axes = np.linalg.eigh(inertia)
    second = 0.5 * moments.sum() - moments  # s_k = ½ tr(I) − I_k  (≥ 0 for a physical body)
    second = np.clip(second, 0.0, None) * (1.0 + d["second_moments"])
    new_moments = second.sum() - second  # I_k = Σ_{j≠k} s_j
    out = axes @ np.diag(new_moments) @ axes.T
    return 0.5 * (out + out.T)
