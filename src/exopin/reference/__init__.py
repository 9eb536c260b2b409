"""Gait references θ_d(t), periodic, with exact derivatives.

The subpackage holds the shipped normative data, the CSV and OpenSim readers, the joint mapping
and the smooth periodic interpolant.

>>> from exopin.reference import load_reference
>>> ref = load_reference("natural", ("hip_abduction", "hip_flexion", "knee_flexion"))
>>> q, qd, qdd = ref.evaluate(0.3)  # [rad], [rad/s], [rad/s²], each of shape (3,)
"""

from exopin.reference.files import parse_csv, parse_mot, read_csv, read_mot, read_table
from exopin.reference.mapping import (
    AUTO_RULES,
    CLINICAL_COLUMNS,
    AutoRule,
    JointMap,
    map_table,
    resolve_mapping,
)
from exopin.reference.normative import (
    ROBOT_COLUMNS,
    SCHWARTZ_CURVES,
    SCHWARTZ_SPEEDS,
    schwartz_sd,
    schwartz_table,
)
from exopin.reference.sources import (
    OPENSIM_FILES,
    available_references,
    crouch_table,
    load_reference,
    named_table,
    opensim_table,
    reference_table,
)
from exopin.reference.table import MIN_ROWS, GaitTable
from exopin.reference.trajectory import DEFAULT_PERIOD, GaitTrajectory

__all__ = [
    "AUTO_RULES",
    "CLINICAL_COLUMNS",
    "DEFAULT_PERIOD",
    "MIN_ROWS",
    "OPENSIM_FILES",
    "ROBOT_COLUMNS",
    "SCHWARTZ_CURVES",
    "SCHWARTZ_SPEEDS",
    "AutoRule",
    "GaitTable",
    "GaitTrajectory",
    "JointMap",
    "available_references",
    "crouch_table",
    "load_reference",
    "map_table",
    "named_table",
    "opensim_table",
    "parse_csv",
    "parse_mot",
    "read_csv",
    "read_mot",
    "read_table",
    "reference_table",
    "resolve_mapping",
    "schwartz_sd",
    "schwartz_table",
]
