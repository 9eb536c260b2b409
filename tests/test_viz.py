"""The Meshcat animation: keyframes against closed-form kinematics, the τ_e markers' mapping, the
layout's geometry, mesh resolution, the self-contained page, the scripts, and a headless browser."""

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from conftest import write_urdf
from scipy import ndimage

from exopin import viz
from exopin.errors import ConfigError, ExopinError, RobotError, RobotFileNotFound
from exopin.model.robot import load_robot
from exopin.simulation.log import RunLog
from exopin.viz import layout, markers

ROOT = Path(__file__).resolve().parents[1]
L_THIGH, L_SHANK = 0.450, 0.375  # [m] paper Table 1, the shipped URDF
HIP_HEIGHT = L_THIGH + L_SHANK + 0.03 + 0.025  # [m] hip above the sole (foot box: z -0.03 ± 0.025)
W = 2 * np.pi / 1.1  # [rad/s] a gait cycle of 1.1 s


def synthetic_log(robot, duration=1.0, dt=1e-3, name="imp-asmc", tau_e=None):
    """A run with known angles: abduction 0, hip and knee sinusoids; θ = θ_d + offsets."""
    t = np.arange(int(round(duration / dt))) * dt
    n = robot.n  # the last n of (abduction, hip flexion, knee flexion)
    q_d = np.stack([0 * t, 0.3 * np.sin(W * t), 0.6 + 0.5 * np.sin(W * t + 1.0)], axis=1)[:, -n:]
    q = q_d + np.array([0.0, 0.08, -0.15])[-n:]
    q_r = q_d + np.array([0.0, 0.02, 0.03])[-n:]
    z = np.zeros_like(q)
    te = z if tau_e is None else tau_e(t)
    return RunLog(
        controller=name,
        joint_names=robot.joint_names,
        period=1.1,
        t=t,
        q=q,
        qd=z,
        q_d=q_d,
        qd_d=z,
        qdd_d=z,
        q_r=q_r,
        qd_r=z,
        q_h=q_d,
        tau=z,
        tau_cmd=z,
        tau_e=te,
        tau_d=z,
        z1=q,
        z2=z,
        z3=z,
        effort_limit=np.full(robot.n, 100.0),
    )


def torque_pattern(t):
    """|τ_e| [N·m]: zero at the hips' start, a 20 N·m peak on a sampled tick at the knee."""
    out = np.zeros((t.size, 3))
    out[:, 0] = 4.0 * np.abs(np.sin(3.0 * t))
    out[:, 1] = 10.0 * (t >= 0.5)
    out[:, 2] = -20.0 * np.abs(np.sin(np.pi * t / 0.6))  # peak at t = 0.3 s, a 50 Hz frame
    return out


def animation_of(html):
    """The page's animation clips by node path, and every other command."""
    commands = viz.page_commands(html)
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}, commands


def track(clip, name):
    (tr,) = [t for t in clip["tracks"] if t["name"] == name]
    return np.array([k["time"] for k in tr["keys"]]), np.array([k["value"] for k in tr["keys"]])


def still_transform(commands, path):
    """The 4×4 still transform of a node (three.js stores it column-major)."""
    (m,) = [c["matrix"] for c in commands if c["type"] == "set_transform" and c["path"] == path]
    return np.array(m, dtype=float).reshape(4, 4).T


