"""TOML configuration: every scenario parameter and gain, validated, with errors that name the key.

A configuration file has these tables (every key optional; the defaults are the shipped scenario,
``configs/default.toml``, which documents each value and its source):

``[scenario]``, ``[robot]``, ``[patient]``, ``[disturbance]``, ``[noise]``, ``[observer]``,
``[limits]`` (motion limits and smooth start), ``[safety]`` (the supervisor), ``[actuator]``,
``[controllers.<name>]`` (gains of ``asmc``, ``smc``, ``ctc``, ``astsm``) and ``[impedance]``
(the targets of the impedance design, see :mod:`exopin.impedance.targets`).

Per-joint values are given as one number for every joint, as a list in joint order, or as a
table by joint name or part of a joint name (``stiffness = { hip_flexion = 80.0, knee = 40.0,
default = 60.0 }``); see :func:`per_joint` for the rule, which lets one table serve robots whose
joints have other names.

Loading merges the file over the shipped defaults (``load_config``), then checks every key and
type; an unknown key or a value of the wrong type raises
:class:`~exopin.errors.ConfigError`, with the dotted key path and what is expected.

Paths in a configuration (``robot.urdf``, ``scenario.trajectory``: see :data:`PATH_KEYS`) are
relative to the folder of the file that sets them, whatever the working directory; a command-line
value is relative to the working directory. ``load_config`` makes them absolute as it reads each
file. A value that is a name (an example-robot-data model such as ``"human"``, a named reference
such as ``"natural"``) stays a name.
"""

from __future__ import annotations

import copy
import os
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from exopin.errors import ConfigError

#: The shipped default configuration.
DEFAULT_CONFIG = Path(__file__).resolve().parent / "configs" / "default.toml"
#: The paper's control law (ASMC without anti-windup), merged first by scripts/reproduce_paper.py.
PAPER_LAW_CONFIG = DEFAULT_CONFIG.parent / "paper_law.toml"

# The schema: section -> key -> expected kind. Kinds: "float", "int", "str", "bool",
# "joints" (per-joint floats), "str|null", "float|joints" (alias of joints), "list[str]", "table".
SCHEMA: dict[str, dict[str, str]] = {
    "scenario": {
        "duration": "float",
        "trajectory": "str",
        "period": "float",
        "uncertainty": "float",
        "uncertainty_mode": "str",
        "seed": "int",
        "control_dt": "float",
        "plant_substeps": "int",
        "initial_offset_deg": "joints",
        "divergence_limit_rad": "float",
        "ideal_sensing": "bool",
        "scale_to_robot": "bool",
    },
    "robot": {
        "urdf": "str",
        "joints": "list[str]",
        "lock_at_deg": "table",
        "passive": "table",
        "effort_limit": "table",
    },
    "trajectory": {"mapping": "table"},
    "patient": {
        "model": "str",
        "stiffness": "joints",
        "damping": "joints",
        "amplitude_scale": "joints",
        "lag_fraction": "float",
        "resist_torque": "joints",
        "resist_start": "float",
        "resist_duration": "float",
        "resist_rise": "float",
    },
    "disturbance": {
        "amplitude": "joints",
        "frequencies_hz": "list[float]",
        "noise_fraction": "float",
        "noise_cutoff_hz": "float",
    },
    "noise": {
        "encoder_std_deg": "float",
        "encoder_counts": "int",
        "cuff_std": "float",
    },
    "observer": {"omega0": "joints", "h": "float", "b0": "joints"},
    "limits": {
        "enabled": "bool",
        "band_deg": "float",
        "rom_lower_deg": "joints",
        "rom_upper_deg": "joints",
        "smooth_start_s": "float",
    },
    "safety": {
        "enabled": "bool",
        "interaction_limit": "joints",
        "interaction_time": "float",
        "saturation_time": "float",
        "saturation_window": "float",
        "chattering_limit": "float",
        "chattering_window": "float",
        "stop_mode": "str",
        "ramp_time": "float",
        "damping": "joints",
    },
    "actuator": {
        "delay_ticks": "int",
        "bandwidth_hz": "float",
        "viscous": "joints",
        "coulomb": "joints",
        "coulomb_velocity": "float",
    },
    "tank": {
        "enabled": "bool",
        "initial": "float",
        "minimum": "float",
        "maximum": "float",
        "harvest": "float",
    },
    "controllers": {"*": "table"},
    "impedance": {"*": "any"},
}


