"""C3D trials written with ezc3d: events, both sides, gaps, cycles of known shapes, bad files."""

from __future__ import annotations

import numpy as np
import pytest
from lab_data import expected_mean, trial, two_sides

pytest.importorskip("ezc3d")

from exopin.errors import MissingExtra, TrajectoryError  # noqa: E402
from exopin.reference import load_reference  # noqa: E402
from exopin.reference.c3d import read_c3d, write_c3d  # noqa: E402
from exopin.reference.cycles import MAX_GAP_S, average_cycles  # noqa: E402
from exopin.reference.lab import lab_average  # noqa: E402
from exopin.reference.recording import Event  # noqa: E402

DURATIONS = [1.05, 1.12, 1.08, 1.15, 1.10]
AMPLITUDES = [2.0, -1.0, 3.0, 0.5, 1.5]
JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")

#: A short IMP-ASMC run into ./o, without figures.
_RUN = "--controller imp-asmc --duration 1.5 --no-plots --workers 1 --out o"


def _write(path, durations=DURATIONS, amplitudes=AMPLITUDES, **kwargs):
    angles, events, strikes = two_sides(durations, amplitudes, **kwargs)
    write_c3d(path, angles, 200.0, events)
    return strikes


def _close(avg, expected, tol):
    for name, values in expected.items():
        got = avg.mean[:, avg.columns.index(name)]
        assert np.max(np.abs(got - values)) < tol, (name, np.max(np.abs(got - values)))


def test_right_cycles_at_the_foot_strikes_average_to_the_known_mean(tmp_path):
    _write(tmp_path / "trial.c3d")
    avg = lab_average(tmp_path / "trial.c3d", "right")
    assert len(avg.origins) == len(DURATIONS)
    assert [o[3] for o in avg.origins] == ["events"] * len(DURATIONS)
    np.testing.assert_allclose([o[2] for o in avg.origins], DURATIONS, atol=1e-6)
    _close(avg, expected_mean(AMPLITUDES), 0.02)
    # the between-cycle SD is the SD of the bumps: sd(a) · bump(p) at the hip (bump(0.5) = 1)
    hip = avg.columns.index("hip_flexion")
    assert avg.sd[50, hip] == pytest.approx(np.std(AMPLITUDES, ddof=1), rel=1e-2)
    assert avg.sd[0, hip] < 0.01


def test_the_left_side_reads_the_left_angles_and_events(tmp_path):
    _write(tmp_path / "trial.c3d")
    avg = lab_average(tmp_path / "trial.c3d", "left")
    assert len(avg.origins) == len(DURATIONS) - 1
    _close(avg, expected_mean(2.0 * np.array(AMPLITUDES[:-1])), 0.03)


def test_the_reference_the_loop_uses_is_the_mean_cycle(tmp_path):
    from exopin.io.config import load_config
    from exopin.scenario import build_robot, build_world

    _write(tmp_path / "trial.c3d")
    config = load_config(
        None,
        overrides={"scenario.trajectory": str(tmp_path / "trial.c3d"), "scenario.duration": 2.2},
    )
    world = build_world(config, build_robot(config))
    mean = expected_mean(AMPLITUDES)
    period = float(config["scenario"]["period"])
    k = np.round(np.arange(101) / 100.0 * period / world.dt).astype(int)[:-1]
    for j, name in enumerate(JOINTS):
        np.testing.assert_allclose(np.degrees(world.q_d[k, j]), mean[name][:-1], atol=0.03)


def test_a_nexus_style_file_cropped_with_subject_prefixes_and_minutes(tmp_path):
    """Labels 'Subject:RHipAngles', a trial starting at capture frame 12000 (60 s, so TIMES has a
    minutes row of 1), the EVENT group Nexus writes (USED, SUBJECTS, ICON_IDS...)."""
    angles, events, strikes = two_sides(DURATIONS, AMPLITUDES, subject="Subject:")
    first = 12000
    shifted = [Event(e.context, e.label, e.time + first / 200.0) for e in events]
    write_c3d(tmp_path / "nexus.c3d", angles, 200.0, shifted, first_frame=first)
    rec = read_c3d(tmp_path / "nexus.c3d")
    assert rec.first_frame == first and rec.find("RHipAngles") == "Subject:RHipAngles"
    np.testing.assert_allclose(rec.strikes("right"), strikes + 60.0, atol=1e-4)
    avg = average_cycles([rec], "right")
    _close(avg, expected_mean(AMPLITUDES), 0.02)


def test_radians_are_converted(tmp_path):
    angles, events, _ = two_sides(DURATIONS, AMPLITUDES)
    write_c3d(
        tmp_path / "rad.c3d",
        {k: np.radians(v) for k, v in angles.items()},
        200.0,
        events,
        units="rad",
    )
    _close(lab_average(tmp_path / "rad.c3d"), expected_mean(AMPLITUDES), 0.02)


def test_a_short_gap_is_filled_and_reported_a_long_one_refused(tmp_path):
    angles, events, _ = two_sides(DURATIONS, AMPLITUDES)
    angles["RKneeAngles"][700:706] = np.nan  # 30 ms
    write_c3d(tmp_path / "gap.c3d", angles, 200.0, events)
    avg = lab_average(tmp_path / "gap.c3d")
    assert any("filled a gap of 6 frame(s)" in n and "knee_flexion" in n for n in avg.notes)
    _close(avg, expected_mean(AMPLITUDES), 0.05)
    angles["RKneeAngles"][700 : 700 + int(MAX_GAP_S * 200) + 5] = np.nan
    write_c3d(tmp_path / "long.c3d", angles, 200.0, events)
    with pytest.raises(TrajectoryError, match=r"long\.c3d: knee_flexion has a gap of 25 frames"):
        lab_average(tmp_path / "long.c3d")


