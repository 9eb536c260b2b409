"""The live viewer: Meshcat's server, the runs drawn into it, and a wait for the user.

:func:`serve` starts Meshcat's own server (a subprocess listening on 127.0.0.1, ports from
7000/6000 up), draws the runs and sets their animation, which plays when a browser opens the URL
and can then be scrubbed and replayed in "Open Controls › Animations". Nothing opens a browser:
on a machine without one the URL is still printed and the server still serves it (for example
through an SSH tunnel). ``scripts/simulate.py --viz`` calls this; ``--record`` never starts a
server (and the tests start one only to fetch its page and stop it).
"""

from __future__ import annotations

import contextlib
import io
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TextIO

from exopin.errors import ExopinError
from exopin.model.robot import Robot
from exopin.simulation.log import RunLog
from exopin.viz.recorder import import_meshcat
from exopin.viz.scene import SceneInfo, draw_runs


@dataclass(eq=False)
class LiveViewer:
    """A running Meshcat server with runs drawn in it.

    Attributes:
        viewer: the ``meshcat.Visualizer`` connected to the server.
        info: what was drawn.
    """

    viewer: Any
    info: SceneInfo

    @property
    def url(self) -> str:
        """The page to open in a browser."""
        return str(self.viewer.url())

    def close(self) -> None:
        """Stop the server (also done by Meshcat when the Python process exits)."""
        _stop(self.viewer)


def _stop(viewer) -> None:
    proc = getattr(viewer.window, "server_proc", None)
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait()


def serve(robot: Robot, logs: Mapping[str, RunLog] | RunLog, **options: Any) -> LiveViewer:
    """Start a Meshcat server and draw the runs in it (see :func:`exopin.viz.scene.draw_runs`).

    Raises:
        ExopinError: the server cannot start; any error of ``draw_runs`` (the server is stopped).
    """
    meshcat = import_meshcat()
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; we print ours
            viewer = meshcat.Visualizer()
    except Exception as exc:  # meshcat raises RuntimeError or a zmq error
        raise ExopinError(
            f"cannot start the Meshcat server ({exc}); write the animation to a file with "
            "--record FILE.html instead"
        ) from exc
    try:
        info = draw_runs(viewer, robot, logs, **options)
    except BaseException:
        _stop(viewer)
        raise
    return LiveViewer(viewer=viewer, info=info)


def wait_for_user(out: TextIO | None = None, stdin: TextIO | None = None) -> bool:
    """Block until the user presses Enter or Ctrl-C; return at once if stdin is not a terminal.

    Returns:
        True if it waited, False if stdin is not a terminal (a pipe, CI).
    """
    out = out or sys.stdout
    stdin = stdin or sys.stdin
    if not stdin.isatty():
        print("stdin is not a terminal: not waiting; the viewer stops now", file=out)
        return False
    print("press Enter (or Ctrl-C) to stop the viewer", file=out, flush=True)
    with contextlib.suppress(EOFError, KeyboardInterrupt):
        stdin.readline()
    return True