def _is_robot_path(value: str, base: Path) -> bool:
    """Whether a ``robot.urdf`` value is a file (else an example-robot-data model name)."""
    return (
        Path(value).suffix.lower() == ".urdf"
        or any(sep in value for sep in ("/", "\\"))
        or (base / value).is_file()
    )


def _is_trajectory_path(value: str, base: Path) -> bool:
    """Whether a ``scenario.trajectory`` value is a file (else a named reference)."""
    key = value.strip().lower()
    if key in ("natural", "second") or key.startswith(("schwartz:", "opensim:")):
        return False
    return (
        Path(value).suffix.lower() in (".csv", ".mot", ".sto")
        or any(sep in value for sep in ("/", "\\"))
        or (base / value).is_file()
    )


#: The keys whose value may be a file path, by (table, key), each with the test that tells a path
#: from a name. :func:`load_config` makes such paths absolute, relative to the file that set them.
PATH_KEYS: dict[tuple[str, str], Any] = {
    ("robot", "urdf"): _is_robot_path,
    ("scenario", "trajectory"): _is_trajectory_path,
}


def resolve_config_path(value: str, base: Path) -> str:
    """The absolute form of a path given relative to ``base`` (a config file's folder, or cwd).

    A path that is not under ``base`` but is under the exopin checkout is taken from there: the
    configurations shipped in ``configs/`` name the shipped URDFs as ``urdf/...``, relative to the
    checkout. A path found nowhere is returned relative to ``base``, so that the error names the
    place where it was looked for.

    Args:
        value: the path as written.
        base: the folder it is relative to.

    Returns:
        An absolute path, as a string.
    """
    path = Path(value).expanduser()
    if path.is_absolute():
        return str(path)
    candidates = [base / path, Path(__file__).resolve().parents[2] / path]
    found = next((c for c in candidates if c.exists()), candidates[0])
    return os.path.normpath(found.absolute())


def _resolve_paths(table: dict[str, Any], base: Path) -> dict[str, Any]:
    """Make the path-valued keys of a configuration read from ``base`` absolute (in place)."""
    for (section, key), is_path in PATH_KEYS.items():
        value = table.get(section, {}).get(key) if isinstance(table.get(section), dict) else None
        if isinstance(value, str) and value and is_path(value, base):
            table[section][key] = resolve_config_path(value, base)
    return table


def load_config(
    path: str | Path | Sequence[str | Path] | None = None,
    overrides: Mapping[str, Any] | None = None,
):
    """Read the shipped defaults, merge user files and dotted overrides over them, and validate.

    Every path-valued key (:data:`PATH_KEYS`) is made absolute as its file is read: relative to
    that file's folder (the shipped defaults: to the package's, then the checkout's), and for
    ``overrides`` relative to the working directory.

    Args:
        path: a TOML file, or several merged in order (a later file wins key by key: a robot
            file, then a gains file, say); None: the defaults only.
        overrides: values by dotted key (``{"scenario.seed": 3}``), applied last (command line).

    Returns:
        The merged configuration as nested dicts.
    """
    config = _resolve_paths(_read_toml(DEFAULT_CONFIG), DEFAULT_CONFIG.parent)
    paths = [] if path is None else [path] if isinstance(path, str | Path) else list(path)
    for one in paths:
        user = _read_toml(Path(one))
        _check_keys(user)
        user = _resolve_paths(user, Path(one).resolve().parent)
        config = _merge(config, user)
    given: dict[str, Any] = {}
    for dotted, value in (overrides or {}).items():
        if value is None:
            continue
        section, _, key = dotted.partition(".")
        given.setdefault(section, {})[key] = value
    _resolve_paths(given, Path.cwd())
    for section, table in given.items():
        config.setdefault(section, {}).update(table)
    _check_keys(config)
    _check_types(config)
    return config


def _read_toml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ConfigError(f"configuration file {str(path)!r} does not exist")
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{str(path)!r} is not valid TOML: {exc}") from exc


