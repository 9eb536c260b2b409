"""The bad-input contract of `exopin`, over every command and every option that takes a value.

Each row runs ``exopin <command> <options>`` in this process (``exopin.cli.main.main``, which the
console script and ``python -m exopin`` call; the scripts in scripts/ run the same commands) in
an empty working folder, and checks the contract: exit status 2, exactly one line on stderr, and
it starts with ``error: `` (no usage line, no traceback, no progress bar, no warning), nothing on
stdout, and nothing written (the working folder, where every default output would go, is as it
was). A row also names a part of the message, so that each is refused for the reason it is meant
to be.

Placeholders in a row: ``{file}`` an existing text file (where a folder, a .npz or a manifest is
expected), ``{dir}`` an existing empty folder (where a file is expected), ``{bad_toml}`` a TOML
file with an unknown key, ``{ro}`` a path under /proc (which cannot be written, even by root),
``{pkg}`` the installed exopin package.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from faults import snapshot

import exopin
from exopin.cli.main import COMMANDS, main

PKG = Path(exopin.__file__).resolve().parent
RO = "/proc/exopin-cannot-write"

# (command, options, a part of the error line)
ROWS = [
    # the dispatcher
    ("frob", [], "unknown command 'frob'"),
    ("--frob", [], "unknown option '--frob'"),
    # simulate
    ("simulate", ["--bogus"], "unrecognized arguments: --bogus"),
    ("simulate", ["--controller", "pid"], "unknown controller 'pid'"),
    ("simulate", ["--controller", ","], "no controller given"),
    ("simulate", ["--controller", "ctc,ctc"], "gives ctc twice"),
    ("simulate", ["--controller"], "expected one argument"),
    ("simulate", ["--urdf", "missing.urdf"], "missing.urdf"),
    ("simulate", ["--urdf", ""], "--urdf must be a non-empty path"),
    ("simulate", ["--trajectory", "nowhere.csv", "--workers", "1"], "nowhere.csv"),
    ("simulate", ["--trajectory", ""], "--trajectory must be a non-empty"),
    ("simulate", ["--trajectory", "nowhere.c3d", "--workers", "1"], "nowhere.c3d"),
    ("simulate", ["--trajectory", "{file}", "--trajectory", "x.c3d"], "file.txt"),
    ("simulate", ["--side", "up"], "invalid choice: 'up'"),
    ("simulate", ["--speed", "0"], "--speed must be positive, got 0"),
    ("simulate", ["--speed", "fast"], "--speed must be a positive number"),
    ("simulate", ["--speed", "3", "--workers", "1"], "outside the Schwartz 2008 speed classes"),
    ("simulate", ["--speed", "1.2", "--trajectory", "second"], "picks the normative reference"),
    ("simulate", ["--patient-gait", "nowhere.c3d", "--workers", "1"], "nowhere.c3d"),
    ("simulate", ["--patient-gait", ""], "--patient-gait must be a non-empty"),
    ("simulate", ["--patient-gait", "{file}.c3d"], "file.txt.c3d"),
    ("simulate", ["--duration", "-1"], "scenario.duration = -1.0 must be positive"),
    ("simulate", ["--duration", "abc"], "invalid float value: 'abc'"),
    ("simulate", ["--duration", "nan"], "scenario.duration = nan is not a number"),
    ("simulate", ["--uncertainty", "2"], "scenario.uncertainty = 2.0 must be in [0, 1)"),
    ("simulate", ["--uncertainty", "x"], "invalid float value: 'x'"),
    ("simulate", ["--seed", "-1"], "scenario.seed = -1 must be an integer >= 0"),
    ("simulate", ["--seed", "1.5"], "invalid int value: '1.5'"),
    ("simulate", ["--patient", "lazy"], "invalid choice: 'lazy'"),
    ("simulate", ["--impedance", "nope.npz"], "'nope.npz' does not exist"),
    ("simulate", ["--impedance", "{dir}"], "is a folder"),
    ("simulate", ["--impedance", "{file}", "--workers", "1"], "file.txt"),
    ("simulate", ["--config", "missing.toml"], "missing.toml"),
    ("simulate", ["--config", "{bad_toml}"], "unknown configuration key scenario.sped"),
    ("simulate", ["--config", ""], "--config must be a non-empty path"),
    ("simulate", ["--out", "{file}"], "is a file"),
    ("simulate", ["--out", "{file}/sub"], "is a file, not a folder"),
    ("simulate", ["--out", RO], "cannot be written"),
    ("simulate", ["--out", ""], "--out must be a non-empty path"),
    ("simulate", ["--workers", "0"], "--workers must be at least 1, got 0"),
    ("simulate", ["--workers", "-3"], "--workers must be at least 1, got -3"),
    ("simulate", ["--workers", "two"], "--workers must be a whole number at least 1, got 'two'"),
    ("simulate", ["--batch", "0"], "--batch must be at least 1, got 0"),
    ("simulate", ["--batch", "-2"], "--batch must be at least 1, got -2"),
    ("simulate", ["--viz", "--viz-hold", "-1"], "--viz-hold must be >= 0 [s], got -1"),
    ("simulate", ["--viz", "--viz-hold", "inf"], "--viz-hold must be >= 0 [s], got inf"),
    ("simulate", ["--viz-hold", "1"], "--viz-hold applies to --viz only"),
    ("simulate", ["--viz", "--viz-speed", "0"], "--viz-speed must be positive, got 0"),
    ("simulate", ["--viz-speed", "-1"], "--viz-speed must be positive, got -1"),
    ("simulate", ["--record", "gait.png"], "must be a file name ending in .html"),
    ("simulate", ["--record", "{file}/gait.html"], "is a file, not a folder"),
    ("simulate", ["--record", "{dir}"], "is a folder"),
    ("simulate", ["--record", ""], "--record must be a non-empty path"),
    # design
    ("design", ["--urdf", "missing.urdf"], "missing.urdf"),
    ("design", ["--config", "{bad_toml}"], "unknown configuration key scenario.sped"),
    ("design", ["--conditions", "both"], "invalid choice: 'both'"),
    ("design", ["--alpha", "-1"], "--alpha must be positive [1/s], got -1"),
    ("design", ["--alpha", "fast"], "--alpha must be a positive number [1/s], got 'fast'"),
    ("design", ["--grid", "3"], "--grid must be at least 8, got 3"),
    ("design", ["--grid", "20"], "grid must be an integer of at least 2 × knots = 40, got 20"),
    ("design", ["--grid", "many"], "--grid must be a whole number at least 8, got 'many'"),
    ("design", ["--period", "0"], "--period must be positive [s], got 0"),
    ("design", ["--period", "-1.1"], "--period must be positive [s], got -1.1"),
    ("design", ["--solver", "NOPE"], "solver 'NOPE' cannot solve the impedance SDP here"),
    ("design", ["--solver", ""], "--solver must be a non-empty"),
    ("design", ["--structure", "odd"], "invalid choice: 'odd'"),
    ("design", ["--out", "{dir}"], "is a folder"),
    ("design", ["--out", f"{RO}/d.npz"], "cannot be written"),
    ("design", ["--out", ""], "--out must be a non-empty path"),
    ("design", ["--plot", "{dir}"], "is a folder"),
    ("design", ["--gallery", "{file}"], "is a file"),
    ("design", ["--gallery", RO], "cannot be written"),
    ("design", ["--benchmark", "--gallery", "{file}"], "is a file"),
    ("design", ["--objective", "softest"], "invalid choice: 'softest'"),
    ("design", ["--deviation-deg", "0"], "--deviation-deg must be positive [deg], got 0"),
    ("design", ["--deviation-deg", "wide"], "--deviation-deg must be a positive number"),
    ("design", ["--compare", "--benchmark"], "--benchmark and --compare are two separate jobs"),
    ("design", ["--compare", "--gallery", "{file}"], "is a file"),
    # reproduce
    ("reproduce", ["--seed", "-1"], "scenario.seed = -1 must be an integer >= 0"),
    ("reproduce", ["--seed", "one"], "invalid int value: 'one'"),
    ("reproduce", ["--duration", "0.5"], "is not longer than one gait cycle"),
    ("reproduce", ["--duration", "x"], "invalid float value: 'x'"),
    ("reproduce", ["--config", "{bad_toml}"], "unknown configuration key scenario.sped"),
    ("reproduce", ["--out", "{file}"], "is a file"),
    ("reproduce", ["--out", RO], "cannot be written"),
    ("reproduce", ["--gallery", "{file}"], "is a file"),
    ("reproduce", ["--workers", "0"], "--workers must be at least 1, got 0"),
    ("reproduce", ["--batch", "0"], "--batch must be at least 1, got 0"),
    ("reproduce", ["--kernel-spread", "Sandybridge"], "give --gallery (e.g. viz)"),
    ("reproduce", ["--kernel-spread", ",", "--gallery", "{file}"], "names no OpenBLAS kernel"),
    ("reproduce", ["--kernel-spread", "Nehalem", "--gallery", "{file}"], "has no paper_natural.md"),
    # robustness
    ("robustness", ["--controller", "pid"], "unknown controller 'pid'"),
    ("robustness", ["--samples", "0"], "--samples must be at least 1, got 0"),
    ("robustness", ["--samples", "-5"], "--samples must be at least 1, got -5"),
    ("robustness", ["--duration", "-1"], "scenario.duration = -1.0 must be positive"),
    ("robustness", ["--uncertainty", "1.5"], "scenario.uncertainty = 1.5 must be in [0, 1)"),
    ("robustness", ["--seed", "-1"], "--seed must be at least 0, got -1"),
    ("robustness", ["--trajectory", ","], "--trajectory must be one or more trajectory names"),
    ("robustness", ["--trajectory", "natural,natural"], "gives the same reference twice"),
    ("robustness", ["--impedance", "nope.npz"], "'nope.npz' does not exist"),
    ("robustness", ["--config", "missing.toml"], "missing.toml"),
    ("robustness", ["--workers", "0"], "--workers must be at least 1, got 0"),
    ("robustness", ["--batch", "0"], "--batch must be at least 1, got 0"),
    ("robustness", ["--scheduler", "not an address"], "--scheduler must be 'local' or a Dask"),
    ("robustness", ["--out", "{file}"], "is a file"),
    ("robustness", ["--out", RO], "cannot be written"),
    # tune
    ("tune", ["--controller", "pid"], "unknown inner controller 'pid'"),
    ("tune", ["--controller", "imp-asmc"], "unknown inner controller 'imp-asmc'"),
    ("tune", ["--controller", "ctc,ctc"], "--controller gives ctc twice"),
    ("tune", ["--trials", "0"], "--trials must be at least 1, got 0"),
    ("tune", ["--train-samples", "0"], "--train-samples must be at least 1, got 0"),
    ("tune", ["--test-samples", "-1"], "--test-samples must be at least 1, got -1"),
    ("tune", ["--train-duration", "0"], "--train-duration must be positive [s], got 0"),
    ("tune", ["--test-duration", "-2"], "--test-duration must be positive [s], got -2"),
    ("tune", ["--trajectory", "natural,natural"], "gives the same reference twice"),
    ("tune", ["--seed", "-1"], "--seed must be at least 0, got -1"),
    ("tune", ["--uncertainty", "5"], "scenario.uncertainty = 5.0 must be in [0, 1)"),
    ("tune", ["--config", "{bad_toml}"], "unknown configuration key scenario.sped"),
    ("tune", ["--workers", "0"], "--workers must be at least 1, got 0"),
    ("tune", ["--batch", "0"], "--batch must be at least 1, got 0"),
    ("tune", ["--scheduler", "x"], "--scheduler must be 'local' or a Dask"),
    ("tune", ["--out", "{dir}"], "is a folder"),
    ("tune", ["--out", "{pkg}/configs/tuned_gains.toml"], "inside the installed exopin package"),
    ("tune", ["--report", "{dir}"], "is a folder"),
    ("tune", ["--report", "{pkg}/tuning.json"], "--report"),
    # tune --pareto
    ("tune", ["--pareto", "--controller", "pid"], "unknown controller 'pid'"),
    ("tune", ["--gait", "natural,natural"], "gives the same reference twice"),
    ("tune", ["--drive", "ideal"], "--drive needs --pareto"),
    ("tune", ["--pareto", "--drive", "nowhere.toml"], "neither ideal, realistic nor a TOML"),
    ("tune", ["--pareto", "--drive", "ideal,ideal"], "gives ideal twice"),
    ("tune", ["--pareto", "--prefer", "fast"], "unknown preference 'fast'"),
    ("tune", ["--pareto", "--bound", "speed<=3"], "must be OBJECTIVE<=VALUE"),
    ("tune", ["--pareto", "--bootstrap", "0"], "--bootstrap must be at least 1, got 0"),
    ("tune", ["--pareto", "--smoothness-level", "0"], "--smoothness-level must be"),
    ("tune", ["--pareto", "--tracking-level", "-1"], "--tracking-level must be"),
    ("tune", ["--pareto", "--sampler", "cmaes"], "unknown sampler 'cmaes'"),
    ("tune", ["--pareto", "--out-dir", "{file}"], "is a file"),
    ("tune", ["--pareto", "--configs-dir", "{file}"], "is a file"),
    ("tune", ["--pareto", "--gallery", "{file}"], "is a file"),
    ("tune", ["--pareto", "--out", "x.toml"], "--out is for the single-objective tuning"),
    # inspect
    ("inspect", ["--urdf", "missing.urdf"], "missing.urdf"),
    ("inspect", ["--joints", ",,"], "--joints must be one or more joint names"),
    ("inspect", ["--joints", "knee_flexion,knee_flexion"], "gives knee_flexion twice"),
    ("inspect", ["--joints", "nope_joint"], "nope_joint"),
    ("inspect", ["--trajectory", "nowhere.csv"], "nowhere.csv"),
    ("inspect", ["--config", "{bad_toml}"], "unknown configuration key scenario.sped"),
    ("inspect", ["--write-config", "{dir}"], "is a folder"),
    ("inspect", ["--write-config", f"{RO}/my.toml"], "cannot be written"),
    # safety
    ("safety", ["--duration", "0"], "--duration must be positive [s], got 0"),
    ("safety", ["--duration", "x"], "--duration must be a positive number [s], got 'x'"),
    ("safety", ["--cycles", "0"], "--cycles must be at least 1, got 0"),
    ("safety", ["--controllers", "pid"], "unknown controller 'pid'"),
    ("safety", ["--sections", "9"], "--sections must be some of the digits 12345"),
    ("safety", ["--sections", "11"], "each at most once"),
    ("safety", ["--sections", ""], "--sections must be some of the digits"),
    ("safety", ["--config", "{bad_toml}"], "unknown configuration key scenario.sped"),
    ("safety", ["--json", "{dir}"], "is a folder"),
    ("safety", ["--json", f"{RO}/s.json"], "cannot be written"),
    # benchmark
    ("benchmark", ["--json", "{dir}"], "is a folder"),
    ("benchmark", ["--gallery", "{file}"], "is a file"),
    ("benchmark", ["--duration", "0"], "--duration must be positive [s], got 0"),
    ("benchmark", ["--batch-duration", "-1"], "--batch-duration must be positive [s], got -1"),
    ("benchmark", ["--study-samples", "0"], "--study-samples must be at least 1, got 0"),
    ("benchmark", ["--quick", "--study-samples", "x"], "must be a whole number at least 1"),
    # gallery
    ("gallery", ["--from", "nowhere"], "'nowhere' does not exist; give an existing folder"),
    ("gallery", ["--lab-gait", "--tables-only"], "--lab-gait is a job of its own"),
    ("gallery", ["--lab-gait", "--out", "{file}"], "is a file"),
    ("gallery", ["--from", "{file}"], "is a file; give an existing folder"),
    ("gallery", ["--from", "{dir}"], "has no metrics.json"),
    ("gallery", ["--results", "{file}"], "is a file"),
    ("gallery", ["--out", "{file}"], "is a file"),
    ("gallery", ["--out", RO], "cannot be written"),
    ("gallery", ["--workers", "0"], "--workers must be at least 1, got 0"),
    ("gallery", ["--robustness", ""], "--robustness must be a non-empty"),
    ("gallery", ["--safety", ""], "--safety must be a non-empty"),
    # family
    ("family", ["--family", "nowhere.toml"], "'nowhere.toml' does not exist"),
    ("family", ["--family", "{dir}"], "is a folder"),
    ("family", ["--family", "{bad_toml}"], "bad.toml"),
    ("family", ["--duration", "0"], "--duration must be positive [s], got 0"),
    ("family", ["--out", "{file}"], "is a file"),
    ("family", ["--workers", "0"], "--workers must be at least 1, got 0"),
    # conditions
    ("conditions", ["--seed", "-1"], "--seed must be at least 0, got -1"),
    ("conditions", ["--samples", "-5"], "--samples must be at least 1, got -5"),
    ("conditions", ["--samples", "0"], "--samples must be at least 1, got 0"),
    ("conditions", ["--joints", "0"], "--joints must be at least 1, got 0"),
    ("conditions", ["--period", "0"], "--period must be in [0.2, 20] [s], got 0"),
    ("conditions", ["--period", "50"], "--period must be in [0.2, 20] [s], got 50"),
    ("conditions", ["--climb-starts", "-1"], "--climb-starts must be at least 0, got -1"),
    ("conditions", ["--climb-steps", "-1"], "--climb-steps must be at least 0, got -1"),
    ("conditions", ["--gallery", "{file}"], "is a file"),
    ("conditions", ["--gallery", RO], "cannot be written"),
]


def _prepare(tmp_path: Path, args: list[str]) -> list[str]:
    """The fixtures the placeholders name, made in ``tmp_path``; the options with them filled."""
    (tmp_path / "file.txt").write_text("not what was asked for\n")
    (tmp_path / "empty").mkdir()
    (tmp_path / "bad.toml").write_text("[scenario]\nsped = 3\n")
    where = {
        "file": "file.txt",
        "dir": "empty",
        "bad_toml": "bad.toml",
        "pkg": str(PKG),
    }
    return [arg.format(**where) for arg in args]


@pytest.mark.parametrize(
    ("command", "options", "message"),
    ROWS,
    ids=[f"{c} {' '.join(o)}".strip() for c, o, _ in ROWS],
)
def test_a_bad_value_is_one_error_line_exit_2_nothing_printed_nothing_written(
    tmp_path, monkeypatch, capsys, command, options, message
):
    monkeypatch.chdir(tmp_path)
    argv = [command, *_prepare(tmp_path, options)]
    before = snapshot(tmp_path)
    listing = sorted(p.name for p in tmp_path.iterdir())
    status = main(argv)
    out, err = capsys.readouterr()
    assert status == 2, (status, err)
    assert out == "", out
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert message in lines[0], (message, lines[0])
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == listing  # no folder made either
    assert not Path(RO).exists()


def test_the_table_covers_every_command_and_every_option_that_takes_a_value():
    """A new option must get a row here (at least one bad value)."""
    from exopin.cli.main import command_module

    tried = {(c, o) for c, options, _ in ROWS for o in options if o.startswith("--")}
    missing = []
    for verb in COMMANDS:
        for action in command_module(verb).parser()._actions:
            if action.nargs == 0 or not action.option_strings:
                continue
            if (verb, action.option_strings[-1]) not in tried:
                missing.append(f"{verb} {action.option_strings[-1]}")
    assert not missing, missing
    assert len(ROWS) >= 80
