"""A study's output directory as its memory: a journal of finished runs that knows its inputs.

``runs.jsonl`` holds two kinds of lines, each a JSON object:

- an **inputs record**, ``{"inputs": {...}}``: the fingerprint of everything a run's result
  depends on (:meth:`exopin.studies.Study.inputs`: the URDF's contents, each trajectory file's
  contents, the merged configuration, the impedance file and designs, the seed, the sample
  stream and distribution, the exopin version and a hash of its source). The first line of a
  journal is one; a later one only *adds* components (a trajectory the study is extended with),
  written before any run that needs it;
- a **run record** (:meth:`~exopin.studies.runs.RunResult.to_json`), appended and flushed to disk
  as soon as the run ends, so an interrupted study loses at most the runs that were executing.

Because the inputs travel with the runs, a journal is recognised on its own: without its
``study.json``, or copied into another study's directory. ``study.json`` is a readable copy
(rewritten on every run of the study, with the study's description); it is consulted only when
there is no journal.

**The resume rule.** A study run into a directory that holds a journal compares its inputs with
the journal's: every component both have must be equal (a trajectory the journal does not know
is an extension, recorded and run; one the study no longer asks for is left alone). Equal: the
runs already in the journal are skipped. Different: :class:`InputsChanged` names each component
that changed and nothing is written; ``fresh=True`` (``--fresh``) starts again instead, after
moving the old journal aside as ``runs.old.jsonl`` and ``study.old.json`` (one generation: an
earlier ``.old`` pair is replaced). The number of samples and the controllers are not inputs of a
run (sample i never depends on their number), so a study can be extended in place. A journal
without an inputs record (an older exopin's), or whose records contradict each other (two
journals joined), is refused the same way: its runs are never mixed with new ones.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from exopin.cli.common import write_text_atomic
from exopin.errors import ConfigError
from exopin.studies.runs import RunResult

STUDY_FILE = "study.json"
JOURNAL_FILE = "runs.jsonl"
OLD_STUDY_FILE = "study.old.json"
OLD_JOURNAL_FILE = "runs.old.jsonl"

#: What to do about a directory that cannot be resumed (the end of every refusal).
_ADVICE = (
    f"use another --out, or --fresh to start again (the old journal is kept as {OLD_JOURNAL_FILE})"
)


class InputsChanged(ConfigError):
    """A study directory whose journal was made with other inputs (or cannot say with which)."""


class Journal:
    """The finished runs of one study in one directory.

    Args:
        out_dir: the study's output directory (created if needed).
        inputs: the study's inputs (:meth:`exopin.studies.Study.inputs`), JSON values.
        description: what ``study.json`` records beside the inputs.
        fresh: start again: move an existing journal and ``study.json`` aside instead of
            resuming them.

    Attributes:
        previous: where the old journal was moved by ``fresh`` (None if nothing was moved).

    Raises:
        InputsChanged: ``out_dir`` holds a journal (or, without one, a ``study.json``) made with
            other inputs, or one that does not record its inputs; nothing is written.
        ConfigError: a journal line that is not a record.
    """

    def __init__(
        self,
        out_dir: str | Path,
        inputs: Mapping[str, Any],
        description: Mapping[str, Any],
        fresh: bool = False,
    ):
        self.dir = Path(out_dir)
        self.path = self.dir / JOURNAL_FILE
        self.inputs = json.loads(json.dumps(dict(inputs)))
        self.previous: Path | None = None
        study_path = self.dir / STUDY_FILE
        if fresh:
            self.previous = self._move_aside()
            stored = None
        else:
            stored = self._stored_inputs()
        if stored is not None:
            changes = differences(stored, self.inputs)
            if changes:
                raise InputsChanged(
                    f"{self.dir} was made with other inputs ({'; '.join(changes)}); {_ADVICE}"
                )
        self.dir.mkdir(parents=True, exist_ok=True)
        recorded = self._read()[0] if self.path.exists() else None
        if recorded is None:
            # A new journal (or one with no complete line): the inputs record comes first.
            write_text_atomic(self.path, _line({"inputs": self.inputs}))
        else:
            self._drop_partial_line()
            added = {k: v for k, v in self.inputs.items() if k not in recorded}
            if added:  # an extension (a new trajectory): recorded before any of its runs
                self._append_line(_line({"inputs": added}))
        merged = {**(recorded or {}), **self.inputs}
        write_text_atomic(
            study_path,
            json.dumps({"inputs": merged, **description}, indent=2, allow_nan=False) + "\n",
        )

    def load(self) -> dict[str, RunResult]:
        """The finished runs, by run id (a line cut short by an interruption is dropped)."""
        return self._read()[1]

    def append(self, result: RunResult) -> None:
        """Add one finished run, durably (flushed and synced before returning)."""
        self._append_line(json.dumps(result.to_json(), allow_nan=False) + "\n")

    # --- reading ------------------------------------------------------------------------------

    def _stored_inputs(self) -> dict[str, Any] | None:
        """The inputs the directory was made with: the journal's, else ``study.json``'s.

        Raises:
            InputsChanged: a journal with runs but no inputs record, or a ``study.json`` that
                does not record its inputs.
        """
        if self.path.exists():
            inputs, runs = self._read()
            if inputs is None and runs:
                raise InputsChanged(
                    f"{self.path} does not record the inputs its runs were made with (a journal "
                    f"of an older exopin); {_ADVICE}"
                )
            return inputs
        study_path = self.dir / STUDY_FILE
        if not study_path.exists():
            return None
        try:
            stored = json.loads(study_path.read_text(encoding="utf-8"))["inputs"]
            if not isinstance(stored, dict):
                raise TypeError("'inputs' is not an object")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise InputsChanged(
                f"{study_path} is not a study file of this exopin (no record of its inputs: "
                f"{exc}); {_ADVICE}"
            ) from exc
        return stored

    def _records(self) -> Iterator[tuple[int, dict[str, Any]]]:
        """``(line number, object)`` of every complete line (an unfinished last one is skipped)."""
        with self.path.open(encoding="utf-8") as f:
            for number, line in enumerate(f, 1):
                if not line.endswith("\n") or not line.strip():
                    continue  # unfinished: cut short by an interruption
                try:
                    record = json.loads(line)
                    if not isinstance(record, dict):
                        raise TypeError("not a JSON object")
                except (ValueError, TypeError) as exc:
                    raise ConfigError(
                        f"{self.path} line {number} is not a journal record ({exc}); delete the "
                        "line (that run will run again), or use --fresh to start again"
                    ) from exc
                yield number, record

    def _read(self) -> tuple[dict[str, Any] | None, dict[str, RunResult]]:
        """The journal's inputs (its records merged; None if it has none) and its runs.

        Raises:
            InputsChanged: two inputs records that disagree, or a run before any inputs record
                or of a trajectory they do not list (a journal joined or edited by hand).
            ConfigError: a line that is not a record.
        """
        inputs: dict[str, Any] | None = None
        seen: dict[str, int] = {}
        runs: dict[str, RunResult] = {}
        for number, record in self._records():
            if "inputs" in record:
                part = record["inputs"]
                if not isinstance(part, dict):
                    raise ConfigError(
                        f"{self.path} line {number}: the inputs record is not an object; {_ADVICE}"
                    )
                inputs = {} if inputs is None else inputs
                for key, value in part.items():
                    if key in inputs and inputs[key] != value:
                        raise InputsChanged(
                            f"{self.path} line {number} records other inputs than line "
                            f"{seen[key]} ({_describe(key, inputs[key], value)}): the journals "
                            f"of two studies joined; {_ADVICE}"
                        )
                    inputs.setdefault(key, value)
                    seen.setdefault(key, number)
                continue
            try:
                result = RunResult.from_json(record)
            except (ValueError, KeyError, TypeError) as exc:
                raise ConfigError(
                    f"{self.path} line {number} is not a run record ({exc}); delete the line "
                    "(that run will run again), or use --fresh to start again"
                ) from exc
            if inputs is None:
                # The caller decides: no inputs record at all is an older exopin's journal.
                runs[result.run_id] = result
                continue
            if f"trajectory:{result.trajectory}" not in inputs:
                raise InputsChanged(
                    f"{self.path} line {number} is a run of trajectory {result.trajectory!r}, "
                    f"which the journal's inputs do not list (an edited or joined journal); "
                    f"{_ADVICE}"
                )
            runs[result.run_id] = result
        if inputs is None and runs:
            raise InputsChanged(
                f"{self.path} does not record the inputs its runs were made with (a journal of "
                f"an older exopin); {_ADVICE}"
            )
        return inputs, runs

    # --- writing ------------------------------------------------------------------------------

    def _move_aside(self) -> Path | None:
        """``--fresh``: rename the journal and ``study.json`` to their ``.old`` names."""
        moved = None
        for name, old in ((JOURNAL_FILE, OLD_JOURNAL_FILE), (STUDY_FILE, OLD_STUDY_FILE)):
            source = self.dir / name
            if source.is_file():
                os.replace(source, self.dir / old)
                moved = moved or self.dir / old
        return moved

    def _drop_partial_line(self) -> None:
        """Truncate an unfinished last line (no newline) left by an interrupted write."""
        with self.path.open("rb+") as f:
            data = f.read()
            if data and not data.endswith(b"\n"):
                f.truncate(data.rfind(b"\n") + 1)

    def _append_line(self, line: str) -> None:
        with self.path.open("a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())


def _line(record: Mapping[str, Any]) -> str:
    return json.dumps(record, sort_keys=True, allow_nan=False) + "\n"


# --- naming what changed --------------------------------------------------------------------

#: The order in which changes are named (components not listed come last, by name).
_ORDER = ("format", "robot", "trajectory:", "impedance_file", "impedance:", "config", "seed")


def differences(stored: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """What changed between the inputs a journal was made with and a study's, in words.

    Only components both have are compared (a new trajectory is an extension). A journal format
    that differs is the only change named (the other components may not be comparable).
    """
    if stored.get("format") != current.get("format"):
        return [_describe("format", stored.get("format"), current.get("format"))]
    keys = [k for k in current if k in stored and stored[k] != current[k]]

    def rank(key: str) -> tuple[int, str]:
        for i, prefix in enumerate(_ORDER):
            if key == prefix or (prefix.endswith(":") and key.startswith(prefix)):
                return i, key
        return len(_ORDER), key

    return [_describe(k, stored[k], current[k]) for k in sorted(keys, key=rank)]


def _describe(key: str, old: Any, new: Any) -> str:
    """One change in words, e.g. ``the seed 0 → 1``."""
    if key == "robot":
        return _describe_robot(old, new)
    if key.startswith("trajectory:"):
        name = key.partition(":")[2]
        if isinstance(old, dict) and isinstance(new, dict) and "file" in old and "file" in new:
            return f"the trajectory file {new['file']} changed"
        return f"the trajectory {name} is another reference ({_short(old)} → {_short(new)})"
    if key.startswith("impedance:"):
        return f"the impedance design for {key.partition(':')[2]} changed"
    if key == "impedance_file":
        if old and new:
            return f"the impedance file {new.get('file')} changed"
        return f"the impedance {_impedance_label(old)} → {_impedance_label(new)}"
    if key == "config":
        return _describe_config(old, new)
    if key == "source":
        return "the exopin source code changed"
    if key == "exopin":
        return f"the exopin version {old} → {new}"
    if key == "libraries":
        return "the libraries: " + _dotted_changes(old, new)
    if key == "distribution":
        return "the sample distribution: " + _dotted_changes(old, new)
    if key == "stream":
        return f"the sample stream {old} → {new}"
    if key == "format":
        return f"the journal format {old} → {new}"
    return f"the {key} {_short(old)} → {_short(new)}"


def _describe_robot(old: Any, new: Any) -> str:
    if not (isinstance(old, dict) and isinstance(new, dict)):
        return f"the robot {_short(old)} → {_short(new)}"
    if "urdf" in old and "urdf" in new:
        if old["urdf"] == new["urdf"]:
            return f"the URDF {new['urdf']} changed"
        return f"the URDF {old['urdf']} → {new['urdf']} (other contents)"
    if old.get("model") == new.get("model") and "model" in new:
        return (
            f"the robot {new['model']} of example-robot-data {old.get('version')} → "
            f"{new.get('version')}"
        )
    return f"the robot {_robot_label(old)} → {_robot_label(new)}"


def _robot_label(robot: Mapping[str, Any]) -> str:
    return str(robot.get("urdf") or robot.get("model"))


def _impedance_label(value: Any) -> str:
    return f"file {value.get('file')}" if isinstance(value, dict) else "the certified default"


def _describe_config(old: Any, new: Any) -> str:
    return "the configuration: " + _dotted_changes(old, new)


def _dotted_changes(old: Any, new: Any, limit: int = 3) -> str:
    """``a.b 1 → 2, c absent → 3``: the differing leaves of two JSON values."""
    flat_old, flat_new = _flatten(old), _flatten(new)
    keys = [k for k in sorted(set(flat_old) | set(flat_new)) if flat_old.get(k) != flat_new.get(k)]
    parts = [
        f"{k} {_short(flat_old[k]) if k in flat_old else 'absent'} → "
        f"{_short(flat_new[k]) if k in flat_new else 'absent'}"
        for k in keys[:limit]
    ]
    if len(keys) > limit:
        parts.append(f"and {len(keys) - limit} more")
    return ", ".join(parts) if parts else "changed"


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict) and value:
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix or "value": value}


def _short(value: Any, width: int = 40) -> str:
    text = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
    return text if len(text) <= width else text[: width - 1] + "…"
