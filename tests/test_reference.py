"""Tests of exopin.reference: data against the source, interpolant maths, readers, errors."""

from __future__ import annotations

from importlib.resources import as_file, files
from pathlib import Path

import numpy as np
import pytest

from exopin.errors import TrajectoryError
from exopin.reference import (
    AUTO_RULES,
    SCHWARTZ_SPEEDS,
    GaitTrajectory,
    JointMap,
    crouch_table,
    load_reference,
    opensim_table,
    read_csv,
    read_mot,
    schwartz_sd,
    schwartz_table,
)

LEG = ("hip_abduction", "hip_flexion", "knee_flexion")
T = 1.1


def deg(x):
    return np.rad2deg(x)


def peak(table, column, kind=np.argmax):
    values = table.column(column)
    i = kind(values)
    return values[i], table.percent[i]


# --- the shipped data against the source's published values (upstream SOURCE note) -----------


def test_shipped_schwartz_free_peaks_and_timing():
    free = schwartz_table("Free")
    assert np.array_equal(free.percent, np.arange(0, 101, 2))
    for column, kind, value, at in [
        ("HipAngles.X", np.argmax, 36.7, 90),
        ("HipAngles.X", np.argmin, -5.8, 52),
        ("KneeAngles.X", np.argmax, 59.1, 72),
        ("KneeAngles.X", np.argmin, 4.0, 98),
        ("HipAngles.Y", np.argmax, 5.2, 18),
        ("HipAngles.Y", np.argmin, -7.1, 66),
        ("AnkleAngles.X", np.argmax, 11.8, 46),
        ("AnkleAngles.X", np.argmin, -19.8, 64),
    ]:
        got, got_at = peak(free, column, kind)
        # published to 0.1°: half a unit of the last digit (measured ≤ 0.046° off)
        assert got == pytest.approx(value, abs=0.05), column
        assert got_at == at, column
    assert free.column("HipAngles.X")[0] == pytest.approx(35.8, abs=0.05)
    assert free.column("KneeAngles.X")[0] == pytest.approx(5.6, abs=0.05)


def test_shipped_schwartz_speed_trend_and_sd():
    knee = [schwartz_table(s).column("KneeAngles.X").max() for s in SCHWARTZ_SPEEDS]
    hip = [schwartz_table(s).column("HipAngles.X").max() for s in SCHWARTZ_SPEEDS]
    # published to 0.1°: half a unit of the last digit (measured ≤ 0.032°)
    np.testing.assert_allclose(knee, [44.7, 55.2, 59.1, 61.0, 61.9], atol=0.05)
    # the upstream note rounds the VeryFast hip peak (45.048) to 45.1: 0.052° off, so 0.06
    np.testing.assert_allclose(hip, [32.0, 34.3, 36.7, 39.9, 45.1], atol=0.06)
    for speed in SCHWARTZ_SPEEDS:
        sd = schwartz_sd(speed)
        assert np.all(sd.degrees > 0.0)  # mean ± SD bounds are ordered in the source
    # "SD is about 5" (measured 6.07°); a column of ranges or variances would be far outside
    assert 3.0 < schwartz_sd("Free").column("HipAngles.X").mean() < 7.0


def test_robot_columns_are_the_clinical_transforms_of_the_source():
    free = schwartz_table("free")  # speed names are case-insensitive
    np.testing.assert_array_equal(free.column("hip_abduction"), -free.column("HipAngles.Y"))
    np.testing.assert_array_equal(
        free.column("hip_flexion"), free.column("HipAngles.X") - free.column("PelvisAngles.X")
    )
    np.testing.assert_array_equal(free.column("knee_flexion"), free.column("KneeAngles.X"))
    np.testing.assert_array_equal(free.column("ankle_flexion"), free.column("AnkleAngles.X"))


# --- the interpolant ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def natural():
    return load_reference("natural", LEG + ("ankle_flexion",), period=T)


