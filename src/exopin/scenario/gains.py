r"""Gains that carry over: ``[controllers.<name>]`` holds multiples of each joint's own rule.

Every inner controller starts from one rule, the common closed-loop bandwidth ω_c = 25 rad/s
expressed in its own terms (:data:`OMEGA_C`; the gains classes' ``from_bandwidth``), evaluated
with the robot's own scales (:mod:`exopin.model.scales`):

============  ============================================================================
controller    the rule for joint j (M̄_j effective inertia, s_j size ratio, κ_j = min(1, s_knee))
============  ============================================================================
ASMC          Γ_j = 4 ω_c M̄_j; λ1 = ω_c² e*^(1−p), λ2 = 2ω_c (ω_c e*)^(1−q) at e* = 1°;
              ρ_i = 300, Ω̂_i(0) = 1, γ_i = 1 /s, φ = 0.5 rad/s; Λ's factor κ_j (eq 15)
SMC           Λ_s = ω_c; K_j = ρ̄_j s_j, ρ̄ the adult's uncertainty bound of the joint's role
CTC           K_p = ω_c², K_v = 2 ω_c
ASTSM         Λ = ω_c; α(0), α_m, ε from L_j = ρ̄_j s_j ω_g / M̄_j (acceleration units), ω_g the
              gait rate; λ = 1, ω1 = 20, γ1 = 2, μ = 0.05 rad/s, η = 5
============  ============================================================================

Every value in a ``[controllers.<name>]`` table is a **dimensionless multiplier** of that rule
(``Gamma = 1.92`` means Γ_j = 1.92 · 4 ω_c M̄_j on every joint), a number, a list (one per joint,
or one per adaptive gain i for ASMC's ``rho``, ``omega_hat0``, ``gamma``) or a table by joint name
or role; the exceptions are the exponents and switches that have no scale (ASMC's ``q``, ``p``,
``sgn``, ``anti_windup``). The shipped multipliers are those ``scripts/tune.py`` found on the
adult leg; on another robot the same multipliers give gains of that robot's size. A multiplier
above :data:`MAX_MULTIPLIER` is refused: it is almost surely a physical value from a
configuration written before the multipliers (exopin ≤ 0.1), and silently taking it for a
multiplier would multiply a gain a hundredfold.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from exopin.control import ASMCGains, ASTSMGains, CTCGains, SMCGains
from exopin.control.smc import UNCERTAINTY_BOUND_BY_ROLE
from exopin.errors import ConfigError
from exopin.io.config import per_joint
from exopin.model.scales import SWITCHING_REFERENCE, JointScales

__all__ = [
    "ABSOLUTE_KEYS",
    "GAIT_RATE",
    "MAX_MULTIPLIER",
    "MULTIPLIER_KEYS",
    "OMEGA_C",
    "gains_for",
    "rule_gains",
]

#: The common closed-loop bandwidth ω_c [rad/s] of every controller's rule.
OMEGA_C = 25.0
#: The gait rate ω_g = 2π/T [rad/s] at the default period T = 1.1 s (ASTSM's rule).
GAIT_RATE = 2.0 * math.pi / 1.1
#: The largest multiplier accepted (see the module docstring).
MAX_MULTIPLIER = 100.0

_CLASSES = {"asmc": ASMCGains, "smc": SMCGains, "ctc": CTCGains, "astsm": ASTSMGains}

#: The keys of each table that are multipliers of the rule.
MULTIPLIER_KEYS: dict[str, tuple[str, ...]] = {
    "asmc": ("Gamma", "lambda1", "lambda2", "rho", "omega_hat0", "gamma", "phi"),
    "smc": ("Lambda_s", "K"),
    "ctc": ("Kp", "Kv"),
    "astsm": (
        "Lambda",
        "alpha0",
        "alpha_min",
        "epsilon",
        "lam",
        "omega1",
        "gamma1",
        "mu",
        "eta",
    ),  # fmt: skip
}
#: The keys with no scale, taken as given.
ABSOLUTE_KEYS: dict[str, tuple[str, ...]] = {
    "asmc": ("q", "p", "sgn", "anti_windup"),
    "smc": (),
    "ctc": (),
    "astsm": (),
}
#: ASMC's gains with one value per adaptive gain Ω̂_1..Ω̂_3 (eq 16–17), not per joint.
_PER_ADAPTIVE_GAIN = ("rho", "omega_hat0", "gamma")


def uncertainty_bound(scales: JointScales) -> np.ndarray:
    """ρ_j = ρ̄_role · s_j [N·m]: the lumped uncertainty bound the sliding modes are sized for.

    ρ̄ is the adult's bound of the joint's role (:data:`~exopin.control.smc.
    UNCERTAINTY_BOUND_BY_ROLE`), a joint of unknown role takes the knee's; s_j is its size ratio.
    """
    bound = [
        UNCERTAINTY_BOUND_BY_ROLE.get(c or SWITCHING_REFERENCE, UNCERTAINTY_BOUND_BY_ROLE[
            SWITCHING_REFERENCE]) for c in scales.columns
    ]  # fmt: skip
    return np.asarray(bound) * scales.size_ratio


def rule_gains(name: str, scales: JointScales, absolute: Mapping[str, Any] | None = None):
    """The rule's gains of inner controller ``name`` for a robot with ``scales`` (docstring).

    Args:
        name: ``asmc``, ``smc``, ``ctc`` or ``astsm``.
        scales: the robot's joint scales.
        absolute: the scale-free keys (ASMC's ``q``, ``p``...), which the rule depends on.

    Returns:
        The gains dataclass of the rule (multipliers all 1).
    """
    absolute = dict(absolute or {})
    if name == "asmc":
        return ASMCGains.from_bandwidth(
            OMEGA_C,
            scales.inertia,
            Lambda_scale=tuple(scales.switching_scale.tolist()),
            **absolute,
        )
    if name == "smc":
        return SMCGains.from_bandwidth(OMEGA_C, tuple(uncertainty_bound(scales).tolist()))
    if name == "ctc":
        return CTCGains.from_bandwidth(OMEGA_C)
    if name == "astsm":
        accel = uncertainty_bound(scales) * GAIT_RATE / scales.inertia
        return ASTSMGains.from_bandwidth(OMEGA_C, accel)
    raise ConfigError(f"unknown inner controller {name!r}; choose from asmc, smc, ctc, astsm")


def _multiplier(name: str, key: str, value: Any, scales: JointScales) -> np.ndarray | float:
    where = f"controllers.{name}.{key}"
    if name == "asmc" and key in _PER_ADAPTIVE_GAIN:
        m = np.asarray(value, dtype=float) if not isinstance(value, Mapping) else None
        if m is None or m.shape not in ((), (3,)):
            raise ConfigError(
                f"{where} = {value!r}: give one multiplier or a list of three (one per "
                "adaptive gain Ω̂1, Ω̂2, Ω̂3)"
            )
    elif isinstance(value, Mapping | list | tuple):
        m = per_joint(value, scales.joint_names, where, aliases=scales.columns)
    elif isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"{where} = {value!r} has the wrong type; expected a number (a multiplier)"
        )
    else:
        m = np.asarray(float(value))
    if not (np.all(np.isfinite(m)) and np.all(m > 0.0)):
        raise ConfigError(f"{where} = {value!r}: a multiplier of the rule must be positive")
    if np.any(m > MAX_MULTIPLIER):
        raise ConfigError(
            f"{where} = {value!r} is a multiplier of the rule gain (1 = the rule, the shipped "
            f"values are 0.25..4) and must not exceed {MAX_MULTIPLIER:g}; a physical gain from "
            "a configuration of exopin 0.1 must be divided by the rule "
            "(exopin inspect prints each joint's rule gains)"
        )
    return m if m.ndim else float(m)


def gains_for(name: str, config: Mapping[str, Any], robot, scales: JointScales):
    """The gains of inner controller ``name``: the rule times ``[controllers.<name>]``.

    Args:
        name: ``asmc``, ``smc``, ``ctc`` or ``astsm``.
        config: a validated configuration.
        robot: the nominal robot (for messages; the scales carry what the rule needs).
        scales: the robot's joint scales along the run's reference.

    Raises:
        ConfigError: an unknown key, a multiplier that is not a positive number (or above
            :data:`MAX_MULTIPLIER`), or gains the controller refuses.
    """
    if name not in _CLASSES:
        raise ConfigError(f"unknown inner controller {name!r}; choose from asmc, smc, ctc, astsm")
    table = dict(config.get("controllers", {}).get(name, {}))
    known = set(MULTIPLIER_KEYS[name]) | set(ABSOLUTE_KEYS[name])
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(
            f"unknown configuration key controllers.{name}.{unknown[0]}; "
            f"known keys: {', '.join(sorted(known))}"
        )
    absolute = {k: table[k] for k in ABSOLUTE_KEYS[name] if k in table}
    try:
        rule = rule_gains(name, scales, absolute)
    except TypeError as exc:
        raise ConfigError(f"controllers.{name}: {exc}") from exc
    fields = {}
    for key in MULTIPLIER_KEYS[name]:
        if key not in table:
            continue
        m = _multiplier(name, key, table[key], scales)
        scaled = np.asarray(getattr(rule, key), dtype=float) * m
        fields[key] = float(scaled) if scaled.ndim == 0 else tuple(scaled.tolist())
    return dataclasses.replace(rule, **fields) if fields else rule
