r"""The safety supervisor: in the loop, independent of the controller, it can stop the robot.

Every control tick the supervisor looks at what the robot measures and what the controller
commands (not at the controller's internals) and stops the run's torque when one of these holds:

- ``interaction``: |τ_e,j| (cuff sensor) above τ̄_e,j for longer than t_e (per joint);
- ``range_of_motion``: a measured joint angle outside its range of motion [θ_min, θ_max]
  (the URDF limits intersected with the clinical range of the configuration), at once;
- ``saturation``: the controller's commanded |τ_j| at or above the effort limit for more than
  t_sat *in total* within the last t_win seconds (a sliding window, per joint), so that a
  bang-bang command that leaves the limit at every zero crossing is caught as well as a command
  held at the limit;
- ``chattering``: the mean torque rate |Δτ_j|/dt of the command (saturated at the effort limit,
  what the drive can produce) over the last t_c seconds above c·τ_max,j per second, c in effort
  limits per second (``chattering_limit``).

"Longer than t" for the interaction counts consecutive ticks: the stop fires at the tick at which
the condition has held for N = ⌈t/dt⌉ ticks in a row (each tick stands for one control period),
i.e. at t_first + (N − 1)·dt, where t_first is the first tick of the run (99 ms after the onset
for t = 0.1 s at 1 kHz). Saturation counts the saturated ticks among the last W = ⌈t_win/dt⌉
ticks and fires at the tick at which that count reaches N = ⌈t_sat/dt⌉: for a command held at the
limit that is the same tick as a run of N consecutive ticks (t_win = t_sat is exactly the old
"N in a row" rule); at the limit every other tick, it fires after 2N − 1 ticks. The ring buffer is
only touched while a joint has been saturated within the window, so the common tick costs
nothing more. The chattering watch sums |Δτ| in blocks of t_c/10 (20 ticks for 0.2 s at 1 kHz)
and checks the sum of the last ten blocks at the end of each block (the window slides by one
block; a stop comes at most one block late), which costs one copy per tick; the torque before the
run counts as zero.

The stopping torque acts from the stop tick's period on. After a stop the controller keeps
running but its torque is ignored; the supervisor commands either

- ``"ramp"``: the torque of the stop instant ramped linearly to zero over t_ramp, or
- ``"damping"``: a damping-only mode τ = −B_s θ̂̇ (the observer's velocity), which lowers the leg
  slowly under gravity instead of dropping it. The loop B_s closes through the velocity
  estimate is stable and non-oscillating only if B_s,j/I_j (I_j: the joint's effective inertia)
  stays well below the bandwidth ω of that estimate (the observer's ω0; 1/dt at most): measured
  on a 1-DOF pendulum with the observer in the loop, the stopped velocity decays monotonically up
  to B/I ≈ 0.4 ω0 and rings above about 0.5 ω0 (earlier when the true inertia exceeds the
  nominal one), and B·dt/I > 1 flips its sign every tick. Given the inertia, the supervisor caps
  B_s,j at :data:`DAMPING_BANDWIDTH_FRACTION` · ω_j · I_j (a quarter of the bandwidth: a factor
  of two below the onset of ringing, B·dt/I ≤ 0.05 at ω0 = 200 rad/s and 1 kHz) and warns once.

Crossings of the URDF velocity limits by the measured (observer) velocity are recorded as
``velocity_limit`` events without a stop (the reference cannot be time-warped in the loop).
Every event (its kind, joint, time, whether it stopped the robot and the measured value) goes to
:attr:`SafetySupervisor.events` and from there to the run's log and metrics.

Defaults (configs/default.toml, ``[safety]``): reasoned from the default scenario, where a rigid
position controller meets peak interaction torques of about 22 N·m (hip flexion and knee), no
controller saturates for more than 16 ticks within any half second, and the largest mean torque
rate over 0.2 s is 130 effort limits per second (IMP-SMC at the knee; 173 for ASMC at 40 %
uncertainty, seeds 2–4): the thresholds sit at about twice those levels so that a stop means
something abnormal, not a stiff or a sliding-mode controller.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from exopin.errors import ConfigError

__all__ = [
    "CHATTERING_BLOCKS",
    "DAMPING_BANDWIDTH_FRACTION",
    "DEFAULT_CHATTERING_LIMIT",
    "DEFAULT_CHATTERING_WINDOW",
    "DEFAULT_SATURATION_WINDOW",
    "STOP_MODES",
    "SafetyEvent",
    "SafetySupervisor",
]

#: The supervisor's behaviours after a stop.
STOP_MODES = ("ramp", "damping")

#: t_win [s]: the saturation window. Half a gait cycle (T = 1.1 s here): saturated for more than
#: t_sat = 0.2 s of it (40 %) is a controller persistently out of torque in one phase of the
#: stride (a whole swing, say), not the few ticks of a heel strike; the default scenario's
#: worst is 16 ticks in any half second (IMP-CTC's start).
DEFAULT_SATURATION_WINDOW = 0.5

#: c [effort limits per second]: the mean |Δτ|/dt over the chattering window that stops. 300: a
#: torque swinging from limit to limit 150 times a second (at one end every 6.7 ticks at 1 kHz),
#: 1.9× the worst of the paper's experiment with the shipped gains (scripts/reproduce_paper.py:
#: 130 on the natural gait, IMP-SMC's knee; 158 on the crouch gait, SMC's exact-sign knee) and
#: 1.7× the worst seen with 40 % uncertainty (173); alternating between the limits every tick is
#: 2000.
DEFAULT_CHATTERING_LIMIT = 300.0

#: t_c [s]: the chattering window, long enough to average the torque rate over several of the
#: sliding-mode controllers' switching periods and short enough to stop within a fifth of a second.
DEFAULT_CHATTERING_WINDOW = 0.2

#: The chattering window's blocks: it slides by t_c / CHATTERING_BLOCKS.
CHATTERING_BLOCKS = 10

#: κ: the damping-mode B_j may reach κ ω_j I_j (ω_j: bandwidth of the velocity estimate,
#: I_j: effective inertia), a factor of two below where the stopped joint starts to ring.
DAMPING_BANDWIDTH_FRACTION = 0.25


@dataclass(frozen=True)
class SafetyEvent:
    """One safety event.

    Attributes:
        kind: ``interaction``, ``range_of_motion``, ``saturation``, ``chattering`` or
            ``velocity_limit``.
        joint: the joint's name.
        time: when the event fired [s].
        stop: whether it stopped the robot.
        value: the measured quantity at that time (N·m, rad or rad/s; for ``chattering`` the
            mean |Δτ|/dt over the window, N·m/s).
    """

    kind: str
    joint: str
    time: float
    stop: bool
    value: float

    def as_dict(self) -> dict[str, object]:
        """The event as a JSON-friendly dict."""
        return {
            "kind": self.kind,
            "joint": self.joint,
            "time": self.time,
            "stop": self.stop,
            "value": self.value,
        }


class SafetySupervisor:
    """Watch interaction, range of motion, saturation and chattering; stop the torque when needed.

    Args:
        joint_names: the active joints (for the events).
        tau_e_limit: τ̄_e per joint [N·m] (``np.inf``: no interaction check).
        tau_e_time: t_e [s], how long |τ_e| may stay above τ̄_e.
        rom_lower, rom_upper: the range of motion per joint [rad] (±inf: none).
        saturation_time: t_sat [s], how long in total the command may be saturated within the
            saturation window (``np.inf``: no saturation check).
        effort_limit: the actuators' limits [N·m].
        velocity_limit: URDF velocity limits [rad/s], for ``velocity_limit`` reports (None: none).
        stop_mode: ``"ramp"`` or ``"damping"``.
        ramp_time: t_ramp [s] of the ``ramp`` mode.
        damping: B_s per joint [N·m·s/rad] of the ``damping`` mode (capped, see ``inertia``).
        saturation_window: t_win [s], the sliding window of the saturation check (≥ t_sat;
            t_win = t_sat: saturated for t_sat in a row).
        chattering_limit: c [effort limits per second]: stop when the mean |Δτ_j|/dt of the
            saturated command over the chattering window exceeds c·τ_max,j (``np.inf``: off).
        chattering_window: t_c [s], the window of the chattering watch.
        inertia: the joints' effective inertia I_j [kg·m²] (e.g. ``1 / nominal_b0(model)``);
            None: the damping is not capped.
        velocity_bandwidth: ω_j [rad/s] of the velocity estimate the damping mode feeds back
            (the observer's ω0); None: 1/dt. With ``inertia``, B_s,j is capped at
            κ·min(ω_j, 1/dt)·I_j (κ = :data:`DAMPING_BANDWIDTH_FRACTION`) with a warning.

    Raises:
        ConfigError: a negative time or threshold, a saturation window shorter than t_sat, a
            non-positive chattering limit, window, inertia or bandwidth, or an unknown stop mode.
    """

    def __init__(
        self,
        joint_names: tuple[str, ...],
        *,
        tau_e_limit: np.ndarray,
        tau_e_time: float,
        rom_lower: np.ndarray,
        rom_upper: np.ndarray,
        saturation_time: float,
        effort_limit: np.ndarray,
        velocity_limit: np.ndarray | None = None,
        stop_mode: str = "damping",
        ramp_time: float = 0.2,
        damping: np.ndarray | float = 20.0,
        saturation_window: float = DEFAULT_SATURATION_WINDOW,
        chattering_limit: float = DEFAULT_CHATTERING_LIMIT,
        chattering_window: float = DEFAULT_CHATTERING_WINDOW,
        inertia: np.ndarray | float | None = None,
        velocity_bandwidth: np.ndarray | float | None = None,
    ):
        n = len(joint_names)
        self.joint_names = tuple(joint_names)

        def vec(x, name):
            arr = np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()
            if np.any(np.isnan(arr)):
                raise ConfigError(f"safety.{name} has NaN entries: give a number per joint")
            return arr

        self.tau_e_limit = vec(tau_e_limit, "interaction_limit")
        self.rom_lower, self.rom_upper = vec(rom_lower, "rom"), vec(rom_upper, "rom")
        self.effort_limit = vec(effort_limit, "effort_limit")
        self.velocity_limit = None if velocity_limit is None else vec(velocity_limit, "velocity")
        self.damping = vec(damping, "damping")
        self.inertia = None if inertia is None else vec(inertia, "inertia")
        self.velocity_bandwidth = (
            None if velocity_bandwidth is None else vec(velocity_bandwidth, "velocity_bandwidth")
        )
        for name, value in (
            ("interaction_time", tau_e_time),
            ("saturation_time", saturation_time),
            ("ramp_time", ramp_time),
        ):
            if not value >= 0.0:
                raise ConfigError(f"safety.{name} = {value!r} s must be >= 0")
        if np.any(self.tau_e_limit <= 0.0) or np.any(self.damping < 0.0):
            raise ConfigError("safety.interaction_limit must be > 0 and safety.damping >= 0")
        if stop_mode not in STOP_MODES:
            raise ConfigError(f"safety.stop_mode = {stop_mode!r}; choose from {STOP_MODES}")
        if not (saturation_window >= saturation_time or not np.isfinite(saturation_time)):
            raise ConfigError(
                f"safety.saturation_window = {saturation_window!r} s is shorter than "
                f"safety.saturation_time = {saturation_time!r} s, so the saturation stop could "
                "never fire; make the window at least saturation_time (equal: saturated for "
                "saturation_time in a row)"
            )
        if not (chattering_limit > 0.0 and chattering_window > 0.0):
            raise ConfigError(
                f"safety.chattering_limit = {chattering_limit!r} (effort limits per second) and "
                f"safety.chattering_window = {chattering_window!r} s must be > 0 "
                "(an infinite limit switches the watch off)"
            )
        for name, arr in (
            ("inertia", self.inertia),
            ("velocity_bandwidth", self.velocity_bandwidth),
        ):
            if arr is not None and not np.all(arr > 0.0):
                raise ConfigError(f"the supervisor's {name} {arr.tolist()} must be > 0 per joint")
        self.tau_e_time, self.saturation_time = float(tau_e_time), float(saturation_time)
        self.saturation_window = float(saturation_window)
        self.chattering_limit = float(chattering_limit)
        self.chattering_window = float(chattering_window)
        self.stop_mode, self.ramp_time = stop_mode, float(ramp_time)
        self.damping_applied = self.damping.copy()
        self._warned_dt: float | None = None
        self.events: list[SafetyEvent] = []
        self.stopped = False
        self.stop_time = np.nan

    def damping_cap(self, dt: float) -> np.ndarray:
        """The largest damping-mode B_j that stays clear of ringing [N·m·s/rad] (inf: no cap).

        κ·min(ω_j, 1/dt)·I_j with κ = :data:`DAMPING_BANDWIDTH_FRACTION`: B_j/I_j, the rate at
        which the stopped joint's velocity decays, a quarter of the velocity estimate's bandwidth
        (B_j·dt/I_j ≤ κ, far from the flip at 1).
        """
        n = len(self.joint_names)
        if self.inertia is None:
            return np.full(n, np.inf)
        bandwidth = np.full(n, 1.0 / dt)
        if self.velocity_bandwidth is not None:
            bandwidth = np.minimum(bandwidth, self.velocity_bandwidth)
        return DAMPING_BANDWIDTH_FRACTION * bandwidth * self.inertia

    def reset(self, dt: float) -> None:
        """Clear the counters and events before a run with control period dt [s]."""
        n = len(self.joint_names)
        self.dt = float(dt)
        # Ticks a condition must hold: ⌈t/dt⌉ (at least 1), with a guard against rounding.
        self._hold_e = max(1, int(np.ceil(self.tau_e_time / dt - 1e-9)))
        sat = self.saturation_time
        self._hold_sat = np.inf if not np.isfinite(sat) else max(1, int(np.ceil(sat / dt - 1e-9)))
        self._count_e = np.zeros(n)
        # The saturation window: a ring of the last W ticks' flags and the count of True in it.
        window = 1  # no saturation check: no window to keep
        if np.isfinite(sat):
            window = max(self._hold_sat, int(np.ceil(self.saturation_window / dt - 1e-9)))
        self._sat_ring = np.zeros((window, n), dtype=np.int64)
        self._sat_index = 0
        self._count_sat = np.zeros(n, dtype=np.int64)
        self._counting = False
        # One comparison per tick of the stacked rows [|τ_e|, |τ_cmd|, |θ − mid|, |θ̂̇|] against
        # [τ̄_e, the effort limit (≥ as >: its next float down), half the range, θ̇_max].
        lo, hi = self.rom_lower, self.rom_upper
        finite = np.isfinite(lo) & np.isfinite(hi)
        self._mid = 0.5 * (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0))
        half = np.where(finite, 0.5 * (hi - lo), np.inf)
        vel = np.full(n, np.inf) if self.velocity_limit is None else self.velocity_limit
        limit = np.nextafter(self.effort_limit, 0.0)
        self._thresholds = np.array([self.tau_e_limit, limit, half, vel], dtype=float)
        self._rows = np.zeros((4, n))
        self._flags = np.zeros((4, n), dtype=bool)
        # The chattering watch: the raw commands of one block (row 0: the last of the previous
        # block, zero before the run), their |Δτ| sums per block in a ring of CHATTERING_BLOCKS.
        block = max(1, int(round(self.chattering_window / dt / CHATTERING_BLOCKS)))
        span = CHATTERING_BLOCKS * block * dt  # the window as the blocks cover it [s]
        self._chat_span = span
        self._block = np.zeros((block + 1, n))
        self._clipped = np.zeros((block + 1, n))
        self._deltas = np.zeros((block, n))
        self._block_sums = np.zeros((CHATTERING_BLOCKS, n))
        self._block_ring = 0
        self._window_sum = np.zeros(n)
        self._neg_limit = -self.effort_limit
        self._chat_flags = np.zeros(n, dtype=bool)
        self._block_last = block
        self._chat_threshold = self.chattering_limit * self.effort_limit * span  # Σ|Δτ| [N·m]
        self._block_index = 1 if np.isfinite(self.chattering_limit) else -1
        self._out = np.zeros(n)
        self._tau_stop = np.zeros(n)
        cap = self.damping_cap(dt)
        self.damping_applied = np.minimum(self.damping, cap)
        capped = self.damping > cap
        if capped.any() and self._warned_dt != dt:
            self._warned_dt = float(dt)
            joints = ", ".join(
                f"{name} {b:g} > {c:.3g}"
                for name, b, c, hit in zip(self.joint_names, self.damping, cap, capped, strict=True)
                if hit
            )
            warnings.warn(
                f"safety.damping too high for the joint's inertia ({joints} N·m·s/rad): the "
                "damping stop would ring, so it uses the cap κ·ω·I instead; set safety.damping "
                "at or below the cap for these joints to silence this",
                UserWarning,
                stacklevel=2,
            )
        self.events = []
        self.stopped = False
        self.stop_time = np.nan

    def _stop(self, kind: str, j: int, t: float, value: float, tau: np.ndarray) -> None:
        self.events.append(SafetyEvent(kind, self.joint_names[j], float(t), True, value))
        if not self.stopped:
            self.stopped = True
            self.stop_time = float(t)
            self._tau_stop[:] = tau
            self._block_index = -1  # the chattering watch ends with the controller's torque

    def step(
        self, t: float, q: np.ndarray, qd: np.ndarray, tau_e: np.ndarray, tau_cmd: np.ndarray
    ) -> np.ndarray:
        """Check one tick and return the torque to command [N·m] (``tau_cmd`` unless stopped).

        Args:
            t: time [s].
            q: measured joint angles [rad].
            qd: estimated joint velocities [rad/s] (the observer's ẑ2).
            tau_e: measured interaction torque [N·m].
            tau_cmd: the controller's torque [N·m].
        """
        rows, flags = self._rows, self._flags
        rows[0] = tau_e
        rows[1] = tau_cmd
        np.subtract(q, self._mid, out=rows[2])
        rows[3] = qd
        np.abs(rows, out=rows)
        np.greater(rows, self._thresholds, out=flags)
        # count_nonzero: a third of the cost of .any() on a few booleans
        if self._counting or np.count_nonzero(flags):  # the common tick: nothing to do
            self._check(t, q, qd, tau_e, tau_cmd)
        i = self._block_index
        if i >= 0:  # the chattering watch: one copy per tick, the work once per block
            self._block[i] = tau_cmd
            if i == self._block_last:
                self._chattering(t, tau_cmd)
            else:
                self._block_index = i + 1
        if not self.stopped:
            return tau_cmd
        out = self._out
        if self.stop_mode == "ramp":
            fraction = 1.0 - (t - self.stop_time) / self.ramp_time if self.ramp_time > 0 else 0.0
            np.multiply(self._tau_stop, max(fraction, 0.0), out=out)
        else:
            np.multiply(qd, self.damping_applied, out=out)
            np.negative(out, out=out)
        return out

    def _check(self, t, q, qd, tau_e, tau_cmd) -> None:
        """Count the held conditions, stop if one has held long enough, report fast joints."""
        flags = self._flags
        if not self.stopped:
            count_e, count_sat = self._count_e, self._count_sat
            count_e += 1.0
            count_e *= flags[0]
            # The saturation window: the oldest tick leaves, this one enters.
            ring, k = self._sat_ring, self._sat_index
            count_sat -= ring[k]
            ring[k] = flags[1]
            count_sat += ring[k]
            self._sat_index = k + 1 if k + 1 < len(ring) else 0
            self._counting = bool(count_e.any() or count_sat.any())
            if count_e.max() >= self._hold_e:
                j = int(np.argmax(count_e))
                self._stop("interaction", j, t, float(tau_e[j]), tau_cmd)
            elif flags[2].any():
                j = int(np.argmax(self._rows[2] - self._thresholds[2]))
                self._stop("range_of_motion", j, t, float(q[j]), tau_cmd)
            elif count_sat.max() >= self._hold_sat:
                j = int(np.argmax(count_sat))
                self._stop("saturation", j, t, float(tau_cmd[j]), tau_cmd)
        else:
            self._counting = False
        for j in np.flatnonzero(flags[3]):  # reported once per joint: its threshold becomes inf
            self.events.append(
                SafetyEvent("velocity_limit", self.joint_names[j], float(t), False, float(qd[j]))
            )
            self._thresholds[3, j] = np.inf

    def _chattering(self, t: float, tau_cmd: np.ndarray) -> None:
        """End a block of the chattering watch: Σ|Δτ| of the saturated command; stop if high."""
        clipped, deltas = self._clipped, self._deltas
        np.minimum(self._block, self.effort_limit, out=clipped)
        np.maximum(clipped, self._neg_limit, out=clipped)
        np.subtract(clipped[1:], clipped[:-1], out=deltas)
        np.abs(deltas, out=deltas)
        total, r = self._window_sum, self._block_ring
        oldest = self._block_sums[r]
        total -= oldest  # the running Σ|Δτ| of the window [N·m]: the oldest block leaves...
        np.add.reduce(deltas, axis=0, out=oldest)
        total += oldest  # ...and this one enters
        self._block_ring = r + 1 if r + 1 < CHATTERING_BLOCKS else 0
        self._block[0] = self._block[-1]
        self._block_index = 1
        if np.count_nonzero(np.greater(total, self._chat_threshold, out=self._chat_flags)):
            j = int(np.argmax(total / self._chat_threshold))
            self._stop("chattering", j, t, float(total[j] / self._chat_span), tau_cmd)

    def event_dicts(self) -> list[dict[str, object]]:
        """The events of the last run, as JSON-friendly dicts."""
        return [e.as_dict() for e in self.events]