@pytest.fixture(scope="module")
def second():
    return load_reference("second", LEG, period=T)


def test_natural_interpolates_the_blended_differenced_table(natural):
    free = schwartz_table("Free")
    table = np.stack(
        [
            -free.column("HipAngles.Y"),
            free.column("HipAngles.X") - free.column("PelvisAngles.X"),
            free.column("KneeAngles.X"),
            free.column("AnkleAngles.X"),
        ],
        axis=1,
    )
    # linear drift removal: phase φ shifted by (½ − φ)(θ_100 − θ_0); both ends become the mean
    phase = free.percent / 100.0
    blended = table - np.outer(phase - 0.5, table[-1] - table[0])
    # atol 1e-12 [deg] here and below: rounding of values ≤ 60° (ulp 7e-15); measured 0
    np.testing.assert_allclose(blended[0], blended[-1], atol=1e-12)
    np.testing.assert_allclose(blended[0], 0.5 * (table[0] + table[-1]), atol=1e-12)
    assert np.abs(blended[0] - table[0]).max() > 0.05  # the blending is visible (measured 0.11°)
    q, _, _ = natural.evaluate(free.percent / 100.0 * T)
    # the spline at its knots, through rad and back: measured 3.2e-14°
    np.testing.assert_allclose(deg(q), blended, atol=1e-9)
    np.testing.assert_array_equal(natural.degrees, table)  # the sample table is kept as given
    np.testing.assert_allclose(natural.knots_degrees, blended, atol=1e-12)


def test_natural_dense_peaks_match_the_source(natural):
    t = np.linspace(0.0, T, 4001)
    q = deg(natural.evaluate(t)[0])
    knee, hip_abd = q[:, 2], q[:, 0]
    # Between the 2 % samples the spline may overshoot the sampled peak (59.1° at 72 %, 7.1° at
    # 66 %) a little, and the peak moves by less than a sample: measured 59.19° at φ = 0.7235
    # and 7.10° at 0.6565. The bands are one sample (0.02) either side and ≤ 0.5° above.
    assert 59.1 <= knee.max() <= 59.6
    assert 0.70 <= natural.phase(t[np.argmax(knee)]) <= 0.74
    assert 7.0 <= hip_abd.max() <= 7.4  # −HipAngles.Y: abduction peak of the swing
    assert 0.64 <= natural.phase(t[np.argmax(hip_abd)]) <= 0.68


def _lipschitz(traj, derivative):
    """Largest slope of one derivative on a fine grid (≥ the slope bound it is used for)."""
    t = np.linspace(0.0, traj.period, 20001)
    values = traj.evaluate(t)[derivative]
    return np.abs(np.diff(values, axis=0)).max() / (t[1] - t[0])


@pytest.mark.parametrize("which", ["natural", "second"])
def test_continuity_across_the_cycle_boundary(which, request):
    traj = request.getfixturevalue(which)
    eps = 1e-9
    bounds = [_lipschitz(traj, k) for k in range(3)]  # slopes of q, qd and qdd
    for boundary in (traj.period, 0.0, -2 * traj.period, 3 * traj.period):
        before = traj.evaluate(boundary - eps)
        after = traj.evaluate(boundary + eps)
        for k in range(3):
            jump = np.abs(after[k] - before[k]).max()
            # Lipschitz: a continuous derivative moves by ≤ 2ε·slope across the boundary; 4ε
            # doubles that and 1e-9 covers the rounding of t ± ε at t = 3T. Measured at most 0.50
            # of this bound; a jump in θ̈ like the natural spline's below is 21 rad/s² ≫ 2e-5.
            assert jump <= 4 * eps * bounds[k] + 1e-9, (boundary, k, jump)


def test_a_non_periodic_spline_fails_the_continuity_check(natural):
    # the check above can fail: a natural-boundary spline through the same knots jumps in θ̈
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(natural.knots_percent / 100, np.deg2rad(natural.knots_degrees))
    jump = np.abs(spline(1.0, 2) - spline(0.0, 2)).max() / T**2
    assert jump > 1.0  # rad/s² (measured 21.8; the check above allows ~2e-5)


