"""C3D files (Vicon Nexus, Qualisys, Motion Analysis...) read through ezc3d.

Why ezc3d (https://github.com/pyomeco/ezc3d): it is maintained, it reads and writes C3D (the tests
write their own files with it, no download), it hands back numpy arrays, and it reads the files of
every vendor (Intel and DEC processor formats, Nexus's and Qualisys's parameter layouts). It is an
optional extra: ``pip install 'exopin[lab]'``.

What is read (:class:`~exopin.reference.recording.Recording`):

* every point as a 3-component angle [deg]: Plug-in Gait stores ``RHipAngles`` and the like as
  points whose X, Y, Z are the sagittal, frontal and transverse angles; a sample with a negative
  residual (a gap) is NaN;
* the angle unit from ``POINT:ANGLE_UNITS`` (``deg`` when the file gives none; ``rad`` is
  converted);
* the events from ``EVENT:CONTEXTS``, ``EVENT:LABELS`` and ``EVENT:TIMES`` as Nexus writes them:
  contexts ``Right``/``Left``, labels ``Foot Strike``/``Foot Off``, and TIMES a 2 × N array of
  minutes (row 0) and seconds (row 1), the time being ``60 · minutes + seconds`` from capture
  frame 0;
* the frame rate and the first frame of the trial from the header (a trial cropped in Nexus
  starts at a later frame).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from exopin.cli.common import atomic_path
from exopin.errors import MissingExtra, TrajectoryError
from exopin.reference.recording import Event, Recording, degrees_factor

#: The command that installs the C3D reader.
LAB_INSTALL = "pip install 'exopin[lab]'"


def _ezc3d(source: str):
    try:
        import ezc3d
    except ImportError as exc:
        raise MissingExtra(
            f"reading the C3D file {source!r} needs the lab extra: {LAB_INSTALL} (ezc3d is not "
            f"installed: {exc})"
        ) from exc
    return ezc3d


def _value(group: dict, key: str):
    entry = group.get(key)
    return None if entry is None else entry.get("value")


def read_c3d(path: str | Path) -> Recording:
    """Read the joint angles and events of a C3D file (module docstring).

    Raises:
        MissingExtra: ezc3d is not installed.
        TrajectoryError: a missing or unreadable file, an unknown angle unit or malformed events.
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise TrajectoryError(
            f"gait file {source!r} does not exist (or is not a file); check the path"
        )
    ezc3d = _ezc3d(source)
    try:
        c3d = ezc3d.c3d(source)
    except Exception as exc:  # ezc3d raises RuntimeError/IOError with its own text
        raise TrajectoryError(f"cannot read the C3D file {source!r}: {exc}") from None
    params = c3d["parameters"]
    point = params.get("POINT", {})
    labels = list(_value(point, "LABELS") or [])
    for extra in ("LABELS2", "LABELS3", "LABELS4"):
        labels += list(_value(point, extra) or [])
    points = np.asarray(c3d["data"]["points"], dtype=float)  # (4, n_points, frames)
    labels = [str(s).strip() for s in labels[: points.shape[1]]]
    unit = _value(point, "ANGLE_UNITS")
    unit = (unit[0] if len(unit) else "deg") if isinstance(unit, list | tuple) else (unit or "deg")
    factor = degrees_factor(unit, source, "POINT:ANGLE_UNITS")
    angles = {}
    for i, label in enumerate(labels):
        if label and label not in angles:
            angles[label] = factor * points[:3, i, :].T
    header = c3d["header"]["points"]
    rate = float(header["frame_rate"])
    return Recording(
        source=source,
        rate=rate,
        first_frame=int(header["first_frame"]),
        angles=angles,
        events=_events(params, source),
        units=str(unit),
    )


def _events(params: dict, source: str) -> tuple[Event, ...] | None:
    """The EVENT group's events, or None if the file has none."""
    group = params.get("EVENT")
    if not group or "TIMES" not in group:
        return None
    times = np.asarray(_value(group, "TIMES"), dtype=float)
    if times.size == 0:
        return ()
    if times.ndim != 2 or times.shape[0] != 2:
        raise TrajectoryError(
            f"{source}: EVENT:TIMES has shape {times.shape}; C3D events are a 2 × N array of "
            "minutes and seconds"
        )
    n = times.shape[1]
    contexts = [str(s).strip() for s in (_value(group, "CONTEXTS") or [])]
    labels = [str(s).strip() for s in (_value(group, "LABELS") or [])]
    if len(contexts) < n or len(labels) < n:
        raise TrajectoryError(
            f"{source}: {n} event times but {len(contexts)} EVENT:CONTEXTS and {len(labels)} "
            "EVENT:LABELS; every event needs a context (Right/Left) and a label (Foot Strike...)"
        )
    seconds = 60.0 * times[0] + times[1]
    return tuple(Event(contexts[i], labels[i], float(seconds[i])) for i in range(n))


def write_c3d(
    path: str | Path,
    angles: dict[str, np.ndarray],
    rate: float,
    events: list[Event] | tuple[Event, ...] = (),
    *,
    first_frame: int = 0,
    units: str = "deg",
) -> Path:
    """Write joint angles and events as a C3D file with Nexus's conventions (for tests, examples).

    Args:
        path: the file to write.
        angles: label → samples, shape (frames, 3) in ``units``; NaN marks a gap.
        rate: the frame rate [Hz].
        events: the events (times from capture frame 0 [s]).
        first_frame: the capture frame of the first sample (0-based).
        units: ``deg`` or ``rad`` (``POINT:ANGLE_UNITS``).

    Returns:
        The path written.
    """
    ezc3d = _ezc3d(str(path))
    c3d = ezc3d.c3d()
    labels = list(angles)
    frames = {np.shape(a)[0] for a in angles.values()}
    if len(frames) != 1:
        raise TrajectoryError(f"write_c3d: the angles have different lengths {frames}")
    n = frames.pop()
    points = np.ones((4, len(labels), n))
    for i, label in enumerate(labels):
        points[:3, i, :] = np.asarray(angles[label], dtype=float).T
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(rate)]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    c3d["data"]["points"] = points
    c3d.add_parameter("POINT", "ANGLE_UNITS", units)
    c3d.add_parameter("POINT", "ANGLES", labels)
    if events:
        times = np.array([[e.time // 60.0 for e in events], [e.time % 60.0 for e in events]])
        c3d.add_parameter("EVENT", "USED", len(events))
        c3d.add_parameter("EVENT", "CONTEXTS", [e.context for e in events])
        c3d.add_parameter("EVENT", "LABELS", [e.label for e in events])
        c3d.add_parameter("EVENT", "DESCRIPTIONS", ["" for _ in events])
        c3d.add_parameter("EVENT", "SUBJECTS", ["Subject" for _ in events])
        c3d.add_parameter("EVENT", "ICON_IDS", [1 if "Strike" in e.label else 2 for e in events])
        c3d.add_parameter("EVENT", "GENERIC_FLAGS", [0 for _ in events])
        c3d.add_parameter("EVENT", "TIMES", times)
    c3d["header"]["points"]["first_frame"] = int(first_frame)
    with atomic_path(path) as tmp:  # a failed write leaves no half-written trial
        c3d.write(str(tmp))
    return Path(path)