def _merge(base: dict[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict) and key != "mapping":
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _check_keys(config: Mapping[str, Any]) -> None:
    for section, table in config.items():
        if section not in SCHEMA:
            raise ConfigError(
                f"unknown configuration table [{section}]; known tables: {', '.join(SCHEMA)}"
            )
        if not isinstance(table, Mapping):
            raise ConfigError(f"[{section}] must be a table, not {type(table).__name__}")
        known = SCHEMA[section]
        if "*" in known:
            continue
        for key in table:
            if key not in known:
                raise ConfigError(
                    f"unknown configuration key {section}.{key}; known keys of [{section}]: "
                    + ", ".join(known)
                )


def _check_types(config: Mapping[str, Any]) -> None:
    for section, table in config.items():
        for key, value in table.items():
            kind = SCHEMA[section].get(key, SCHEMA[section].get("*"))
            _check_value(f"{section}.{key}", value, kind)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_value(name: str, value: Any, kind: str) -> None:
    ok = {
        "float": _is_number,
        "int": lambda v: isinstance(v, int) and not isinstance(v, bool),
        "str": lambda v: isinstance(v, str),
        "bool": lambda v: isinstance(v, bool),
        "list[str]": lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v),
        "list[float]": lambda v: isinstance(v, list) and all(_is_number(x) for x in v),
        "table": lambda v: isinstance(v, Mapping),
        "joints": lambda v: (
            _is_number(v)
            or (isinstance(v, list) and all(_is_number(x) for x in v))
            or (isinstance(v, Mapping) and all(_is_number(x) for x in v.values()))
        ),
        "any": lambda v: True,
    }[kind]
    if not ok(value):
        expected = {
            "joints": "a number, a list of numbers (one per joint) or a table by joint name",
            "list[str]": "a list of strings",
            "list[float]": "a list of numbers",
        }.get(kind, f"a {kind}")
        raise ConfigError(f"{name} = {value!r} has the wrong type; expected {expected}")


def match_joint(keys: Sequence[str], joint: str, alias: str | None = None) -> str | None:
    """The key of a per-joint table that applies to ``joint``: the rule of :func:`per_joint`."""
    for label in (joint, alias):
        if not label:
            continue
        if label in keys:
            return label
        parts = [k for k in keys if k != "default" and k.lower() in label.lower()]
        if parts:
            return max(parts, key=len)
    return "default" if "default" in keys else None


def per_joint(
    value: float | Sequence[float] | Mapping[str, float],
    joint_names: Sequence[str],
    name: str,
    aliases: Sequence[str | None] | None = None,
) -> np.ndarray:
    """Expand a per-joint configuration value to an array in joint order.

    Args:
        value: a number (every joint), a list in joint order, or a table whose keys are joint
            names or parts of joint names. For each joint the most specific key applies: its exact
            name, else the longest key contained in its name (``knee`` covers ``knee_flexion``
            and ``left_knee_Z``), else the same two rules on its alias (its clinical role, such
            as ``hip_flexion`` for a joint named ``HipPitch``), else ``default``. Keys that match
            no joint of this robot are allowed (a table can serve several robots); a joint that
            no key covers is an error.
            A list follows the order in which ``[robot] joints`` names the joints when the
            robot's ``joint_names`` carry it (:class:`exopin.robot.JointNames`), else the model
            order; it is permuted into model order here.
        joint_names: the robot's active joints in model order (``Robot.joint_names``).
        name: the dotted key, for messages.
        aliases: a second name per joint (its role, :func:`exopin.roles.joint_aliases`), or None.

    Returns:
        The values in model order, shape (n,).
    """
    n = len(joint_names)
    listed = tuple(getattr(joint_names, "listed", joint_names))
    if _is_number(value):
        return np.full(n, float(value))
    if isinstance(value, Mapping):
        keys = list(value)
        alias = list(aliases) if aliases is not None else [None] * n
        chosen = [match_joint(keys, j, a) for j, a in zip(joint_names, alias, strict=True)]
        missing = [j for j, k in zip(joint_names, chosen, strict=True) if k is None]
        if missing:
            raise ConfigError(
                f"{name} gives no value for joint(s) {', '.join(missing)}; name them, give a part "
                f"of their name, or add a 'default' entry (keys given: {', '.join(keys)})"
            )
        return np.array([float(value[k]) for k in chosen])
    values = np.asarray(value, dtype=float)
    if values.shape != (n,):
        order = "in the order of [robot] joints" if listed != tuple(joint_names) else "in order"
        raise ConfigError(
            f"{name} has {values.size} values but the robot has {n} joints; give one per joint "
            f"{order} ({', '.join(listed)}) or a table by joint name"
        )
    if listed != tuple(joint_names):
        values = values[[listed.index(j) for j in joint_names]]
    return values


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigError` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(message)