@pytest.mark.parametrize("which", ["natural", "second"])
def test_finite_differences_match_the_derivatives(which, request):
    traj = request.getfixturevalue(which)
    rng = np.random.default_rng(20080601)
    t = rng.uniform(-2 * traj.period, 3 * traj.period, size=64)
    h = 1e-6
    q_p, qd_p, _ = traj.evaluate(t + h)
    q_m, qd_m, _ = traj.evaluate(t - h)
    _, qd, qdd = traj.evaluate(t)
    # central differences: O(h² max|θ⃛|) for θ (θ⃛ is bounded), O(h max|θ⃛|) for θ̇ (kinks of θ̈)
    # The extra 1e-8 and 1e-7 cover the rounding of a difference quotient: ε·|θ|/h ≈ 2e-10 and
    # ε·|θ̇|/h ≈ 1e-9. Measured 8.5e-10 rad/s and 2.5e-5 rad/s² (the kink term dominates).
    qddd_bound = _lipschitz(traj, 2)
    np.testing.assert_allclose((q_p - q_m) / (2 * h), qd, atol=h**2 * qddd_bound + 1e-8)
    np.testing.assert_allclose((qd_p - qd_m) / (2 * h), qdd, atol=h * qddd_bound + 1e-7)


def test_period_scaling_of_the_derivatives(natural):
    t = np.linspace(-0.3, 2.5, 57)
    slow = natural.with_period(2.5 * T)
    q, qd, qdd = natural.evaluate(t)
    q2, qd2, qdd2 = slow.evaluate(2.5 * t)
    # rounding of the phase 2.5t / 2.5T: measured 1.3e-15, 1.2e-14 and 7.5e-14 on values up to
    # 1, 2 and 19 (θ̈'s atol larger for its larger values); a wrong power of 2.5 is off by 60 %
    np.testing.assert_allclose(q2, q, atol=1e-12)
    np.testing.assert_allclose(qd2, qd / 2.5, atol=1e-12)
    np.testing.assert_allclose(qdd2, qdd / 2.5**2, atol=1e-10)
    assert slow.period == 2.5 * T and natural.period == T  # a copy, the original unchanged


def test_evaluate_shapes_periodicity_and_phase(natural):
    q, qd, qdd = natural.evaluate(0.37)
    assert q.shape == qd.shape == qdd.shape == (4,)
    t = np.array([-1.0, 0.0, 0.37, 5.0])
    qs, qds, qdds = natural.evaluate(t)
    assert qs.shape == (4, 4)
    np.testing.assert_array_equal(qs[2], q)
    for k in (-3, -1, 1, 4):
        for a, b in zip(natural.evaluate(t + k * T), (qs, qds, qdds), strict=True):
            # t + kT rounds the phase by ~1e-16·|k|: measured ≤ 5.9e-13 on θ̈ values up to 65
            np.testing.assert_allclose(a, b, atol=1e-9)
    # phases of exact products: measured ≤ 2.2e-16 off (approx's default rel 1e-6)
    assert natural.phase(-0.1 * T) == pytest.approx(0.9)
    assert natural.phase(T) == 0.0
    assert natural.phase(2.5 * T) == pytest.approx(0.5)
    np.testing.assert_allclose(natural.phase(np.array([0.0, 0.55, 1.1])), [0.0, 0.5, 0.0])