def quat_rotate(q, v):
    """Rotate v by the three.js quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))


@pytest.fixture(scope="module")
def drawn(leg):
    log = synthetic_log(leg, duration=1.0, tau_e=torque_pattern)
    html, info = viz.static_html(leg, {"imp-asmc": log}, speed=0.5)
    clips, commands = animation_of(html)
    return log, html, info, clips, commands


def test_frames_are_the_log_rows_at_50_hz():
    t = np.arange(1000) * 1e-3
    rows = viz.frame_indices(t, 50.0)
    np.testing.assert_array_equal(rows, np.arange(50) * 20)
    rows30 = viz.frame_indices(t, 30.0)
    # the nearest 1 ms row: within half a row (measured 0.33 ms at worst)
    assert rows30.size == 30 and np.all(np.abs(t[rows30] - np.arange(30) / 30.0) <= 0.5e-3)
    for bad in (2000.0, 0.0, -5.0, np.nan):
        with pytest.raises(ConfigError):
            viz.frame_indices(t, bad)


def test_keyframes_follow_closed_form_kinematics_of_theta_and_theta_d(drawn):
    log, _, info, clips, _ = drawn
    rows = info.frame_index["imp-asmc"]
    assert info.fps == 25.0  # 50 Hz frames played at half speed
    for leg_name, q in (("theta", log.q), ("theta_d", log.q_d), ("theta_r", log.q_r)):
        clip = clips[f"/meshcat/exopin/imp-asmc/{leg_name}/visuals/shank_0"]
        assert clip["fps"] == 25.0
        times, pos = track(clip, ".position")
        _, quat = track(clip, ".quaternion")
        np.testing.assert_array_equal(times, np.arange(rows.size))
        th2, th3 = q[rows, 1], q[rows, 2]
        knee = L_THIGH * np.stack([np.sin(th2), 0 * th2, -np.cos(th2)], axis=1)
        phi = th2 - th3  # the shank's angle from the vertical, forward positive
        axis = np.stack([np.sin(phi), 0 * phi, -np.cos(phi)], axis=1)
        # The page stores single precision (exopin.viz.recorder): ulp 1.2e-7 at 1 m, so 2e-6 m
        # (and rad below) is ~16 ulp; measured 3e-8 to 4.4e-8. A wrong sign or angle is ≥ 1e-2 off.
        np.testing.assert_allclose(pos, knee + 0.1875 * axis, atol=2e-6)
        down = np.array([quat_rotate(qq, np.array([0.0, 0.0, -1.0])) for qq in quat])
        np.testing.assert_allclose(down, axis, atol=2e-6)


def test_torque_markers_sit_at_the_joints_and_scale_with_tau_e(drawn, leg):
    log, _, info, clips, commands = drawn
    rows = info.frame_index["imp-asmc"]
    base = "/meshcat/exopin/imp-asmc/tau_e"
    assert info.peak_tau_e == pytest.approx(20.0, rel=1e-9)  # the sampled peak: measured exact
    u = np.abs(log.tau_e[rows]) / 20.0
    _, knee_at = track(clips[f"{base}/knee_flexion"], ".position")
    th2 = log.q[rows, 1]
    expected = np.stack(
        [L_THIGH * np.sin(th2), np.full_like(th2, info.marker_y), -L_THIGH * np.cos(th2)]
    )
    np.testing.assert_allclose(knee_at, expected.T, atol=2e-6)  # single precision, see above
    # in front of the leg, towards the camera at -y (measured −0.135 m)
    assert info.marker_y < -0.05
    # the hip's two markers do not move; flexion's is lifted one sphere diameter above abduction's
    abd = still_transform(commands, f"{base}/hip_abduction")[:3, 3]
    flex = still_transform(commands, f"{base}/hip_flexion")[:3, 3]
    assert f"{base}/hip_abduction" not in clips
    # single precision (ulp 1.2e-8 at 0.1 m): measured 2e-9 m off
    np.testing.assert_allclose(flex - abd, [0, 0, 2.1 * markers.max_radius()], atol=1e-6)
    for j, joint in enumerate(leg.joint_names):
        clip = clips[f"{base}/{joint}/sphere"]
        _, scale = track(clip, ".scale")
        # single precision: 1e-6 relative is ~8 ulp; measured 5.6e-8
        np.testing.assert_allclose(scale, np.repeat(viz.torque_scale(u[:, [j]]), 3, 1), rtol=1e-6)
        visible = np.stack(
            [
                track(clips[f"{base}/{joint}/sphere/level{k}"], ".visible")[1]
                if f"{base}/{joint}/sphere/level{k}" in clips
                else np.zeros(rows.size, bool)
                for k in range(markers.COLOR_LEVELS)
            ],
            axis=1,
        )
        np.testing.assert_array_equal(visible.sum(axis=1), 1)  # one colour step at a time
        np.testing.assert_array_equal(visible.argmax(axis=1), viz.color_level(u[:, j]))
    # the knee reaches the peak on a sampled tick: its full-red sphere is shown there
    assert viz.color_level(u[:, 2]).max() == markers.COLOR_LEVELS - 1


def test_color_and_size_map():
    u = np.linspace(0, 1, 11)
    rgb = viz.torque_color(u)
    # the map's end colours exactly (measured exact; default rtol 1e-7)
    np.testing.assert_allclose(rgb[0], [1, 1, 1])
    np.testing.assert_allclose(rgb[-1], [1, 0, 0])
    assert np.all(np.diff(rgb[:, 1]) < 0) and np.all(rgb[:, 0] == 1)
    assert np.all(np.diff(viz.torque_scale(u)) > 0)
    assert viz.torque_scale(0.0) == 1.0 and viz.torque_scale(2.0) == viz.torque_scale(1.0)
    np.testing.assert_array_equal(
        viz.color_level([0.0, 0.09, 0.11, 0.5, 0.91, 1.0, 3.0]), [0, 0, 1, 2, 5, 5, 5]
    )


def test_pelvis_stands_at_hip_height_and_the_camera_frames_the_leg_from_the_side(drawn):
    _, _, info, _, commands = drawn
    stage = still_transform(commands, "/meshcat/exopin")[:3, 3]
    grid = still_transform(commands, "/Grid")[:3, 3]
    # hip 0.88 m above the grid; single precision (ulp 6e-8 at 0.88 m), measured 4.8e-9 m off
    assert stage[2] - grid[2] == pytest.approx(HIP_HEIGHT, abs=1e-6)
    (cam,) = [
        c["value"] for c in commands if c["type"] == "set_property" and c["property"] == "position"
    ]
    camera = np.array([cam[0], -cam[2], cam[1]])  # Meshcat's y-up camera frame to the world's
    # single precision at 2 m (ulp 2.4e-7): measured 5e-8 m off
    np.testing.assert_allclose(camera, info.camera_position, atol=1e-6)
    # on the right of the leg, across y: sagittal (x measured exactly 0; 1e-9 m of slack)
    assert camera[1] < 0 and abs(camera[0]) < 1e-9
    # the leg (grid to pelvis top) subtends between half and all of the vertical field of view
    fov = 2 * np.arctan(np.tan(np.radians(layout.CAMERA_FOV_DEG / 2)) / layout.CAMERA_ZOOM)
    top, bottom = np.array([0, 0, stage[2] + 0.11]), np.array([0, 0, grid[2]])
    rays = [p - camera for p in (top, bottom)]
    angle = np.arccos(rays[0] @ rays[1] / np.linalg.norm(rays[0]) / np.linalg.norm(rays[1]))
    assert 0.5 * fov < angle < fov  # measured 0.63 of the field of view


def test_side_by_side_runs_share_one_scale(leg):
    a = synthetic_log(leg, 0.3, name="imp-asmc", tau_e=lambda t: np.full((t.size, 3), 5.0))
    b = synthetic_log(leg, 0.3, name="asmc", tau_e=lambda t: np.full((t.size, 3), 10.0))
    html, info = viz.static_html(leg, {"imp-asmc": a, "asmc": b}, reference="off")
    _, commands = animation_of(html)
    assert info.runs == ("imp-asmc", "asmc") and info.peak_tau_e == 10.0
    left = still_transform(commands, "/meshcat/exopin/imp-asmc")[:3, 3]
    right = still_transform(commands, "/meshcat/exopin/asmc")[:3, 3]
    # single precision: measured 9.5e-9 relative (default rtol 1e-7, ~1 ulp of float32)
    np.testing.assert_allclose(right - left, [info.spacing, 0, 0])
    # wider than a swinging leg (±0.3 rad of an 0.825 m leg sweeps ~0.5 m); measured 0.88 m
    assert info.spacing > 0.6
    assert not any("theta_r" in c["path"] for c in commands)
    # the same constant |τ_e| is half-red on the left, full red on the right
    shown = {
        c["path"]: c["value"]
        for c in commands
        if c["type"] == "set_property" and c["property"] == "visible" and "level" in c["path"]
    }
    assert shown["/meshcat/exopin/imp-asmc/tau_e/knee_flexion/sphere/level2"] is True
    assert shown["/meshcat/exopin/asmc/tau_e/knee_flexion/sphere/level5"] is True


def test_page_is_self_contained_reproducible_and_written_atomically(tmp_path, leg, drawn):
    log, html, _, _, commands = drawn
    assert re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", html) is None
    assert "<link" not in html and 'fetch("http' not in html
    assert html.count('fetch("data:application/octet-binary;base64,') == len(commands)
    again, _ = viz.static_html(leg, {"imp-asmc": log}, speed=0.5)
    assert again == html  # the same run gives the same page, byte for byte
    out = tmp_path / "gait.html"
    assert viz.record_html(out, leg, synthetic_log(leg, 0.2)) == out
    assert [p.name for p in tmp_path.iterdir()] == ["gait.html"]
    assert viz.page_commands(out.read_text())
    with pytest.raises(ExopinError, match="ending in .html"):
        viz.record_html(tmp_path / "gait.png", leg, synthetic_log(leg, 0.2))
    other = load_robot(ROOT / "urdf" / "exo_leg_3dof.urdf", joints=["hip_flexion", "knee_flexion"])
    with pytest.raises(RobotError, match="has joints"):
        viz.record_html(tmp_path / "bad.html", other, synthetic_log(leg, 0.2))
    assert [p.name for p in tmp_path.iterdir()] == ["gait.html"]  # nothing left by failures


def test_bad_options_are_refused(leg):
    log = synthetic_log(leg, 0.1)
    with pytest.raises(ConfigError):
        viz.static_html(leg, log, speed=0.0)
    with pytest.raises(ConfigError):
        viz.static_html(leg, log, reference="maybe")
    log.q[3, 1] = np.nan
    with pytest.raises(ExopinError, match="non-finite"):
        viz.static_html(leg, log)


TET = """solid t
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0.1 0 0
  vertex 0 0.1 0
 endloop
