"""Shared by the fault-injection tests (tests/test_faults_*.py): run a script, check the contract.

The bad-input contract of every exopin script: exit status 2, exactly one line ``error: …`` on
stderr (warnings may precede it, a traceback never), and nothing written, or the previous outputs
left intact. :data:`TRIED` counts the hostile inputs the suite tries (each test adds its own).
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_script(name: str, *args, cwd: Path, timeout: float = 300, **kwargs):
    """Run ``scripts/<name>`` with ``args`` in ``cwd``; the completed process."""
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / name), *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        **kwargs,
    )


def snapshot(path: Path) -> dict[str, str]:
    """Every file under ``path`` (or the file itself) with the sha256 of its bytes."""
    path = Path(path)
    if path.is_file():
        return {path.name: hashlib.sha256(path.read_bytes()).hexdigest()}
    if not path.exists():
        return {}
    return {
        str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(path.rglob("*"))
        if p.is_file()
    }


def assert_refused(result, message: str | None = None, untouched: dict | None = None):
    """The contract: exit 2, one ``error:`` line last on stderr, no traceback.

    Args:
        result: a completed process (:func:`run_script`).
        message: a part the error line must contain.
        untouched: ``{path: snapshot(path) taken before}``: each must be unchanged (an output
            that did not exist must still not exist).
    """
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
    assert lines and lines[-1].startswith("error: "), result.stderr[-2000:]
    assert sum(line.startswith("error: ") for line in lines) == 1, result.stderr[-2000:]
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    if message is not None:
        assert message in lines[-1], (message, lines[-1])
    for path, before in (untouched or {}).items():
        assert snapshot(Path(path)) == before, f"{path} changed"