def test_shifted_and_scaled_copies(natural):
    t = np.linspace(-1.0, 3.0, 81)
    lagged = natural.shifted(0.08)
    for a, b in zip(lagged.evaluate(t), natural.evaluate(t - 0.08), strict=True):
        # the same phase rounded otherwise: measured 2.5e-15, 2.7e-14 and 1.1e-12 on values up
        # to 1, 5 and 109 (the last within atol + the default rtol 1e-7 of 109)
        np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(
        natural.shifted(0.03).shifted(0.05).evaluate(t)[0], lagged.evaluate(t)[0], atol=1e-12
    )
    assert lagged.with_period(2 * T).lag == pytest.approx(0.16)  # the lag keeps its phase
    # the cycle mean: a uniform grid over one period integrates a smooth periodic curve exactly
    # (measured 2.8e-16 rad off; 1e-9 rad is rounding slack)
    grid = np.arange(4000) * T / 4000
    np.testing.assert_allclose(natural.evaluate(grid)[0].mean(axis=0), natural.mean, atol=1e-9)
    gains = [1.0, 0.8, 0.5, 1.0]
    small = natural.scaled(gains)
    q, qd, qdd = natural.evaluate(t)
    qs, qds, qdds = small.evaluate(t)
    # one product per value: measured ≤ 5.6e-17 (atol 1e-12 here and below; values ≤ 121)
    np.testing.assert_allclose(qs - natural.mean, np.array(gains) * (q - natural.mean), atol=1e-12)
    np.testing.assert_allclose(qds, np.array(gains) * qd, atol=1e-12)
    np.testing.assert_allclose(qdds, np.array(gains) * qdd, atol=1e-12)
    np.testing.assert_allclose(small.evaluate(grid)[0].mean(axis=0), natural.mean, atol=1e-9)
    by_name = natural.scaled({"hip_flexion": 0.8, "knee_flexion": 0.5})
    np.testing.assert_allclose(by_name.evaluate(t)[0], qs, atol=1e-12)  # same gains: identical
    knee_range = np.ptp(small.evaluate(grid)[0][:, 2]) / np.ptp(natural.evaluate(grid)[0][:, 2])
    assert knee_range == pytest.approx(0.5)  # measured 2.2e-16 off (default rel 1e-6)


# --- the crouch reference and the OpenSim files ----------------------------------------------


def test_crouch_file_rows_are_counted_not_taken_from_the_header():
    text = files("exopin.data.gait").joinpath("opensim", "crouch2.mot").read_text()
    assert "nRows=120" in text
    raw = opensim_table("crouch2")
    assert raw.degrees.shape[0] == 101
    # rounding of the file's printed values: measured 7.1e-15 and 1.4e-14 off; 1e-9 is far
    # below a row's spacing (1 %) and a non-midpoint row's deviation
    np.testing.assert_allclose(raw.percent, np.arange(101.0), atol=1e-9)
    # the odd rows are linear midpoints (why `second` interpolates the even rows only)
    np.testing.assert_allclose(
        raw.degrees[1::2], 0.5 * (raw.degrees[:-1:2] + raw.degrees[2::2]), atol=1e-9
    )
    np.testing.assert_array_equal(crouch_table().degrees, raw.degrees[::2])


def test_crouch_knee_never_straightens(second):
    t = np.linspace(0.0, T, 4001)
    knee = deg(second.evaluate(t)[0][:, 2])
    # ±0.5° around the range measured here (54.99° to 73.38°): "never straightens" is the
    # minimum far above 0°, and a wrong column or sign lands far outside
    assert 54.5 <= knee.min() <= 55.5 and 73.0 <= knee.max() <= 74.0
    raw = opensim_table("crouch2")
    # ten harmonics stay within 0.15° of the source at every (2 %) sample (measured 0.009° here)
    assert abs(deg(second.evaluate(0.5 * T)[0][2]) + raw.column("knee_angle_r")[50]) < 0.15


