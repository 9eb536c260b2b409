"""Gait cycles of lab recordings: gaps filled, cycles cut, time-normalised, averaged, outliers.

From one or more :class:`~exopin.reference.recording.Recording` (C3D files, Nexus CSV exports)
:func:`average_cycles` makes one mean gait cycle with its between-cycle SD, every cycle of every
file pooled. The rules, in order:

1. **Angles by label.** For the side asked for (``right``: prefix ``R``; ``left``: ``L``) the
   Plug-in Gait labels ``RPelvisAngles``, ``RHipAngles``, ``RKneeAngles``, ``RAnkleAngles`` (a
   ``Subject:`` prefix is allowed); ``labels`` maps other naming (``{"hip": "R_Hip_Ang"}``; the
   keys are ``pelvis``, ``hip``, ``knee``, ``ankle``, a ``{S}`` in a value is the side's letter).
   The hip and knee angles are required; pelvis and ankle are used when present.
2. **Signs.** Plug-in Gait's angles are clinical on both sides (hip: flexion +, adduction +,
   internal rotation +; knee flexion +; ankle dorsiflexion +). The table gets the columns of the
   robot's clinical convention that :mod:`exopin.reference.mapping` already reads (those of
   the shipped Schwartz table): ``hip_flexion = HipAngles.X − PelvisAngles.X`` (the thigh to the
   vertical, as the robot's pelvis is fixed and upright; without pelvis angles, HipAngles.X),
   ``hip_abduction = −HipAngles.Y``, ``hip_rotation = HipAngles.Z`` (internal +),
   ``knee_flexion = KneeAngles.X``, ``ankle_flexion = AnkleAngles.X`` (+ = dorsiflexion).
3. **Gaps.** A run of missing samples (NaN) inside the trial no longer than :data:`MAX_GAP_S` is
   filled by shape-preserving cubic interpolation (PCHIP) and reported; a longer one is an error.
   Missing samples at the start or end of a trial are not filled: cycles that reach into them are
   left out (and reported).
4. **Cycles.** From one Foot Strike of the side to the next, using the file's events (contexts
   ``Right``/``Left``, label ``Foot Strike``). A file with no Foot Strike of that side has its
   cycles found from the kinematics: the hip flexes most once per stride, in terminal swing, and
   the knee then extends fully just before the foot lands. So the stride length P is the first
   peak of the hip flexion's autocorrelation (0.4 .. 4 s), the hip-flexion maxima are found at
   least 0.6 P apart, and each foot strike is put at the least knee flexion within 0.15 P after a
   maximum. That needs at least :data:`MIN_DETECTED_CYCLES` + 1 maxima.
   A cycle shorter than :data:`MIN_CYCLE_S` (or fewer than :data:`MIN_CYCLE_FRAMES` frames) or
   longer than :data:`MAX_CYCLE_S` is an error: an extra or a missing event.
5. **Time normalisation.** Each cycle is sampled at 0, 1, ..., 100 % of its duration from the
   cubic spline of the (filled) trial through the exact event times.
6. **Mean and SD.** Over all cycles pooled, per phase (the SD with ddof = 1; 0 for one cycle).
7. **Outliers.** A cycle whose RMS distance to the mean (over phases and columns) exceeds
   :data:`OUTLIER_K` times the median distance of the cycles, and :data:`OUTLIER_MIN_DEG`, is
   reported as an outlier (at least three cycles are needed to tell); it is kept in the mean
   unless ``drop_outliers``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator

from exopin.errors import TrajectoryError
from exopin.reference.recording import Recording
from exopin.reference.table import GaitTable

#: The longest gap that is filled [s]; a longer one is an error.
MAX_GAP_S = 0.1
#: The shortest and longest gait cycle accepted [s].
MIN_CYCLE_S = 0.4
MAX_CYCLE_S = 5.0
#: The fewest frames a cycle may have.
MIN_CYCLE_FRAMES = 20
#: The fewest cycles found from the kinematics (a file without events).
MIN_DETECTED_CYCLES = 2
#: A cycle farther from the mean than this times the median distance is an outlier.
OUTLIER_K = 3.0
#: ... and than this [deg] (cycles that all agree to a fraction of a degree have no outlier).
OUTLIER_MIN_DEG = 1.0
#: Phases of the normalised cycle [%].
PERCENT = np.arange(101, dtype=float)
#: The default labels by quantity; ``{S}`` is ``R`` or ``L``.
DEFAULT_LABELS = {
    "pelvis": "{S}PelvisAngles",
    "hip": "{S}HipAngles",
    "knee": "{S}KneeAngles",
    "ankle": "{S}AnkleAngles",
}
#: The sides a recording may be read for.
SIDES = ("right", "left")


@dataclass(frozen=True)
class CycleAverage:
    """The mean gait cycle of one or more recordings.

    Attributes:
        source: the files, for messages (``a.c3d+b.c3d``).
        side: ``right`` or ``left``.
        columns: the robot-convention columns (module docstring, rule 2).
        percent: 0..100 [%], shape (101,).
        mean: the mean cycle [deg], shape (101, c).
        sd: the between-cycle SD [deg], shape (101, c).
        cycles: every cycle [deg], shape (k, 101, c), in file then time order.
        origins: per cycle (file, start time [s], duration [s], how its strikes were found:
            ``events`` or ``detected``).
        outliers: indices of the outlier cycles (rule 7).
        distances: each cycle's RMS distance to the mean [deg].
        notes: what was filled, left out or assumed, one line each.
        dropped: whether the outliers were left out of the mean.
    """

    source: str
    side: str
    columns: tuple[str, ...]
    percent: np.ndarray
    mean: np.ndarray
    sd: np.ndarray
    cycles: np.ndarray
    origins: tuple[tuple[str, float, float, str], ...]
    outliers: tuple[int, ...]
    distances: np.ndarray
    notes: tuple[str, ...]
    dropped: bool = False

    @property
    def duration(self) -> float:
        """The mean cycle duration [s]."""
        return float(np.mean([o[2] for o in self.origins]))

    def table(self) -> GaitTable:
        """The mean cycle as a gait table (source ``lab:<files>``, duration the mean cycle's)."""
        return GaitTable(self.columns, self.percent, self.mean, f"lab:{self.source}", self.duration)

    def summary(self) -> list[str]:
        """Lines that say what was read: cycles, how they were found, gaps, outliers."""
        files = sorted({o[0] for o in self.origins}, key=[o[0] for o in self.origins].index)
        how = {f: sorted({o[3] for o in self.origins if o[0] == f}) for f in files}
        durations = np.array([o[2] for o in self.origins])
        per_file = "; ".join(
            f"{f}: {sum(o[0] == f for o in self.origins)} ({'/'.join(how[f])})" for f in files
        )
        lines = [
            f"gait data {self.source}: {len(self.origins)} {self.side} cycles ({per_file}), "
            f"{durations.mean():.3f} ± {durations.std():.3f} s; mean of the cycles with its "
            f"between-cycle SD, time-normalised to 0-100 %"
        ]
        lines += [f"  {n}" for n in self.notes]
        for i in self.outliers:
            f, start, length, _ = self.origins[i]
            lines.append(
                f"  outlier: the cycle of {f} at {start:.2f} s ({length:.2f} s) is "
                f"{self.distances[i]:.1f} deg RMS from the mean, more than {OUTLIER_K:g} × the "
                f"median {np.median(self.distances):.1f} deg and {OUTLIER_MIN_DEG:g} deg"
                + ("; left out of the mean" if self.dropped else "; kept in the mean")
            )
        return lines


def _labels(side: str, labels: Mapping[str, str] | None) -> dict[str, str]:
    unknown = sorted(set(labels or {}) - set(DEFAULT_LABELS))
    if unknown:
        raise TrajectoryError(
            f"gait data labels: unknown quantity {unknown[0]!r}; the keys are "
            + ", ".join(DEFAULT_LABELS)
        )
    letter = "R" if side == "right" else "L"
    merged = {**DEFAULT_LABELS, **dict(labels or {})}
    return {k: str(v).replace("{S}", letter) for k, v in merged.items()}


def _check_side(side: str) -> str:
    key = str(side).strip().lower()
    if key not in SIDES:
        raise TrajectoryError(f"gait data side {side!r}: give 'right' or 'left'")
    return key


def robot_columns(rec: Recording, side: str, labels: Mapping[str, str] | None = None):
    """The robot-convention columns of a recording (rule 2): (names, samples (frames, c), notes).

    Raises:
        TrajectoryError: no hip or knee angles with the expected label.
    """
    side = _check_side(side)
    wanted = _labels(side, labels)
    found = {q: rec.find(label) for q, label in wanted.items()}
    for q in ("hip", "knee"):
        if found[q] is None:
            angle_labels = ", ".join(rec.labels) or "none"
            raise TrajectoryError(
                f"{rec.source}: no angles with the label {wanted[q]!r} ({side} {q}); the file's "
                f"angle labels: {angle_labels}. Choose the side with --side (trajectory.side), "
                f'or map the label with [trajectory.labels] {q} = "..."'
            )
    hip, knee = rec.angles[found["hip"]], rec.angles[found["knee"]]
    notes = []
    if found["pelvis"] is not None:
        flexion = hip[:, 0] - rec.angles[found["pelvis"]][:, 0]
    else:
        flexion = hip[:, 0]
        notes.append(
            f"{rec.source}: no {wanted['pelvis']}: hip_flexion is the hip angle to the pelvis, "
            "not to the vertical"
        )
    names = ["hip_flexion", "hip_abduction", "hip_rotation", "knee_flexion"]
    data = [flexion, -hip[:, 1], hip[:, 2], knee[:, 0]]
    if found["ankle"] is not None:
        names.append("ankle_flexion")
        data.append(rec.angles[found["ankle"]][:, 0])
    return tuple(names), np.stack(data, axis=1), notes


def fill_gaps(
    values: np.ndarray, rate: float, source: str, names: Sequence[str], max_gap_s: float = MAX_GAP_S
) -> tuple[np.ndarray, slice, list[str]]:
    """Fill the short inner gaps of every column (rule 3).

    Returns:
        The filled samples, the slice of frames where every column has a value (the start and
        end gaps left out), and one note per filled gap.

    Raises:
        TrajectoryError: a gap longer than ``max_gap_s``, or a column with fewer than two values.
    """
    values = np.array(values, dtype=float)
    gaps: dict[tuple[int, int], list[str]] = {}
    good = np.all(np.isfinite(values), axis=1)
    if good.sum() < 2:
        raise TrajectoryError(f"{source}: fewer than two frames with every angle present")
    first, last = int(np.argmax(good)), len(good) - int(np.argmax(good[::-1]))
    frames = np.arange(len(values))
    for c, name in enumerate(names):
        col = values[first:last, c]
        bad = ~np.isfinite(col)
        if not bad.any():
            continue
        edges = np.flatnonzero(np.diff(np.r_[0, bad.astype(int), 0]))
        for start, stop in zip(edges[::2], edges[1::2], strict=True):
            length = (stop - start) / rate
            if length > max_gap_s + 1e-9:
                t0 = (first + start) / rate
                raise TrajectoryError(
                    f"{source}: {name} has a gap of {stop - start} frames ({length:.3f} s) from "
                    f"{t0:.3f} s: longer than the {max_gap_s:g} s exopin fills by interpolation; "
                    "fill it in the lab software, or cut the trial"
                )
            gaps.setdefault((first + int(start), int(stop - start)), []).append(name)
        ok = np.isfinite(col)
        col[bad] = PchipInterpolator(frames[first:last][ok], col[ok])(frames[first:last][bad])
        values[first:last, c] = col
    notes = [
        f"{source}: filled a gap of {length} frame(s) ({length / rate:.3f} s) at "
        f"{start / rate:.3f} s in {', '.join(cols)} (PCHIP)"
        for (start, length), cols in sorted(gaps.items())
    ]
    return values, slice(first, last), notes


def detect_strikes(
    hip_flexion: np.ndarray, knee_flexion: np.ndarray, rate: float, source: str, side: str
) -> np.ndarray:
    """Foot strikes found from the kinematics (rule 4) [frame indices, fractional not]."""
    from scipy.signal import find_peaks  # here, not at the top: scipy.signal is slow to import

    h = np.asarray(hip_flexion, dtype=float) - np.mean(hip_flexion)
    n = len(h)
    lo, hi = int(0.4 * rate), min(int(4.0 * rate), n - 1)
    period = None
    if hi > lo:
        ac = np.correlate(h, h, mode="full")[n - 1 :] / np.maximum(np.arange(n, 0, -1), 1)
        peaks, _ = find_peaks(ac[lo : hi + 1])
        if len(peaks):  # the first autocorrelation peak of at least half the highest one
            heights = ac[lo + peaks]
            period = lo + int(peaks[heights > 0.5 * heights.max()][0])
    maxima = np.array([], dtype=int)
    if period is not None:
        span = float(np.ptp(h))
        maxima, _ = find_peaks(h, distance=max(1, int(0.6 * period)), prominence=0.25 * span)
    if len(maxima) < MIN_DETECTED_CYCLES + 1:
        raise TrajectoryError(
            f"{source}: no {side} Foot Strike events and too few cycles to detect from the "
            f"kinematics ({len(maxima)} hip-flexion maxima, {MIN_DETECTED_CYCLES + 1} needed for "
            f"{MIN_DETECTED_CYCLES} whole strides); add the events in the lab software, or "
            "record a longer trial"
        )
    window = max(1, int(0.15 * period))
    strikes = []
    for m in maxima:
        segment = knee_flexion[m : min(n, m + window + 1)]
        strikes.append(m + int(np.argmin(segment)))
    return np.array(strikes, dtype=float)


def _cycles_of(rec: Recording, side: str, labels, max_gap_s):
    names, values, notes = robot_columns(rec, side, labels)
    values, valid, gap_notes = fill_gaps(values, rec.rate, rec.source, names, max_gap_s)
    notes += gap_notes
    t = (rec.first_frame + np.arange(rec.frames)) / rec.rate  # capture time of every sample
    strikes = rec.strikes(side)
    how = "events"
    if strikes is None:
        how = "detected"
        hip, knee = values[valid, 0], values[valid, names.index("knee_flexion")]
        idx = detect_strikes(hip, knee, rec.rate, rec.source, side)
        strikes = t[valid][idx.astype(int)]
        notes.append(
            f"{rec.source}: no {side} Foot Strike events; {len(strikes) - 1} cycles found from "
            "the kinematics (hip-flexion maxima, then the knee's full extension)"
        )
    if len(strikes) < 2:
        raise TrajectoryError(
            f"{rec.source}: one {side} Foot Strike event only; a gait cycle runs from one Foot "
            "Strike to the next: add the events, or leave them all out to find the cycles from "
            "the kinematics"
        )
    t_lo, t_hi = t[valid][0], t[valid][-1]
    spline = CubicSpline(t[valid], values[valid], axis=0)
    cycles, origins = [], []
    for a, b in zip(strikes[:-1], strikes[1:], strict=True):
        length = b - a
        frames = length * rec.rate
        if length < MIN_CYCLE_S or frames < MIN_CYCLE_FRAMES or length > MAX_CYCLE_S:
            raise TrajectoryError(
                f"{rec.source}: the {side} cycle from {a:.3f} s to {b:.3f} s lasts {length:.3f} s "
                f"({frames:.0f} frames); a gait cycle lasts {MIN_CYCLE_S:g} to {MAX_CYCLE_S:g} s "
                f"with at least {MIN_CYCLE_FRAMES} frames: check the {side} Foot Strike events "
                "(an extra or a missing one)"
            )
        if a < t_lo - 1e-9 or b > t_hi + 1e-9:
            notes.append(
                f"{rec.source}: left out the {side} cycle {a:.3f}-{b:.3f} s, which reaches past "
                "the frames with every angle present"
            )
            continue
        cycles.append(spline(a + PERCENT / 100.0 * length))
        origins.append((rec.source, float(a), float(length), how))
    if not cycles:
        raise TrajectoryError(
            f"{rec.source}: no whole {side} gait cycle within the frames that have every angle"
        )
    return names, cycles, origins, notes


def average_cycles(
    recordings: Sequence[Recording],
    side: str = "right",
    labels: Mapping[str, str] | None = None,
    *,
    max_gap_s: float = MAX_GAP_S,
    drop_outliers: bool = False,
) -> CycleAverage:
    """The mean cycle of the recordings, every cycle pooled (module docstring, rules 1-7).

    Raises:
        TrajectoryError: a missing label, a long gap, too few cycles, a cycle too short or too
            long; each message names the file.
    """
    side = _check_side(side)
    if not recordings:
        raise TrajectoryError("gait data: no recording given")
    names, cycles, origins, notes = None, [], [], []
    for rec in recordings:
        n, c, o, m = _cycles_of(rec, side, labels, max_gap_s)
        if names is not None and n != names:
            common = [x for x in names if x in n]
            cycles = [cy[:, [names.index(x) for x in common]] for cy in cycles]
            c = [cy[:, [n.index(x) for x in common]] for cy in c]
            notes.append(f"{rec.source}: angles {sorted(set(names) ^ set(n))} not in every file")
            names = tuple(common)
        elif names is None:
            names = n
        cycles += c
        origins += o
        notes += m
    stack = np.stack(cycles)
    mean = stack.mean(axis=0)
    distances = np.sqrt(np.mean((stack - mean) ** 2, axis=(1, 2)))
    outliers: tuple[int, ...] = ()
    if len(stack) >= 3:
        median = float(np.median(distances))
        bound = max(OUTLIER_K * median, OUTLIER_MIN_DEG)
        outliers = tuple(int(i) for i in np.flatnonzero(distances > bound))
    kept = np.ones(len(stack), dtype=bool)
    if drop_outliers and outliers:
        kept[list(outliers)] = False
        mean = stack[kept].mean(axis=0)
    sd = stack[kept].std(axis=0, ddof=1) if kept.sum() > 1 else np.zeros_like(mean)
    source = "+".join(dict.fromkeys(r.source for r in recordings))
    return CycleAverage(
        source, side, tuple(names), PERCENT.copy(), mean, sd, stack, tuple(origins), outliers,
        distances, tuple(notes), bool(drop_outliers and outliers),
    )  # fmt: skip
