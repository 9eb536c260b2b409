#!/usr/bin/env python
"""Inspect an exoskeleton before simulating it: what each joint is and what the gait asks of it.

For each active joint: its axis in the pelvis (base) frame at the neutral pose, its role (hip,
knee, ankle), plane and clinical sign and how they were found (exopin.model.roles), its effective
inertia over the gait, the gravity torque and the reference torque demand against its effort
limit (exopin.model.inspection); then the [robot], [trajectory.mapping] and [impedance] tables to
run it, as TOML (--write-config writes them: scripts/simulate.py --config FILE accepts the file as
is).

Examples:
    python scripts/inspect_robot.py --urdf tests/data/family/exo_2dof_pitch.urdf
    python scripts/inspect_robot.py --urdf g1 --joints left_hip_pitch_joint,left_knee_joint
    python scripts/inspect_robot.py --urdf my_exo.urdf --write-config my.toml
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from exopin.cli.common import add_config_option, run, write_text_atomic


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--urdf", metavar="FILE|NAME", help="a URDF or an example-robot-data name")
    add_config_option(p)
    p.add_argument("--joints", help="the active joints, comma-separated (default: the config's)")
    p.add_argument("--trajectory", help="natural | second | a .csv/.mot/.sto file")
    p.add_argument("--write-config", metavar="FILE.toml", help="write the proposed TOML there")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.write_config:  # checked before the robot is inspected
        from exopin.cli.common import check_output_file

        check_output_file(args.write_config, "--write-config")
    from exopin.cli.common import load_config_or_print
    from exopin.errors import ConfigError
    from exopin.model.inspection import format_report, inspect_robot, proposed_config
    from exopin.scenario import build_robot
    from exopin.scenario.nominal import resolve_path

    overrides = {"robot.urdf": args.urdf, "scenario.trajectory": args.trajectory}
    if args.joints is not None:
        joints = [j.strip() for j in args.joints.split(",") if j.strip()]
        if not joints:
            raise ConfigError(f"--joints {args.joints!r} names no joint; give a,b,c")
        overrides["robot.joints"] = joints
    config = load_config_or_print(args, overrides)
    if config is None:  # --print-config: printed, no work
        return 0
    robot = build_robot(config)
    reports = inspect_robot(robot, config)
    urdf = str(config["robot"].get("urdf"))
    if urdf.endswith(".urdf"):
        urdf = str(resolve_path(urdf).resolve())
    text = proposed_config(robot, config, reports, urdf)
    print(format_report(robot, reports, config["scenario"]["trajectory"]))
    print("\n# ---- proposed configuration ----")
    print(text, end="")
    if args.write_config:
        write_text_atomic(Path(args.write_config), text)
        print(f"wrote {args.write_config}")
    return 0


if __name__ == "__main__":
    run(main)
