"""The live viewer: Meshcat's server, the runs drawn into it, and a wait for the user.

:func:`serve` starts Meshcat's own server (a subprocess listening on 127.0.0.1, ports from
7000/6000 up), draws the runs and sets their animation, which plays when a browser opens the URL
and can then be scrubbed and replayed in "Open Controls › Animations". Nothing opens a browser:
on a machine without one the URL is still printed and the server still serves it (for example
through an SSH tunnel: :func:`ssh_forward`). ``exopin simulate --viz`` calls this and then
:func:`wait_for_user`, which keeps serving until Enter at a terminal, until Ctrl-C or SIGTERM
otherwise, or for ``--viz-hold`` seconds; ``--record`` never starts a server (and the tests start
one only to fetch its page and stop it).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import sys
import time
import urllib.parse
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


def ssh_forward(url: str) -> str:
    """The SSH port forward that shows ``url`` (served on a remote machine) in a local browser.

    >>> ssh_forward("http://127.0.0.1:7001/static/")
    'ssh -L 7001:localhost:7001 user@host'
    """
    port = urllib.parse.urlsplit(url).port or 80
    return f"ssh -L {port}:localhost:{port} user@host"


#: Why :func:`wait_for_user` returned.
HELD, ENTER, INTERRUPTED = "held", "enter", "interrupted"


def wait_for_user(
    out: TextIO | None = None, stdin: TextIO | None = None, hold: float | None = None
) -> str:
    """Keep the viewer serving: ``hold`` seconds, or until the user stops it.

    With ``hold`` (seconds, 0 = stop at once), sleep that long; Ctrl-C or SIGTERM stop it
    sooner. Without, at a terminal wait for Enter (or Ctrl-C); when stdin is not a terminal (a
    background job, an IDE's console, CI) serve until Ctrl-C or SIGTERM (``kill PID``).

    Args:
        out: where the instruction line is printed (default: stdout).
        stdin: the input watched for Enter (default: ``sys.stdin``).
        hold: seconds to serve (None: until the user stops it).

    Returns:
        Why it returned: :data:`HELD` (``hold`` elapsed), :data:`ENTER` (Enter, or the end of a
        terminal's input), :data:`INTERRUPTED` (Ctrl-C, SIGTERM).

    Raises:
        ExopinError: ``hold`` is negative or not finite.
    """
    out = out or sys.stdout
    stdin = stdin or sys.stdin
    if hold is not None and not (math.isfinite(hold) and hold >= 0.0):
        raise ExopinError(f"--viz-hold must be >= 0 seconds, got {hold}")
    try:
        if hold is not None:
            if hold > 0.0:
                print(f"serving for {hold:g} s (Ctrl-C stops it sooner)", file=out, flush=True)
                _sleep(hold)
            return HELD
        if _is_terminal(stdin):
            print("press Enter (or Ctrl-C) to stop the viewer", file=out, flush=True)
            stdin.readline()
            return ENTER
        print(
            "stdin is not a terminal: serving until Ctrl-C or SIGTERM (kill "
            f"{os.getpid()}), or give --viz-hold SECONDS",
            file=out,
            flush=True,
        )
        _sleep(math.inf)
    except (KeyboardInterrupt, EOFError):  # Terminated (SIGTERM) is a KeyboardInterrupt too
        return INTERRUPTED


def _sleep(seconds: float, tick: float = 0.2) -> None:
    """Sleep ``seconds`` (inf: for ever) in short ticks.

    A signal that another thread receives (meshcat's zmq threads may take a SIGTERM sent to the
    process) does not interrupt the main thread's sleep; Python runs its handler (which raises
    KeyboardInterrupt or Terminated here) when the main thread next wakes, within a tick.
    """
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0.0:
        time.sleep(min(tick, left))


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False