def test_second_is_low_passed_and_stays_on_the_data(second):
    exact_unsmoothed = GaitTrajectory(second.percent, second.degrees, LEG, T, name="crouch, exact")
    phases = second.knots_percent[:-1] / 100.0
    deviation = deg(second.evaluate(phases * T)[0]) - exact_unsmoothed.knots_degrees[:-1]
    # the low-pass stays on the data: within the 0.15° stated for ten harmonics
    # (exopin.reference.trajectory), measured 0.139° at worst
    assert np.abs(deviation).max() < 0.15
    t = np.linspace(0.0, T, 2201)
    qdd_smooth = np.abs(second.evaluate(t)[2]).max(axis=0)
    qdd_exact = np.abs(exact_unsmoothed.evaluate(t)[2]).max(axis=0)
    # hip flexion kink removed: measured 49.8 rad/s² exact against 21.3 smoothed (0.43×)
    assert qdd_exact[1] > 40.0 and qdd_smooth[1] < 0.6 * qdd_exact[1]


def test_fourier_smoothing_keeps_a_band_limited_cycle():
    percent = np.linspace(0.0, 100.0, 41)
    phase = percent / 100.0
    curve = 10 * np.sin(2 * np.pi * phase) + 5 * np.cos(4 * np.pi * phase) + 2.0
    smooth = GaitTrajectory(percent, curve[:, None], ("j",), T, harmonics=3)
    # a band-limited curve passes the filter unchanged up to FFT rounding (measured 8.9e-15°)
    np.testing.assert_allclose(smooth.knots_degrees[:, 0], curve, atol=1e-9)
    with pytest.raises(TrajectoryError, match="harmonics need at least"):
        GaitTrajectory(percent, curve[:, None], ("j",), T, harmonics=25)


def test_opensim_normal_maps_onto_the_leg_without_options():
    ref = load_reference("opensim:normal", LEG + ("ankle_flexion", "left_knee_flexion"))
    raw = opensim_table("normal")
    q = deg(ref.evaluate(raw.percent[1:-1] / 100 * T)[0])
    phase = raw.percent[1:-1] / 100.0

    def periodic(column):  # the loader's linear drift removal between the 0 % and 100 % rows
        c = raw.column(column)
        return c[1:-1] - (phase - 0.5) * (c[-1] - c[0])

    # the spline at its knots, through rad and back: measured ≤ 2.8e-14° (atol 1e-9° each)
    np.testing.assert_allclose(q[:, 0], -periodic("hip_adduction_r"), atol=1e-9)
    np.testing.assert_allclose(q[:, 1], periodic("hip_flexion_r"), atol=1e-9)
    np.testing.assert_allclose(q[:, 2], -periodic("knee_angle_r"), atol=1e-9)
    np.testing.assert_allclose(q[:, 3], periodic("ankle_angle_r"), atol=1e-9)
    np.testing.assert_allclose(q[:, 4], -periodic("knee_angle_l"), atol=1e-9)
    knee = q[:, 2]
    # the source's peak, less the drift: measured 58.21° (0.094 off; 0.15 leaves 1.6×)
    assert knee.max() == pytest.approx(58.3, abs=0.15)
    assert raw.percent[1:-1][np.argmax(knee)] == pytest.approx(72.0)  # a sample: exactly 72
    with as_file(files("exopin.data.gait").joinpath("opensim", "normal.mot")) as path:
        by_path = load_reference(Path(path), LEG)
    # the same file: measured identical (1e-12 rad of slack)
    np.testing.assert_allclose(by_path.evaluate(0.4)[0], ref.evaluate(0.4)[0][:3], atol=1e-12)


def test_auto_rules_cover_both_sides():
    rules = {(r.joint, r.column): r.sign for r in AUTO_RULES}
    assert rules[("hip_abduction", "hip_adduction_r")] == -1.0
    assert rules[("knee_flexion", "knee_angle_r")] == -1.0
    assert rules[("hip_flexion", "hip_flexion_r")] == 1.0
    assert rules[("left_hip_abduction", "hip_adduction_l")] == -1.0


# --- user files ------------------------------------------------------------------------------


def _cycle(phi):
    """A smooth test cycle [deg]: OpenSim-signed hip flexion, adduction, knee, ankle."""
    w = 2 * np.pi * phi
    return np.stack(
        [20 * np.cos(w) + 5, 4 * np.sin(w), -(30 - 28 * np.cos(w)), 10 * np.sin(2 * w)], axis=1
    )


