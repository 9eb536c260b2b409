"""The controllers by their command-line names, with the gains of ``[controllers.<name>]``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from exopin.control import (
    ASMC,
    ASTSM,
    CTC,
    SMC,
    Controller,
    FixedImpedance,
    ImpedanceController,
    TabulatedImpedance,
)
from exopin.errors import ConfigError
from exopin.io.config import require
from exopin.model.robot import Robot
from exopin.model.scales import JointScales, joint_scales
from exopin.scenario.gains import OMEGA_C
from exopin.scenario.gains import gains_for as _gains_for

#: The controllers of the paper, by the names the command line uses.
CONTROLLER_NAMES = ("imp-asmc", "imp-smc", "imp-ctc", "asmc", "smc", "ctc", "astsm")


_INNER = {"asmc": ASMC, "smc": SMC, "ctc": CTC, "astsm": ASTSM}

__all__ = [
    "CONTROLLER_NAMES",
    "OMEGA_C",
    "gains_for",
    "make_controller",
    "parse_controllers",
    "scales_for",
    "uses_impedance",
]


_SCALES: dict[int, tuple[Robot, JointScales]] = {}


def scales_for(config: Mapping[str, Any], robot: Robot) -> JointScales:
    """The joint scales of ``robot`` (:mod:`exopin.model.scales`), cached per process.

    The scales are measured along the natural gait whatever the run's reference (so a robot's
    gains do not change with the gait); only a robot the natural gait cannot be mapped onto is
    measured along the reference of ``config``. A study builds the same controllers many times,
    so they are computed once per robot.
    """
    from exopin.scenario.nominal import build_reference

    cached = _SCALES.get(id(robot))
    if cached is not None and cached[0] is robot:
        return cached[1]
    scales = joint_scales(robot, fallback=lambda: build_reference(config, robot))
    if len(_SCALES) > 16:
        _SCALES.clear()
    _SCALES[id(robot)] = (robot, scales)
    return scales


def gains_for(
    name: str, config: Mapping[str, Any], robot: Robot, scales: JointScales | None = None
):
    """The gains dataclass of inner controller ``name`` (:mod:`exopin.scenario.gains`).

    The robot's rule times the multipliers of ``[controllers.<name>]``; ``scales`` default to
    :func:`scales_for`.
    """
    scales = scales_for(config, robot) if scales is None else scales
    return _gains_for(name, config, robot, scales)


def make_controller(
    name: str,
    robot: Robot,
    config: Mapping[str, Any],
    impedance: TabulatedImpedance | None = None,
    scales: JointScales | None = None,
) -> Controller:
    """Build a controller by its command-line name (see :data:`CONTROLLER_NAMES`).

    ``imp-X`` wraps inner controller X in the variable impedance ``impedance``; ``astsm`` runs,
    as in the paper, with a fixed impedance: the cycle mean of the variable one, so that it differs
    from IMP-ASMC only where the paper says.
    """
    if name not in CONTROLLER_NAMES:
        raise ConfigError(
            f"unknown controller {name!r}; choose from {', '.join(CONTROLLER_NAMES)} or 'all'"
        )
    inner_name = name.removeprefix("imp-")
    cls = _INNER[inner_name]
    gains = gains_for(inner_name, config, robot, scales)
    inner = cls(robot.n, gains) if cls is ASMC else cls(robot.model, gains)
    if name.startswith("imp-"):
        require(impedance is not None, f"{name} needs an impedance profile")
        return ImpedanceController(inner, impedance, name=name, tank=_tank(config))
    if name == "astsm":
        require(impedance is not None, "astsm needs the impedance profile (its cycle mean)")
        fixed: FixedImpedance = impedance.cycle_mean()
        return ImpedanceController(inner, fixed, name="astsm")
    return inner


def _tank(config: Mapping[str, Any]):
    """The energy tank of the variable impedance (``[tank]``), or None when it is off."""
    from exopin.control.energy import EnergyTank

    table = config.get("tank", {})
    if not table.get("enabled", False):
        return None
    return EnergyTank(
        initial=float(table["initial"]),
        minimum=float(table["minimum"]),
        maximum=float(table["maximum"]),
        harvest=float(table["harvest"]),
    )


def parse_controllers(spec: str | Sequence[str]) -> tuple[str, ...]:
    """``"all"`` or a comma-separated list of names, checked.

    Raises:
        ConfigError: an unknown name, no name, or a name given twice (refused, not merged: a
            study would count its runs twice, and the user may have meant another controller).
    """
    names = spec.split(",") if isinstance(spec, str) else list(spec)
    names = [s.strip().lower() for s in names if s.strip()]
    if names == ["all"]:
        return CONTROLLER_NAMES
    for name in names:
        if name not in CONTROLLER_NAMES:
            raise ConfigError(
                f"unknown controller {name!r}; choose from {', '.join(CONTROLLER_NAMES)} or 'all'"
            )
    require(bool(names), "no controller given; use --controller NAME[,NAME...] or all")
    twice = list(dict.fromkeys(n for n in names if names.count(n) > 1))
    require(
        not twice,
        f"--controller gives {', '.join(twice)} twice; give each controller once",
    )
    return tuple(names)


def uses_impedance(name: str) -> bool:
    """Whether controller ``name`` runs inside an impedance loop (IMP-* and ASTSM)."""
    return name.startswith("imp-") or name == "astsm"