def test_without_events_the_cycles_are_found_from_the_kinematics(tmp_path):
    angles, _, strikes = two_sides([1.1] * 6, [0.0] * 6)
    write_c3d(tmp_path / "noevents.c3d", angles, 200.0)
    avg = lab_average(tmp_path / "noevents.c3d")
    assert {o[3] for o in avg.origins} == {"detected"}
    assert len(avg.origins) >= 5
    np.testing.assert_allclose([o[2] for o in avg.origins], 1.1, atol=0.011)
    # the detected strikes are one phase of the true cycle: the mean is the base shape shifted
    shift = (avg.origins[0][1] - strikes[0]) / 1.1 % 1.0
    assert 0.0 < shift < 0.2  # after the hip-flexion maximum, at the knee's full extension
    p = (np.arange(101) / 100.0 + shift) % 1.0
    knee = expected_mean([0.0])["knee_flexion"]
    np.testing.assert_allclose(
        avg.mean[:, avg.columns.index("knee_flexion")],
        np.interp(p, np.arange(101) / 100, knee),
        atol=0.1,
    )


def test_an_outlier_cycle_is_reported(tmp_path):
    _write(tmp_path / "odd.c3d", amplitudes=[1.0, 1.2, 25.0, 0.8, 1.1])
    avg = lab_average(tmp_path / "odd.c3d")
    assert avg.outliers == (2,)
    assert any("outlier" in line and "kept in the mean" in line for line in avg.summary())


def test_several_trials_pool_their_cycles(tmp_path):
    _write(tmp_path / "a.c3d")
    _write(tmp_path / "b.c3d", durations=[1.0, 1.2], amplitudes=[10.0, -4.0])
    avg = lab_average(f"{tmp_path / 'a.c3d'}+{tmp_path / 'b.c3d'}")
    assert len(avg.origins) == len(DURATIONS) + 2
    _close(avg, expected_mean(AMPLITUDES + [10.0, -4.0]), 0.03)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        ("label", r"bad\.c3d: no angles with the label 'RHipAngles' \(right hip\)"),
        ("few", r"bad\.c3d: no right Foot Strike events and too few cycles to detect"),
        ("short", r"bad\.c3d: the right cycle from .* lasts 0\.100 s"),
        ("gap", r"bad\.c3d: hip_flexion has a gap of"),
        ("one", r"bad\.c3d: one right Foot Strike event only"),
        ("garbage", r"cannot read the C3D file"),
    ],
)
def test_each_bad_file_gives_its_error(tmp_path, make, message):
    path = tmp_path / "bad.c3d"
    angles, events, strikes = two_sides(DURATIONS, AMPLITUDES)
    if make == "label":
        angles = {k.replace("RHip", "RThigh"): v for k, v in angles.items()}
    elif make == "few":
        angles, _ = trial([1.1], [0.0])
        angles = {f"R{k}Angles": v for k, v in angles.items()}
        events = []
    elif make == "short":
        events = events + [Event("Right", "Foot Strike", float(strikes[1] + 0.1))]
    elif make == "gap":
        angles["RHipAngles"][300:400] = np.nan
    elif make == "one":
        events = [Event("Right", "Foot Strike", float(strikes[0]))]
    if make == "garbage":
        path.write_bytes(b"not a c3d file at all" * 10)
    else:
        write_c3d(path, angles, 200.0, events)
    with pytest.raises(TrajectoryError, match=message):
        load_reference(path, JOINTS)


def test_without_ezc3d_a_c3d_file_asks_for_the_lab_extra(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_ezc3d(name, *args, **kwargs):
        if name == "ezc3d":
            raise ImportError("No module named 'ezc3d'")
        return real(name, *args, **kwargs)

    (tmp_path / "t.c3d").write_bytes(b"x")
    monkeypatch.setattr(builtins, "__import__", no_ezc3d)
    with pytest.raises(MissingExtra, match=r"needs the lab extra: pip install 'exopin\[lab\]'"):
        read_c3d(tmp_path / "t.c3d")


def test_simulate_runs_on_a_trial_and_a_bad_file_is_one_error_line(tmp_path, monkeypatch, capsys):
    from exopin.cli.main import main

    monkeypatch.chdir(tmp_path)
    _write(tmp_path / "trial.c3d")
    status = main(f"simulate --trajectory trial.c3d --side right {_RUN}".split())
    out, err = capsys.readouterr()
    assert status == 0, err
    assert "5 right cycles" in out and (tmp_path / "o" / "metrics.json").is_file()
    angles, events, _ = two_sides(DURATIONS, AMPLITUDES)
    angles["RKneeAngles"][300:400] = np.nan
    write_c3d(tmp_path / "bad.c3d", angles, 200.0, events)
    status = main(["simulate", "--trajectory", "bad.c3d", "--workers", "1", "--out", "p"])
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and not (tmp_path / "p").exists()
    assert err.count("\n") == 1 and err.startswith("error: ") and "bad.c3d" in err


def test_a_failed_write_leaves_the_previous_trial_and_no_partial_file(tmp_path, monkeypatch):
    import ezc3d

    path = tmp_path / "trial.c3d"
    _write(path)
    before = path.read_bytes()

    def half_written(self, name):
        with open(name, "wb") as f:
            f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(ezc3d.c3d, "write", half_written)
    with pytest.raises(OSError, match="disk full"):
        _write(path, amplitudes=[a + 1.0 for a in AMPLITUDES])
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.c3d"]
