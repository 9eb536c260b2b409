"""The recorded animation: Meshcat's self-contained static HTML page, written atomically.

The page holds Meshcat's viewer (three.js, about 0.85 MB of JavaScript) and the scene's drawing
commands as ``data:`` URIs; it opens from disk, offline, in any WebGL browser, and plays the
animation once (the timeline in "Open Controls › Animations" scrubs and replays it). No server is
started to write it (:class:`~exopin.viz.recorder.SceneRecorder`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from exopin.cli.common import atomic_path
from exopin.errors import ExopinError
from exopin.model.robot import Robot
from exopin.simulation.log import RunLog
from exopin.viz.recorder import SceneRecorder
from exopin.viz.scene import SceneInfo, draw_runs


def check_record_path(path: str | Path) -> Path:
    """The path of an HTML recording, refused unless it ends in ``.html``.

    Raises:
        ExopinError: the file name does not end in ``.html``.
    """
    target = Path(path)
    if target.suffix.lower() != ".html" or not target.stem:
        raise ExopinError(
            f"the recording {str(path)!r} must be a file name ending in .html "
            "(it is a self-contained web page), e.g. --record gait.html"
        )
    return target


def static_html(
    robot: Robot, logs: Mapping[str, RunLog] | RunLog, **options: Any
) -> tuple[str, SceneInfo]:
    """Draw runs in memory; return Meshcat's static HTML page and what was drawn.

    Args:
        robot: the robot the runs were simulated with.
        logs: the runs by name, or one log.
        **options: the keyword options of :func:`exopin.viz.scene.draw_runs` (``rate_hz``,
            ``speed``, ``reference``, ``repetitions``).
    """
    recorder = SceneRecorder()
    info = draw_runs(recorder.viewer(), robot, logs, **options)
    return recorder.get_scene(), info


def record_html(
    path: str | Path, robot: Robot, logs: Mapping[str, RunLog] | RunLog, **options: Any
) -> Path:
    """Write the animation of runs as one self-contained HTML file; return its path.

    The page is built completely before anything is written, and written through
    :func:`exopin.cli.common.atomic_path`: on any error no file (and no partial file) is left.

    Raises:
        ExopinError: a path not ending in ``.html``; any error of :func:`static_html`.
    """
    target = check_record_path(path)
    html, _ = static_html(robot, logs, **options)
    with atomic_path(target) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return target
