"""From a validated configuration to a :class:`~exopin.simulation.loop.World` and its controllers.

This is where the rooms meet: the robot and its perturbed twin, the gait reference, the patient,
the disturbance and sensor noise, the observer, the impedance and the controllers by name —
:mod:`~exopin.scenario.nominal` (robot, reference), :mod:`~exopin.scenario.world` (the world and
its seeding), :mod:`~exopin.scenario.controllers` (controllers and gains by name) and
:mod:`~exopin.scenario.impedance_table` (the certified design a run uses).
"""

from exopin.scenario.controllers import (
    CONTROLLER_NAMES,
    OMEGA_C,
    gains_for,
    make_controller,
    parse_controllers,
    scales_for,
    uses_impedance,
)
from exopin.scenario.impedance_table import build_impedance, impedance_summary, impedance_table
from exopin.scenario.nominal import build_reference, build_robot, resolve_path
from exopin.scenario.world import build_world

__all__ = [
    "CONTROLLER_NAMES",
    "OMEGA_C",
    "build_impedance",
    "build_reference",
    "build_robot",
    "build_world",
    "gains_for",
    "impedance_summary",
    "impedance_table",
    "make_controller",
    "parse_controllers",
    "resolve_path",
    "scales_for",
    "uses_impedance",
]