endfacet
endsolid t
"""
MESH_LINK = """
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <link name="l1">
    <inertial><origin xyz="0 0 -0.2"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><geometry><mesh filename="{mesh}"/></geometry></visual>
  </link>"""


@pytest.mark.parametrize(
    ("mesh", "where"),
    [("meshes/tet.stl", "mypkg/urdf/meshes"), ("package://mypkg/meshes/tet.stl", "mypkg/meshes")],
)
def test_meshes_are_resolved_relative_or_by_package(tmp_path, mesh, where):
    folder = tmp_path / "mypkg" / "urdf"
    folder.mkdir(parents=True)
    (tmp_path / where).mkdir(parents=True, exist_ok=True)
    (tmp_path / where / "tet.stl").write_text(TET)
    robot = load_robot(write_urdf(folder / "r.urdf", MESH_LINK.format(mesh=mesh)))
    (obj,) = viz.drawable_geometry(robot).geometryObjects
    assert Path(obj.meshPath).resolve() == (tmp_path / where / "tet.stl").resolve()
    html, _ = viz.static_html(robot, synthetic_log(robot, 0.1))
    meshes = [
        g
        for c in viz.page_commands(html)
        if c["type"] == "set_object" and "/theta/visuals/" in c["path"]
        for g in c["object"]["geometries"]
    ]
    assert [(g["type"], g["format"]) for g in meshes] == [("_meshfile", "stl")]


def test_a_missing_mesh_is_named_with_the_folders_searched(tmp_path):
    robot = load_robot(write_urdf(tmp_path / "r.urdf", MESH_LINK.format(mesh="meshes/gone.stl")))
    with pytest.raises(RobotFileNotFound) as err:
        viz.drawable_geometry(robot)
    message = str(err.value)
    assert "meshes/gone.stl" in message and str(tmp_path) in message


def test_a_passive_ankle_is_drawn_at_its_logged_angle_and_the_ghosts_at_rest():
    import pinocchio as pin

    from exopin.io.config import load_config
    from exopin.scenario import build_robot

    robot = build_robot(load_config(ROOT / "configs" / "exo_leg_4dof_ankle.toml"))
    assert list(robot.passive) == ["ankle_flexion"]
    log = synthetic_log(robot, duration=0.5)
    ankle = 0.3 * np.sin(W * log.t)[:, None]  # [rad], up to 17 deg of plantar/dorsiflexion
    log.extra["q_passive"] = ankle
    html, info = viz.static_html(robot, {"imp-asmc": log})
    clips, _ = animation_of(html)
    rows = info.frame_index["imp-asmc"]
    model, data = robot.plant, robot.plant.createData()
    (foot,) = [o for o in viz.drawable_geometry(robot).geometryObjects if o.name == "foot_0"]
    ankle_id = model.getJointId("ankle_flexion")
    assert foot.parentJoint == ankle_id  # the foot hangs from the ankle, not from the knee
    for leg_name, q, q_ankle in (("theta", log.q, ankle), ("theta_d", log.q_d, 0 * ankle)):
        _, quat = track(clips[f"/meshcat/exopin/imp-asmc/{leg_name}/visuals/foot_0"], ".quaternion")
        for f, row in enumerate(rows):
            pin.forwardKinematics(model, data, np.concatenate([q[row], q_ankle[row]]))
            rotation = data.oMi[ankle_id].rotation @ foot.placement.rotation
            for axis in np.eye(3):
                # single precision, as above: measured ≤ 4.1e-8
                np.testing.assert_allclose(quat_rotate(quat[f], axis), rotation @ axis, atol=2e-6)
    # Against the foot of a leg whose ankle is locked at rest, the drawn foot is turned by
    # exactly the logged ankle angle.
    _, quat = track(clips["/meshcat/exopin/imp-asmc/theta/visuals/foot_0"], ".quaternion")
    for f, row in enumerate(rows):
        drawn = np.stack([quat_rotate(quat[f], axis) for axis in np.eye(3)], axis=1)
        pin.forwardKinematics(model, data, np.concatenate([log.q[row], [0.0]]))
        locked = data.oMi[ankle_id].rotation @ foot.placement.rotation
        turn = np.arccos(np.clip((np.trace(drawn.T @ locked) - 1.0) / 2.0, -1.0, 1.0))
        # arccos near a small angle amplifies the single-precision rounding: measured 2.8e-7 rad
        # at worst (at a 0.034 rad turn); 1e-5 rad = 6e-4°
        assert turn == pytest.approx(abs(ankle[row, 0]), abs=1e-5)


def test_the_human_model_with_meshes_can_be_drawn():
    robot = load_robot("human", joints=["left_hip_X", "left_hip_Y", "left_knee_Z"], geometry=True)
    html, info = viz.static_html(robot, synthetic_log(robot, 0.1, name="human"))
    clips, commands = animation_of(html)
    assert info.side == 1  # a left leg is seen from its own side, +y
    thigh = "/meshcat/exopin/human/theta/visuals/left_upperleg_0"
    assert thigh in clips and "/meshcat/exopin/human/theta/visuals/middle_thorax_0" not in clips
    # the mesh's URDF scale is in the still transform; the animated quaternion is a pure rotation
    still = still_transform(commands, thigh)
    (obj,) = [o for o in robot.visual_model.geometryObjects if o.name == "left_upperleg_0"]
    # single precision throughout (~1.2e-7 relative): measured 2.5e-8 (scale), 3.6e-8 (unit
    # quaternion) and 2.7e-8 (rotated axes); the bounds leave ≥ 30×
    np.testing.assert_allclose(np.linalg.norm(still[:3, :3], axis=0), obj.meshScale, rtol=1e-5)
    _, quat = track(clips[thigh], ".quaternion")
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-6)
    rotation = still[:3, :3] / np.linalg.norm(still[:3, :3], axis=0)
    for axis in np.eye(3):
        np.testing.assert_allclose(quat_rotate(quat[0], axis), rotation @ axis, atol=1e-5)


def test_importing_viz_starts_and_imports_no_server():
    code = (
        "import sys, exopin.viz\n"
        "bad = [m for m in sys.modules if m.startswith(('meshcat.servers', 'zmq', 'tornado'))]\n"
        "print(bad)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_wait_for_user_reads_enter_only_at_a_terminal_and_holds_as_asked():
    class Stdin:
        def __init__(self, tty):
            self.tty, self.read = tty, False

        def isatty(self):
            return self.tty

        def readline(self):
            self.read = True
            return "\n"

    import io

    from exopin.viz.live import ENTER, HELD, INTERRUPTED

    pipe, tty = Stdin(False), Stdin(True)
    assert viz.wait_for_user(io.StringIO(), tty) == ENTER and tty.read
    said = io.StringIO()
    assert viz.wait_for_user(said, pipe, hold=0) == HELD and not pipe.read and not said.getvalue()
    tty.read = False
    start = time.perf_counter()
    assert viz.wait_for_user(said, tty, hold=0.2) == HELD and not tty.read  # no Enter asked
    assert 0.2 <= time.perf_counter() - start < 5.0 and "serving for 0.2 s" in said.getvalue()
    # Without a terminal and without a hold it serves until Ctrl-C (here from a timer).
    said = io.StringIO()
    # raised in the timer's thread: delivered to it, not to the sleeping main thread (as a
    # SIGTERM sent to the process may be delivered to one of meshcat's threads)
    timer = threading.Timer(0.3, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    try:
        start = time.perf_counter()
        assert viz.wait_for_user(said, pipe) == INTERRUPTED and not pipe.read
    finally:
        timer.cancel()
    assert time.perf_counter() - start >= 0.25
    assert "serving until Ctrl-C or SIGTERM" in said.getvalue()
    with pytest.raises(ExopinError, match="--viz-hold must be >= 0"):
        viz.wait_for_user(io.StringIO(), pipe, hold=-1.0)


def test_the_ssh_forward_names_the_port_of_the_url():
    from exopin.viz.live import ssh_forward

    assert ssh_forward("http://127.0.0.1:7003/static/") == "ssh -L 7003:localhost:7003 user@host"


def test_live_server_serves_the_page_and_stops(leg):
    live = viz.serve(leg, synthetic_log(leg, 0.2))
    try:
        assert live.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(live.url, timeout=10) as page:
            assert page.status == 200 and b"MeshCat" in page.read()
    finally:
        live.close()
    assert live.viewer.window.server_proc.poll() is not None


def run_script(*args, cwd, stdin=subprocess.DEVNULL):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "simulate.py"), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        stdin=stdin,
        timeout=300,
    )


def test_simulate_record_and_viz(tmp_path):
    common = ["--controller", "imp-asmc", "--duration", "0.4", "--no-plots", "--out", "out"]
    # stdin is not a terminal: without --viz-hold the viewer would serve until Ctrl-C
    viz_args = ["--record", "gait.html", "--viz", "--viz-speed", "0.5", "--viz-hold", "0"]
    result = run_script(*common, *viz_args, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "wrote gait.html" in result.stdout and "MB" in result.stdout
    assert "Meshcat viewer: http://127.0.0.1:" in result.stdout
    port = re.search(r"Meshcat viewer: http://127\.0\.0\.1:(\d+)/", result.stdout).group(1)
    assert f"ssh -L {port}:localhost:{port} user@host" in result.stdout  # the real port
    clips, _ = animation_of((tmp_path / "gait.html").read_text())
    assert all(clip["fps"] == 25.0 for clip in clips.values())
    assert "/meshcat/exopin/imp-asmc/theta_d/visuals/shank_0" in clips


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--record", "gait.png"], "must be a file name ending in .html"),
        (["--viz", "--viz-speed", "-1"], "--viz-speed must be positive, got -1"),
    ],
)
def test_simulate_refuses_bad_viz_options_before_running(tmp_path, args, message):
    result = run_script("--out", "out", *args, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith("error: ")
    assert message in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists() and not list(tmp_path.iterdir())


# --- the browser ----------------------------------------------------------------------------

CHROMIUM = shutil.which("chromium")


def screenshot(page: Path, png: Path, timeout_ms: int = 8000) -> np.ndarray:
    """Render a page in headless Chromium (SwiftShader WebGL); return the RGB pixels.

    Chromium takes the screenshot once the page has loaded, or after ``timeout_ms`` at the
    latest. ``--virtual-time-budget`` is not used: with Meshcat's endless animation loop it
    stalled headless Chromium in about one start of five here (and twice in a row in CI).
    """
    from PIL import Image

    for attempt in range(3):
        profile = png.parent / f"profile-{png.stem}-{attempt}"
        log = png.parent / f"chromium-{png.stem}-{attempt}.log"
        cmd = [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-quic",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--no-first-run",
            f"--user-data-dir={profile}",
            "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader",
            "--window-size=800,600",
            f"--timeout={timeout_ms}",
            f"--screenshot={png}",
            page.resolve().as_uri(),
        ]
        with log.open("wb") as err:
            proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=err,
                start_new_session=True,
            )
            try:
                proc.wait(timeout=timeout_ms / 1000 + 30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        if png.exists():
            return np.asarray(Image.open(png).convert("RGB")).astype(int)
    tail = log.read_text(errors="replace").splitlines()[-5:]
    pytest.fail(f"headless Chromium wrote no screenshot of {page}; its last words: {tail}")


def orange(img):
    """Pixels of the shank's and foot's orange (URDF rgba 0.90 0.55 0.20), shaded."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 150) & (g > 0.45 * r) & (g < 0.8 * r) & (b < 0.45 * r)


@pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (apt install chromium)"
)
def test_headless_chromium_renders_the_leg_large_from_the_side(tmp_path, leg):
    from exopin.io.config import load_config
    from exopin.simulation.comparison import run_comparison

    config = load_config(None, {"scenario.duration": 1.0})
    logs = run_comparison(config, ["imp-asmc"], workers=1).logs
    scene = viz.record_html(tmp_path / "gait.html", leg, logs)
    empty = tmp_path / "empty.html"
    empty.write_text(viz.SceneRecorder().get_scene())
    shot = screenshot(scene, tmp_path / "gait.png")
    blank = screenshot(empty, tmp_path / "empty.png")
    assert shot.shape == blank.shape == (600, 800, 3)
    # a channel changed by more than 40 of 255: not antialiasing or compression noise
    changed = np.abs(shot - blank).max(axis=2) > 40
    # measured 12 % of the pixels changed (two screenshots); 5 % leaves 2.4×
    assert changed.mean() > 0.05, (
        f"only {changed.mean():.1%} of the pixels differ from an empty scene"
    )
    # The animation plays in real time, so the pose caught varies, and the therapist's ghost
    # may hide most of the shank: only ask that the URDF's orange is drawn at all.
    # measured 0 in the empty scene and 0.32 % to 0.41 % of the pixels (1500 to 2000 px) in the
    # gait scene; 0.05 % is 240 px, 6× below
    assert orange(blank).mean() < 1e-4 and orange(shot).mean() > 0.0005
    # The drawing (pelvis, leg, ghosts, joint spheres) is one blob once thin lines and text
    # are opened away. Seen from the side it stands 380-400 px of 600 here; with Meshcat's
    # default camera, from the front and far, 170 px.
    # The page's fixed overlays, the legend (rows 30-77 here) and the controller's title (rows
    # 90-116), sit above row 120; the legend's box can outweigh a piece of the leg when the pose
    # splits the drawing at a joint, so the drawing is the union of the blobs of at least
    # 2000 px (the smallest leg piece seen: 6354 px) below the overlays.
    solid = ndimage.binary_opening(changed, structure=np.ones((7, 7)))
    blobs, _ = ndimage.label(solid)
    sizes = np.bincount(blobs.ravel())
    spans = [
        rows
        for k, (rows, _) in enumerate(ndimage.find_objects(blobs), 1)
        if sizes[k] >= 2000 and rows.start >= 120
    ]
    assert spans, "no drawing below the page's overlays"
    top, bottom = min(r.start for r in spans), max(r.stop for r in spans)
    # measured 391-398 px: above 300 px tells a side view from the far front view (170 px)
    assert bottom - top > 0.5 * shot.shape[0], f"drawing rows {top}-{bottom} of 600"
