"""Runs drawn as one Meshcat animation: the leg at θ, a translucent leg at θ_d, |τ_e| at the joints.

Pinocchio's ``MeshcatVisualizer`` draws every leg from the URDF's visual geometry; a frame of the
animation is recorded by pointing a visualiser at ``meshcat.animation.Animation.at_frame`` and
calling its ``display(q)``. The scene, in Meshcat's world frame (z up, x anterior)::

    exopin                        the stage: moves the centre of the drawing to the origin
    exopin/<run>                  one group per run, side by side along x, left to right
        theta/visuals/...         the exoskeleton at the logged θ, in the URDF's colours
        theta_d/visuals/...       the therapist's θ_d, translucent green (moving links only)
        theta_r/visuals/...       the compliant reference θ_r of IMP-* runs, translucent violet
                                  (hidden unless ``reference="shown"``; tick it in the controls)
        tau_e/<joint>             a sphere per joint in front of the leg (exopin.viz.markers)
        label                     the run's name
    exopin/legend                 what each colour means, with the peak |τ_e| [N·m]

The pelvis stands at hip height above Meshcat's ground grid (the grid is moved to the lowest
point of the leg at the neutral pose) and the camera looks from the side of the moving leg
(exopin.viz.layout); the τ_e spheres and all text stand between the leg and the camera.
Frames are taken from the 1 kHz log at ``rate_hz`` (50 Hz by default) and play at ``speed`` ×
real time; the first frame is also the still scene shown before the animation plays.
The legs are drawn with the nominal URDF's kinematics: the perturbed link lengths of the true
plant are not shown, its joint angles are. A robot's passive joints (springs) are drawn at their
logged angles on the θ leg and at rest on the θ_d and θ_r ghosts (the reference does not name them).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from exopin.errors import ConfigError, ExopinError, RobotError
from exopin.model.robot import Robot
from exopin.simulation.log import RunLog
from exopin.viz.frames import RigidFrame, check_playback, frame_indices, prune_static_clips
from exopin.viz.geometry import drawable_geometry, local_boxes, placed_corners
from exopin.viz.layout import lay_out, legend_lines
from exopin.viz.markers import (
    MARKER_RADIUS,
    add_markers,
    max_radius,
    set_marker,
    stack_offsets,
    torque_scale,
)
from exopin.viz.recorder import import_meshcat

DEFAULT_RATE_HZ = 50.0  # [Hz] animation frames per simulated second
DESIRED_RGBA = (0.10, 0.75, 0.30, 0.35)  # θ_d: translucent green
REFERENCE_RGBA = (0.55, 0.30, 0.85, 0.35)  # θ_r: translucent violet
REFERENCE_CHOICES = ("off", "hidden", "shown")


@dataclass(frozen=True, eq=False)
class SceneInfo:
    """What :func:`draw_runs` drew.

    Attributes:
        runs: the run names (Meshcat node names), left to right.
        frame_index: for each run, the log rows shown as animation frames 0, 1, 2, ...
        fps: keyframes per second of playback (``rate_hz`` × ``speed``).
        peak_tau_e: the |τ_e| [N·m] drawn full red (the largest of all runs).
        stage_offset: the world translation of the first run's robot root [m].
        ground_z: the world height of the ground grid [m].
        camera_position: the camera's world position [m].
        spacing: the distance between neighbouring runs along x [m].
        marker_y: the y [m], in the robot's frame, of the plane of the τ_e spheres and text.
        side: the camera's side of y (−1: from the right, anterior to the screen's right; +1).
    """

    runs: tuple[str, ...]
    frame_index: dict[str, np.ndarray]
    fps: float
    peak_tau_e: float
    stage_offset: np.ndarray
    ground_z: float
    camera_position: np.ndarray
    spacing: float
    marker_y: float
    side: int


def draw_runs(
    viewer,
    robot: Robot,
    logs: Mapping[str, RunLog] | RunLog,
    *,
    rate_hz: float = DEFAULT_RATE_HZ,
    speed: float = 1.0,
    reference: str = "hidden",
    repetitions: int = 1,
) -> SceneInfo:
    """Draw runs into a ``meshcat.Visualizer`` (live or a recorder) and set their animation.

    Args:
        viewer: the ``meshcat.Visualizer`` to draw into.
        robot: the robot the runs were simulated with (its nominal model draws the legs).
        logs: the runs by name (drawn side by side, left to right), or one log.
        rate_hz: animation frames per simulated second [Hz].
        speed: playback speed, 1 = real time.
        reference: the compliant reference θ_r of impedance runs: "off", "hidden" (in the scene,
            to be ticked on in Meshcat's controls) or "shown".
        repetitions: how many times the animation plays when the page opens.

    Raises:
        RobotError: a log of other joints than the robot's; a mesh or visual that cannot be drawn.
        ConfigError: a rate, speed or reference choice that is not valid.
    """
    import_meshcat()
    import meshcat.transformations as tf
    from meshcat.animation import Animation

    runs = _check_runs(robot, logs)
    check_playback(rate_hz, speed)
    if reference not in REFERENCE_CHOICES:
        raise ConfigError(f"reference={reference!r}; choose one of {', '.join(REFERENCE_CHOICES)}")
    model = robot.plant  # the actuated and the passive joints
    joint_ids = [model.getJointId(name) for name in robot.joint_names]  # the actuated ones
    visual = drawable_geometry(robot)
    moving = _moving_part(visual)
    rest = configurations(robot, np.zeros((1, robot.n)))[0]  # passive joints at rest
    ground, side, front, origins = _neutral_pose(model, visual, moving, joint_ids, rest)
    stack = stack_offsets(origins)
    marker_y = front + side * (max_radius() + 0.01)
    peak = max(float(np.max(np.abs(log.tau_e))) for log in runs.values())
    anim = Animation(default_framerate=rate_hz * speed)
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    indices: dict[str, np.ndarray] = {}
    with_reference = False
    for name, log in runs.items():
        base = f"exopin/{name}"
        theta = configurations(robot, log.q, log.extra.get("q_passive"))
        legs = [
            _Leg(viewer, model, visual, f"{base}/theta", None, theta),
            _Leg(
                viewer,
                model,
                moving,
                f"{base}/theta_d",
                DESIRED_RGBA,
                configurations(robot, log.q_d),
            ),
        ]
        if reference != "off" and not np.allclose(log.q_r, log.q_d):
            theta_r = configurations(robot, log.q_r)
            legs.append(_Leg(viewer, model, moving, f"{base}/theta_r", REFERENCE_RGBA, theta_r))
            if reference == "hidden":
                viewer[f"{base}/theta_r"].set_property("visible", False)
            with_reference = True
        markers = add_markers(viewer, f"{base}/tau_e", robot.joint_names, side)
        rows = indices[name] = frame_indices(log.t, rate_hz)
        u = np.abs(log.tau_e[rows]) / peak if peak > 0.0 else np.zeros((rows.size, robot.n))
        for f in [*range(rows.size), None]:  # None: the still scene, at the first frame
            target = viewer if f is None else RigidFrame(anim.at_frame(viewer, f))
            f_row = 0 if f is None else f
            for leg in legs:
                corners = leg.show(target, rows[f_row])
                lo, hi = np.minimum(lo, corners.min(0)), np.maximum(hi, corners.max(0))
            for j, path in enumerate(markers):
                p = np.array(legs[0].viz.data.oMi[joint_ids[j]].translation)
                centre = np.array([p[0], marker_y, p[2] + stack[j]])
                target[path].set_transform(tf.translation_matrix(centre))
                set_marker(target[f"{path}/sphere"], u[f_row, j], animated=f is not None)
                r = MARKER_RADIUS * torque_scale(u[f_row, j])
                lo, hi = np.minimum(lo, centre - r), np.maximum(hi, centre + r)
    prune_static_clips(anim)
    lines = legend_lines(peak, with_reference, reference == "shown")
    framing = lay_out(viewer, list(runs), lo, hi, ground, marker_y, lines, side)
    viewer.set_animation(anim, play=True, repetitions=repetitions)
    return SceneInfo(
        runs=tuple(runs),
        frame_index=indices,
        fps=rate_hz * speed,
        peak_tau_e=peak,
        stage_offset=framing.stage_offset,
        ground_z=framing.ground_z,
        camera_position=framing.camera_position,
        spacing=framing.spacing,
        marker_y=marker_y,
        side=side,
    )


def _check_runs(robot: Robot, logs: Mapping[str, RunLog] | RunLog) -> dict[str, RunLog]:
    runs = {logs.controller: logs} if isinstance(logs, RunLog) else dict(logs)
    if not runs:
        raise ExopinError("there is no run to draw; pass at least one RunLog")
    out = {}
    for name, log in runs.items():
        if tuple(log.joint_names) != tuple(robot.joint_names):
            raise RobotError(
                f"the log of {name!r} has joints {list(log.joint_names)} but the robot drawn has "
                f"{list(robot.joint_names)}; draw a run with the robot it was simulated on"
            )
        for signal in ("q", "q_d", "q_r", "tau_e"):
            if not np.all(np.isfinite(getattr(log, signal))):
                raise ExopinError(f"the log of {name!r} has non-finite values in {signal}")
        out[str(name).replace("/", "_")] = log
    return out


def configurations(
    robot: Robot, q_active: np.ndarray, q_passive: np.ndarray | None = None
) -> np.ndarray:
    """Configurations of ``robot.plant`` from the actuated angles, shape (K, nq).

    The passive joints take ``q_passive`` (shape (K, n_passive), as logged by the simulator) or,
    without it, their rest angles.
    """
    if not robot.passive:
        return q_active
    q = np.empty((len(q_active), robot.plant.nq))
    q[:, robot.actuated_index] = q_active
    rest = [p.rest for p in robot.passive.values()]
    q[:, robot.passive_index] = rest if q_passive is None else q_passive
    return q


def _neutral_pose(
    model: pin.Model,
    visual: pin.GeometryModel,
    moving: pin.GeometryModel,
    joint_ids: list[int],
    q0: np.ndarray,
):
    """The layout's anchors, from the drawing at the pose ``q0`` (every actuated angle zero).

    Returns:
        The lowest z of the drawing (the ground), the camera's side of y (−1 or +1: the side to
        which the moving links stand out from the whole drawing, −1 if neither), the drawing's
        extreme y on that side, and the origins of the joints ``joint_ids`` (robot frame, [m]).
    """
    data = model.createData()
    pin.forwardKinematics(model, data, q0)
    centres = []
    for geometry in (visual, moving):
        gdata = geometry.createData()
        pin.updateGeometryPlacements(model, data, geometry, gdata)
        corners = placed_corners(local_boxes(geometry), gdata)
        centres.append(corners.reshape(-1, 8, 3).mean(axis=1)[:, 1].mean())
        if geometry is visual:
            everything = corners
    side = 1 if centres[1] > centres[0] + 1e-6 else -1
    front = float(everything[:, 1].max() if side > 0 else everything[:, 1].min())
    origins = [np.array(data.oMi[j].translation) for j in joint_ids]
    return float(everything[:, 2].min()), side, front, origins


def _moving_part(visual: pin.GeometryModel) -> pin.GeometryModel:
    """The visuals that move with a joint: a ghost leg does not redraw the fixed pelvis."""
    moving = visual.copy()
    fixed = [obj.name for obj in visual.geometryObjects if obj.parentJoint == 0]
    if len(fixed) < visual.ngeoms:
        for name in fixed:
            moving.removeGeometryObject(name)
    return moving


class _Leg:
    """One leg: a Pinocchio visualiser drawing ``visual`` under ``root`` at the angles ``q``."""

    def __init__(self, viewer, model, visual, root: str, rgba, q: np.ndarray):
        from pinocchio.visualize import MeshcatVisualizer

        self.viz = MeshcatVisualizer(model, None, visual)
        self.viz.initViewer(viewer=viewer)
        self.boxes = local_boxes(visual)
        self.q = q
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            color = None if rgba is None else list(rgba)
            self.viz.loadViewerModel(rootNodeName=root, visual_color=color)
        problems = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
        if problems:  # Pinocchio only warns when a visual cannot be drawn
            raise RobotError("Pinocchio's Meshcat visualiser cannot draw the robot: " + problems[0])

    def show(self, target, k: int) -> np.ndarray:
        """Draw log row ``k`` into ``target`` (a viewer or an animation frame); return corners."""
        self.viz.viewer = target
        self.viz.display(self.q[k])
        return placed_corners(self.boxes, self.viz.visual_data)
