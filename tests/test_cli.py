"""The ``exopin`` command: its verbs, --version, --help with every default, the thin scripts.

Also what every command shares (exopin.cli.common): an option's default in its help, argparse's
errors as one line, the validators, an OSError about a path as one line (a bug keeps its
traceback), Ctrl-C as status 130; and what the move out of the scripts put in the library (the
tuned file's guard, the progress of the long commands).
"""

from __future__ import annotations

import argparse
import ast
import errno
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

import exopin
from exopin.cli import common
from exopin.cli.main import COMMANDS, SCRIPTS, command_module, main

ROOT = Path(__file__).resolve().parents[1]
#: The verbs the issue asks for (besides family and conditions).
VERBS = ("simulate", "design", "reproduce", "robustness", "tune", "inspect", "safety",
         "benchmark", "gallery")  # fmt: skip


def test_help_lists_every_verb_with_one_line(capsys):
    assert main(["--help"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.startswith("usage: exopin <command>")
    listed = {line.split()[0] for line in out.splitlines() if line.startswith("  ")}
    assert set(VERBS) <= set(COMMANDS) and set(COMMANDS) <= listed
    for verb, (_, about) in COMMANDS.items():
        assert f"  {verb} " in out and about in out


def test_version_is_the_packages(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"exopin {exopin.__version__}\n"


def test_no_command_prints_the_help_on_stderr_and_exits_2(capsys):
    assert main([]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("usage: exopin <command>") and "simulate" in err


def test_python_dash_m_exopin_runs_the_command(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "exopin", "--help"], cwd=tmp_path, capture_output=True,
        text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert all(f"  {verb} " in done.stdout for verb in COMMANDS)


def _value_options(parser: argparse.ArgumentParser):
    return [a for a in parser._actions if a.option_strings and a.nargs != 0]


@pytest.mark.parametrize("verb", list(COMMANDS))
def test_each_verbs_help_shows_every_default(verb, capsys):
    module = command_module(verb)
    parser = module.parser()
    assert parser.prog == f"exopin {verb}"
    formatter = parser._get_formatter()
    options = _value_options(parser)
    assert options
    for action in options:
        text = formatter._expand_help(action)
        assert "default" in text, (verb, action.option_strings, text)
    assert main([verb, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: exopin {verb}")
    for action in options:
        assert action.option_strings[-1] in out
    # the examples: the command, and the script that runs it from a checkout
    assert f"exopin {verb}" in module.__doc__ and f"python scripts/{SCRIPTS[verb]}" in out


def _code_lines(path: Path) -> int:
    """Lines of a script that are not its docstring, comments or blank."""
    text = path.read_text()
    tree = ast.parse(text)
    doc_end = tree.body[0].end_lineno if ast.get_docstring(tree) else 0
    lines = text.splitlines()[doc_end:]
    return sum(1 for line in lines if line.strip() and not line.lstrip().startswith("#"))


def test_every_script_is_a_command_or_the_readme_tool():
    scripts = {p.name for p in (ROOT / "scripts").glob("*.py")}
    assert scripts == {*SCRIPTS.values(), "sync_readme.py"}


@pytest.mark.parametrize("verb", list(COMMANDS))
def test_each_script_is_a_thin_wrapper_with_the_verbs_help(verb, monkeypatch, capsys):
    path = ROOT / "scripts" / SCRIPTS[verb]
    assert _code_lines(path) <= 15
    tree = ast.parse(path.read_text())
    assert f"python scripts/{SCRIPTS[verb]}" in ast.get_docstring(tree)  # its examples
    imports = {(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
               for a in n.names}  # fmt: skip
    assert (f"exopin.cli.{COMMANDS[verb][0]}", "main") in imports
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.ClassDef)]
    assert main([verb, "--help"]) == 0
    expected = capsys.readouterr().out
    monkeypatch.setattr(sys, "argv", [str(path), "--help"])
    with pytest.raises(SystemExit) as stop:
        runpy.run_path(str(path), run_name="__main__")
    assert stop.value.code == 0
    assert capsys.readouterr().out == expected


def test_the_help_formatter_appends_a_default_unless_the_help_says_it():
    parser = common.Parser("x", "about")
    parser.add_argument("--n", type=int, default=3, help="count")
    parser.add_argument("--m", type=int, default=3, help="count (default 3, the rule)")
    parser.add_argument("--flag", action="store_true", help="a switch")
    text = parser.format_help()
    assert "count (default: 3)" in text and "(default 3, the rule)" in text
    assert "default: 3) (default" not in text and "a switch (default" not in text


def test_argparse_errors_are_one_usage_error_naming_the_help():
    parser = common.Parser("x", "about")
    parser.add_argument("--n", type=common.positive_int, default=1)
    with pytest.raises(common.UsageError, match=r"^--n must be at least 1, got 0; see exopin x"):
        parser.parse_args(["--n", "0"])
    with pytest.raises(common.UsageError, match=r"unrecognized arguments: --m 2; see exopin x"):
        parser.parse_args(["--m", "2"])


@pytest.mark.parametrize(
    ("check", "good", "bad", "message"),
    [
        (common.positive_int, ("1", 1), "0", "must be at least 1, got 0"),
        (common.non_negative_int, ("0", 0), "-1", "must be at least 0, got -1"),
        (common.int_at_least(8), ("8", 8), "7.5", "must be a whole number at least 8"),
        (common.positive_float, ("0.5", 0.5), "0", "must be positive, got 0"),
        (common.positive_float, ("2", 2.0), "inf", "must be positive, got inf"),
        (common.non_negative_float, ("0", 0.0), "nan", "must be >= 0, got nan"),
        (common.fraction, ("0.2", 0.2), "1", "must be in [0, 1), got 1"),
        (
            common.names(("a", "b"), "letter", "all"),
            ("all", ("a", "b")),
            "a,c",
            "unknown letter 'c'; choose from a, b, all",
        ),  # fmt: skip
        (common.names(("a", "b"), "letter"), ("b,a", ("b", "a")), "a,a", "gives a twice"),
        (common.names(what="x", distinct=False), ("p,p", ("p", "p")), " , ", "one or more x"),
        (common.scheduler, ("tcp://10.0.0.1:8786", "tcp://10.0.0.1:8786"), "tcp://x", "'local'"),
        (common.scheduler, ("local", "local"), "", "'local' or a Dask scheduler address"),
        (common.not_empty, ("a", "a"), " ", "must be a non-empty path"),
    ],
)
def test_validators_accept_and_refuse(check, good, bad, message):
    text, value = good
    assert check(text) == value
    with pytest.raises(argparse.ArgumentTypeError, match=message.replace("(", r"\(")
                       .replace(")", r"\)").replace("[", r"\[")):  # fmt: skip
        check(bad)


def _raiser(exc: BaseException):
    def main(argv):
        raise exc

    return main


@pytest.mark.parametrize(
    "exc",
    [
        PermissionError(errno.EACCES, "Permission denied", "/x/out.npz"),
        OSError(errno.EROFS, "Read-only file system", "/mnt/ro/metrics.json"),
        NotADirectoryError(errno.ENOTDIR, "Not a directory", "a.txt/out"),
        OSError(errno.ENOSPC, "No space left on device"),
    ],
)
def test_an_os_error_about_a_path_is_one_line_exit_2(exc, capsys):
    assert common.execute(_raiser(exc)) == 2
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert out == "" and len(lines) == 1 and lines[0].startswith(f"error: {exc.strerror}")
    if exc.filename:
        assert repr(exc.filename) in lines[0]


def test_a_bug_keeps_its_traceback_and_ctrl_c_is_130(capsys):
    with pytest.raises(ZeroDivisionError):
        common.execute(_raiser(ZeroDivisionError("a bug")))
    with pytest.raises(ConnectionResetError):  # an OSError about no path: a bug too
        common.execute(_raiser(ConnectionResetError(errno.ECONNRESET, "reset")))
    assert common.execute(_raiser(KeyboardInterrupt())) == 130
    assert capsys.readouterr().err == "error: interrupted\n"
    with pytest.raises(SystemExit) as stop:
        common.run(lambda argv: 0)
    assert stop.value.code == 0


def test_tune_refuses_to_write_into_the_package_unless_forced(tmp_path):
    from exopin.cli.cmd_tune import PACKAGE_DIR, check_not_shipped
    from exopin.errors import OutputError

    shipped = PACKAGE_DIR / "configs" / "tuned_gains.toml"
    assert shipped.is_file()
    with pytest.raises(OutputError, match="--force-shipped"):
        check_not_shipped(shipped, "--out", force=False)
    check_not_shipped(shipped, "--out", force=True)  # how the developers regenerate it
    check_not_shipped(tmp_path / "tuned.toml", "--out", force=False)
    default = command_module("tune").parser().parse_args([]).out
    assert not Path(default).is_absolute() and not (Path.cwd() / default).resolve().is_relative_to(
        PACKAGE_DIR
    )


def test_the_long_commands_report_progress():
    from exopin.impedance.condition_experiment import run_experiment
    from exopin.reports.safety_report import count_runs

    ticks = []
    result = run_experiment(samples=2, climb_starts=1, climb_steps=1, n_points=40, steps=40,
                            progress=lambda: ticks.append(1))  # fmt: skip
    assert len(ticks) == 2 + result["climb"]["starts"] * 1
    names = ("imp-asmc", "asmc", "ctc")
    # 1: one run each; 2: imp-asmc and asmc; 3 and 4: two each; 5: no tank and five tanks
    assert count_runs(names, "12345") == 3 + 2 + 6 + 6 + 6
    assert count_runs(("ctc",), "2") == 1
