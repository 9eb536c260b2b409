"""Out of the box on any robot: the acceptance criteria of a comparison, and the robot family.

A comparison of every controller on a robot passes when, on every joint of every controller:

- no safety stop fired;
- the command saturated on fewer than :data:`MAX_SATURATION` of the ticks;
- the torque's total variation per second stayed below :data:`MAX_VARIATION_RATIO` times its RMS
  (a torque flipping between its limits every tick scores 2000; the shipped default scenario
  scores 40–530);
- and IMP-ASMC's steady RMS tracking error stayed below :data:`MAX_IMP_ASMC_ERROR_DEG`.

The robot family (``tests/data/family/family.toml`` in the repository) lists robots of other
sizes, joint counts and naming conventions than the leg the gains were tuned on; each runs from
its URDF alone, or with a configuration where a URDF cannot say enough. ``tests/test_family.py``
checks every member and ``exopin family`` (``scripts/robot_family.py``) writes their table
(:func:`family_markdown`).
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from exopin.errors import ConfigError

__all__ = [
    "MAX_IMP_ASMC_ERROR_DEG",
    "MAX_SATURATION",
    "MAX_VARIATION_RATIO",
    "Member",
    "acceptance_failures",
    "family_markdown",
    "family_rows",
    "family_verdict",
    "load_family",
]

#: Saturated ticks allowed, a fraction.
MAX_SATURATION = 0.01
#: Total variation of τ per second over its RMS allowed [1/s].
MAX_VARIATION_RATIO = 1000.0
#: IMP-ASMC's steady RMS tracking error allowed [deg].
MAX_IMP_ASMC_ERROR_DEG = 1.0


@dataclass(frozen=True)
class Member:
    """One robot of the family.

    Attributes:
        name: its key in the manifest.
        about: what makes it different.
        urdf: its URDF (absolute), or None.
        config: its configuration (absolute), or None.
    """

    name: str
    about: str
    urdf: Path | None
    config: Path | None

    def load_config(self, overrides: Mapping[str, Any] | None = None):
        """The member's configuration (the shipped defaults, its file, ``overrides``)."""
        from exopin.io.config import load_config

        extra = dict(overrides or {})
        if self.urdf is not None:
            extra["robot.urdf"] = str(self.urdf)
        return load_config(self.config, extra)

    def simulate_args(self) -> list[str]:
        """The options of ``scripts/simulate.py`` that select the member."""
        if self.urdf is not None:
            return ["--urdf", str(self.urdf)]
        return ["--config", str(self.config)]


def load_family(manifest: str | Path) -> tuple[Member, ...]:
    """The members of a family manifest (TOML tables ``[name] about, urdf | config``).

    Paths in the manifest are relative to the root of the exopin checkout
    (:func:`exopin.model.robot.repo_root`).
    """
    from exopin.model.robot import repo_root

    path = Path(manifest)
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"robot family {str(path)!r} cannot be read: {exc}") from exc
    root = repo_root()
    members = []
    for name, entry in table.items():
        keys = set(entry)
        if not isinstance(entry, Mapping) or len(keys & {"urdf", "config"}) != 1:
            raise ConfigError(f"{path}: [{name}] needs exactly one of urdf, config")
        unknown = keys - {"about", "urdf", "config"}
        if unknown:
            raise ConfigError(f"{path}: [{name}] has unknown key {sorted(unknown)[0]!r}")
        members.append(
            Member(
                name=name,
                about=str(entry.get("about", "")),
                urdf=root / entry["urdf"] if "urdf" in entry else None,
                config=root / entry["config"] if "config" in entry else None,
            )
        )
    return tuple(members)


def acceptance_failures(results: Mapping[str, Any]) -> list[str]:
    """What a comparison's ``metrics.json`` content fails of the criteria (module docstring)."""
    joints = results["scenario"]["joint_names"]
    failures = []
    for name, m in results["controllers"].items():
        stops = [e for e in m.get("events") or [] if e["stop"]]
        if stops:
            e = stops[0]
            failures.append(f"{name}: stopped at {e['time']:.2f} s ({e['kind']}, {e['joint']})")
        for j, joint in enumerate(joints):
            saturated = m["saturation_fraction"][j]
            variation = m["chattering"][j] / m["torque_rms_nm"][j]
            if saturated >= MAX_SATURATION:
                failures.append(f"{name} {joint}: saturated {saturated:.1%} of the ticks")
            if variation >= MAX_VARIATION_RATIO:
                failures.append(f"{name} {joint}: TV(τ)/s = {variation:.0f}× RMS(τ)")
            error = m["rms_error_steady_deg"][j]
            if name == "imp-asmc" and error >= MAX_IMP_ASMC_ERROR_DEG:
                failures.append(f"{name} {joint}: steady RMS error {error:.2f} deg")
    return failures


def family_rows(member: Member, results: Mapping[str, Any]) -> list[str]:
    """Markdown rows (member × controller): worst steady RMS error, saturation, TV/RMS, stop."""
    rows = []
    for name, m in results["controllers"].items():
        stops = [e for e in m.get("events") or [] if e["stop"]]
        stop = f"{stops[0]['kind']} at {stops[0]['time']:.2f} s" if stops else "—"
        variation = max(c / r for c, r in zip(m["chattering"], m["torque_rms_nm"], strict=True))
        rows.append(
            f"| {member.name} | {name} | {max(m['rms_error_steady_deg']):.2f} | "
            f"{100 * max(m['saturation_fraction']):.1f} | {variation:.0f} | {stop} |"
        )
    return rows


def family_verdict(verdicts: Mapping[str, Mapping[str, Any]]) -> str:
    """The acceptance line of the family: ``every member passes.`` or each member's failures.

    Args:
        verdicts: ``{member: {"about": ..., "failures": [...]}}``.
    """
    failed = {k: v["failures"] for k, v in verdicts.items() if v["failures"]}
    if not failed:
        return "every member passes."
    return "; ".join(f"{k}: {', '.join(f)}" for k, f in failed.items())


def family_markdown(
    members: Sequence[Member],
    rows: Sequence[str],
    verdicts: Mapping[str, Mapping[str, Any]],
    duration: float,
) -> str:
    """The family's table (``family.md``): the members, every run's row, the acceptance verdict.

    Args:
        members: the family (:func:`load_family`).
        rows: :func:`family_rows` of every member.
        verdicts: ``{member: {"about": ..., "failures": acceptance_failures(...)}}``.
        duration: the simulated time of each run [s].
    """
    lines = [
        "# The robot family",
        "",
        f"Written by `python scripts/robot_family.py` ({duration:g} s runs, seed 1, shipped "
        "gains). Worst over the joints of each run.",
        "",
        "| member | about |",
        "|---|---|",
        *(f"| {m.name} | {m.about} |" for m in members),
        "",
        "| member | controller | steady RMS error [deg] | saturated [% of ticks] | "
        "TV(τ)/s ÷ RMS(τ) [1/s] | safety stop |",
        "|---|---|---:|---:|---:|---|",
        *rows,
        "",
        "Acceptance (exopin.studies.family): " + family_verdict(verdicts),
    ]  # fmt: skip
    return "\n".join(lines) + "\n"