def _write_mot(path, time, values, in_degrees="yes"):
    names = ["hip_flexion_r", "hip_adduction_r", "knee_angle_r", "ankle_angle_r"]
    lines = ["test_motion", "version=1", "nRows=999", "nColumns=5", f"inDegrees={in_degrees}"]
    lines += ["endheader", "\t".join(["time"] + names)]
    lines += [
        "\t".join(repr(float(x)) for x in [t, *row]) for t, row in zip(time, values, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")


def test_mot_loader_signs_units_and_cycle_rule(tmp_path):
    phi = np.linspace(0.0, 1.0, 27)
    duration = 1.3  # a real time column [s]: one cycle, rescaled to the requested period
    _write_mot(tmp_path / "deg.mot", 2.0 + duration * phi, _cycle(phi))
    _write_mot(tmp_path / "rad.sto", duration * phi, np.deg2rad(_cycle(phi)), "no")
    joints = LEG + ("ankle_flexion",)
    ref = load_reference(tmp_path / "deg.mot", joints, period=T)
    # a difference of printed times (measured 2.2e-16 off; default rel 1e-6)
    assert read_mot(tmp_path / "deg.mot").duration == pytest.approx(duration)
    q = deg(ref.evaluate(phi * T)[0])
    expected = _cycle(phi) * np.array([1, -1, -1, 1])  # adduction and knee negated
    # at the samples: measured 3.6e-14° off
    np.testing.assert_allclose(q, expected[:, [1, 0, 2, 3]], atol=1e-9)
    assert np.all(q[:, 2] > 0)  # knee flexion is positive
    # between the samples, against the closed form; derivatives with the chain rule 1/T
    fine = np.linspace(0.0, 1.0, 301)
    qf, qdf, _ = ref.evaluate(fine * T)
    w = 2 * np.pi * fine
    # A cubic spline through 26 samples a cycle errs by ≤ 5/384·(2π/26)⁴·A = 4.4e-5·A, i.e.
    # 1.2e-3° for A = 28°. Measured 2.5e-4°, 0.018 °/s (of 160) and 0.0026 °/s (of 23): the
    # bounds leave 40×, 11× and 19×, and a missing 1/T chain rule would be off by 10 % (T = 1.1).
    np.testing.assert_allclose(deg(qf[:, 2]), 30 - 28 * np.cos(w), atol=0.01)
    np.testing.assert_allclose(deg(qdf[:, 2]), 28 * 2 * np.pi * np.sin(w) / T, atol=0.2)
    np.testing.assert_allclose(deg(qdf[:, 0]), -4 * 2 * np.pi * np.cos(w) / T, atol=0.05)
    in_rad = load_reference(str(tmp_path / "rad.sto"), joints, period=T)
    # radians written with repr: the same numbers to rounding (measured 6.7e-16 rad)
    np.testing.assert_allclose(in_rad.evaluate(fine * T)[0], qf, atol=1e-12)


def test_csv_loader_percent_time_mapping_and_wrap(tmp_path):
    percent = np.arange(0, 101, 5.0)
    values = _cycle(percent / 100)
    rows = ["percent,hip_flexion,hip_abduction,knee_flexion,k_raw"]
    rows += [f"{p},{v[0]},{-v[1]},{-v[2]},{v[2]}" for p, v in zip(percent, values, strict=True)]
    (tmp_path / "p.csv").write_text("# a comment line\n" + "\n".join(rows) + "\n")
    time_rows = ["time,hip_flexion,hip_abduction,knee_flexion"]
    time_rows += [
        f"{0.9 * p / 100},{v[0]},{-v[1]},{-v[2]}" for p, v in zip(percent, values, strict=True)
    ]
    (tmp_path / "t.csv").write_text("\n".join(time_rows) + "\n")
    by_percent = load_reference(tmp_path / "p.csv", LEG)
    by_time = load_reference(tmp_path / "t.csv", LEG)
    assert read_csv(tmp_path / "t.csv").duration == pytest.approx(0.9)  # measured exact
    t = np.linspace(0, T, 23)
    # atol 1e-12 rad / 1e-9° in this test: the same samples by two routes, rounding only
    # (measured 0 to 1.4e-14°)
    np.testing.assert_allclose(by_time.evaluate(t)[0], by_percent.evaluate(t)[0], atol=1e-12)
    np.testing.assert_allclose(
        deg(by_percent.evaluate(percent / 100 * T)[0][:, 2]), -values[:, 2], atol=1e-9
    )
    mapped = load_reference(
        tmp_path / "p.csv",
        LEG,
        mapping={"knee_flexion": {"column": "k_raw", "sign": -1, "offset_deg": 2.0}},
    )
    np.testing.assert_allclose(
        deg(mapped.evaluate(t)[0][:, 2]), deg(by_percent.evaluate(t)[0][:, 2]) + 2.0, atol=1e-9
    )
    same = load_reference(
        tmp_path / "p.csv", LEG, mapping={"knee_flexion": JointMap("knee_flexion")}
    )
    # the identity mapping changes nothing (atol 0 with the default rtol 1e-7; measured equal)
    np.testing.assert_allclose(same.evaluate(t)[0], by_percent.evaluate(t)[0], atol=0)
    # no 100 % row: the cycle closes on the first row
    (tmp_path / "open.csv").write_text("\n".join(rows[:-1]) + "\n")
    open_cycle = load_reference(tmp_path / "open.csv", LEG)
    np.testing.assert_allclose(open_cycle.evaluate(T)[0], open_cycle.evaluate(0.0)[0], atol=1e-12)
    np.testing.assert_allclose(deg(open_cycle.evaluate(0.0)[0][1]), values[0, 0], atol=1e-9)


def test_direct_construction_and_repr():
    traj = GaitTrajectory([0, 25, 50, 75], [[0.0], [10.0], [0.0], [-10.0]], ("j",), 2.0, name="x")
    q, qd, _ = traj.evaluate(np.array([0.0, 0.5, 2.0]))
    # the knots themselves (measured exact; 1e-12° of slack)
    np.testing.assert_allclose(deg(q[:, 0]), [0.0, 10.0, 0.0], atol=1e-12)
    assert qd[0, 0] > 0 and "x" in repr(traj)


# --- errors ----------------------------------------------------------------------------------


def _raises(match, call, *args, **kwargs):
    with pytest.raises(TrajectoryError, match=match) as info:
        call(*args, **kwargs)
    return str(info.value)


CSV_OK = "percent,hip_abduction,hip_flexion,knee_flexion\n0,1,2,3\n50,2,3,4\n100,1,2,3\n"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (CSV_OK.replace("50,2,3,4", "50,2,nan,4"), r"nan in column 'hip_flexion' at data row 2"),
        (CSV_OK.replace("50,2,3,4", "50,2,3,inf"), r"inf in column 'knee_flexion' at data row 2"),
        (CSV_OK.replace("50,2,3,4", "50,2,3,4x"), r"'4x' in column 'knee_flexion' at data row 2"),
        (CSV_OK.replace("50,", "120,"), r"percent is not strictly increasing at data row 3"),
        (CSV_OK.replace("50,", "0,"), r"not strictly increasing at data row 2"),
        ("percent,hip_abduction,hip_flexion,knee_flexion\n0,1,2,3\n", r"1 data row"),
        (CSV_OK.replace("100,", "101,"), r"within 0..100"),
        (CSV_OK.replace("percent", "phase"), r"neither 'percent' nor 'time'"),
        (CSV_OK.replace("50,2,3,4", "50,2,3"), r"3 cells for 4 columns"),
    ],
)
def test_bad_csv_raises_trajectory_error(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    _raises(match, load_reference, path, LEG)


MOT_OK = (
    "m\nversion=1\nnRows=3\ninDegrees=yes\nendheader\ntime\thip_adduction_r\thip_flexion_r\t"
    "knee_angle_r\n0\t1\t2\t-3\n0.5\t2\t3\t-4\n1\t1\t2\t-3\n"
)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (MOT_OK.replace("endheader\n", ""), r"no 'endheader' line"),
        (MOT_OK.replace("0.5\t", "1.5\t"), r"time is not strictly increasing at data row 3"),
        (MOT_OK.replace("\t3\t-4", "\tNaN\t-4"), r"nan in column 'hip_flexion_r' at data row 2"),
        (MOT_OK.replace("0.5\t2", "0.5\tx"), r"'x' in column 'hip_adduction_r'"),
        (MOT_OK.split("0.5")[0], r"1 data row"),
        (MOT_OK.replace("inDegrees=yes\n", ""), r"inDegrees"),
        (MOT_OK.replace("time\t", "t\t"), r"no 'time' column"),
    ],
)
def test_bad_mot_raises_trajectory_error(tmp_path, text, match):
    path = tmp_path / "bad.mot"
    path.write_text(text)
    _raises(match, load_reference, path, LEG)


def test_good_error_fixtures_load(tmp_path):
    # the error cases above are one edit away from files that load
    (tmp_path / "ok.csv").write_text(CSV_OK)
    (tmp_path / "ok.mot").write_text(MOT_OK)
    for name in ("ok.csv", "ok.mot"):
        assert load_reference(tmp_path / name, LEG).n == 3


def test_missing_file_unknown_name_and_missing_joint(tmp_path):
    message = _raises(r"does not exist", load_reference, tmp_path / "nope.csv", LEG)
    assert "nope.csv" in message
    _raises(r"does not exist", load_reference, str(tmp_path / "nope.mot"), LEG)
    message = _raises(r"unknown named reference 'walking'", load_reference, "walking", LEG)
    assert "natural" in message and "schwartz:Free" in message
    message = _raises(r"unknown Schwartz 2008 walking speed", load_reference, "schwartz:Run", LEG)
    assert "VeryFast" in message
    _raises(r"unknown suffix", load_reference, tmp_path / "x.txt", LEG)
    (tmp_path / "few.csv").write_text("percent,alpha,beta\n0,1,2\n50,2,3\n100,1,2\n")
    few = tmp_path / "few.csv"
    message = _raises(r"no column for robot joint 'hip_abduction'", load_reference, few, LEG)
    assert "available columns: alpha, beta" in message
    message = _raises(r"names column 'gamma'", load_reference, few, ("j",), mapping={"j": "gamma"})
    assert "alpha, beta" in message


@pytest.mark.parametrize(
    "mapping",
    [
        {"ankle": "alpha"},  # not a robot joint
        {"j": {"column": "alpha", "sign": 2}},
        {"j": {"column": "alpha", "gain": 2}},
        {"j": {"column": "alpha", "offset_deg": float("nan")}},
        {"j": 3},
    ],
)
def test_bad_mapping_raises_trajectory_error(tmp_path, mapping):
    (tmp_path / "few.csv").write_text("percent,alpha\n0,1\n50,2\n100,1\n")
    _raises(r"mapping", load_reference, tmp_path / "few.csv", ("j",), mapping=mapping)


@pytest.mark.parametrize("period", [0.0, -1.1, float("nan"), float("inf"), "fast"])
def test_non_positive_period_raises_trajectory_error(natural, period):
    _raises(r"period", load_reference, "natural", LEG, period=period)
    _raises(r"period", natural.with_period, period)


def test_bad_gains_and_lag_raise_trajectory_error(natural):
    _raises(r"gains", natural.scaled, [1.0, 0.5])
    _raises(r"gains", natural.scaled, -0.5)
    _raises(r"unknown joints", natural.scaled, {"ankle": 0.5})
    _raises(r"lag", natural.shifted, float("nan"))
