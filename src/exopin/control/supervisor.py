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

Batches: :meth:`SafetySupervisor.stack` makes one supervisor that watches B runs at once (the
arrays of :meth:`~SafetySupervisor.step` are (n,) for one run, (B, n) for a batch). The thresholds
are per run; the times (they set the counters' and rings' sizes) and the stop mode are shared.
The common tick is one stacked comparison for the whole batch; the counting, the stops and the
events are per run, and a run that has stopped no longer counts (its interaction, saturation,
range-of-motion and chattering thresholds become infinite), so every run of a batch behaves bit
for bit as it would alone.

Defaults (configs/default.toml, ``[safety]``): reasoned from the default scenario, where a rigid
position controller meets peak interaction torques of about 22 N·m (hip flexion and knee), no
controller saturates for more than 16 ticks within any half second, and the largest mean torque
rate over 0.2 s is 130 effort limits per second (IMP-SMC at the knee; 173 for ASMC at 40 %
uncertainty, seeds 2–4): the thresholds sit at about twice those levels so that a stop means
something abnormal, not a stiff or a sliding-mode controller.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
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
        rom_lower: the lower end of the range of motion per joint [rad] (−inf: none).
        rom_upper: the upper end of the range of motion per joint [rad] (+inf: none).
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

    Attributes:
        batch: B for a supervisor made by :meth:`stack`, None for one built directly.
        stopped: whether the run has been stopped (bool; for a batch a (B,) bool array).
        stop_time: the time of the stop [s] (NaN: none; for a batch a (B,) array).
        events: the run's :class:`SafetyEvent` list (for a batch a list of B lists).

    The per-joint thresholds (``tau_e_limit``, ``rom_lower``, ``effort_limit``, ``damping``...)
    are (n,) for one run and (B, n) for a batch.

    Raises:
        ConfigError: a negative time or threshold, a saturation window shorter than t_sat, a
            non-positive chattering limit, window, inertia or bandwidth, or an unknown stop mode.
    """

    batch: int | None = None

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
        self.batch = None
        self._lead: tuple[int, ...] = ()
        self._warned_dt: float | None = None
        self._clear()

    #: The options every member of a batch must share (they size the counters and rings).
    _SHARED = (
        ("tau_e_time", "safety.interaction_time"),
        ("saturation_time", "safety.saturation_time"),
        ("saturation_window", "safety.saturation_window"),
        ("chattering_limit", "safety.chattering_limit"),
        ("chattering_window", "safety.chattering_window"),
        ("stop_mode", "safety.stop_mode"),
        ("ramp_time", "safety.ramp_time"),
    )

    @classmethod
    def stack(cls, members: Sequence[SafetySupervisor]) -> SafetySupervisor:
        """One supervisor that watches the runs of ``members`` as a batch, in order.

        The thresholds become (B, n) arrays (a member without velocity limits, inertia or
        velocity bandwidth gets inf there, which means the same: no report, no cap, 1/dt). The
        members are not modified; :meth:`reset` the stacked supervisor before a run.

        Raises:
            ConfigError: members of another class, other joints, or a different interaction or
                saturation time, saturation window, chattering limit or window, stop mode or
                ramp time (these size the counters or are not per run: run such members in
                separate batches).
        """
        from exopin.control.base import check_members, same_option

        members = check_members(members, cls)
        same_option(members, "joint_names", "safety joint names")
        for attribute, what in cls._SHARED:
            same_option(members, attribute, what)
        first = members[0]
        new = object.__new__(cls)
        new.joint_names = first.joint_names
        n = len(first.joint_names)

        def rows(attribute, fill=None):
            values = [getattr(m, attribute) for m in members]
            if fill is not None and all(v is None for v in values):
                return None
            return np.stack([np.full(n, fill) if v is None else v for v in values]).astype(float)

        for attribute in ("tau_e_limit", "rom_lower", "rom_upper", "effort_limit", "damping"):
            setattr(new, attribute, rows(attribute))
        for attribute in ("velocity_limit", "inertia", "velocity_bandwidth"):
            setattr(new, attribute, rows(attribute, np.inf))
        for attribute, _ in cls._SHARED:
            setattr(new, attribute, getattr(first, attribute))
        new.damping_applied = new.damping.copy()
        new.batch = len(members)
        new._lead = (new.batch,)
        new._warned_dt = None
        new._clear()
        return new

    # ------------------------------------------------------------------ per-run results

    @property
    def stopped(self) -> bool | np.ndarray:
        """Whether the run was stopped (a (B,) bool array for a batch)."""
        if self.batch is None:
            return bool(self._stopped[0])
        return self._stopped.copy()

    @property
    def stop_time(self) -> float | np.ndarray:
        """The stop's time [s], NaN if none (a (B,) array for a batch)."""
        if self.batch is None:
            return float(self._stop_time[0])
        return self._stop_time[:, 0].copy()

    @property
    def events(self) -> list[SafetyEvent] | list[list[SafetyEvent]]:
        """The events of the last run (for a batch: one list per run)."""
        return self._events[0] if self.batch is None else self._events

    def event_dicts(self) -> list[dict[str, object]] | list[list[dict[str, object]]]:
        """The events of the last run, as JSON-friendly dicts (for a batch: one list per run)."""
        lists = [[e.as_dict() for e in events] for events in self._events]
        return lists[0] if self.batch is None else lists

    def _clear(self) -> None:
        """No stop, no event (B runs of them for a batch)."""
        runs = 1 if self.batch is None else self.batch
        self._events: list[list[SafetyEvent]] = [[] for _ in range(runs)]
        self._stopped = np.zeros(runs, dtype=bool)
        self._stop_time = np.full(self._lead + (1,), np.nan)  # (1,) or (B, 1)
        self._t_stop = np.nan  # one run: the stop time as a Python float
        self._live = np.ones(self._lead + (1,), dtype=bool)  # not stopped
        self._dead = np.zeros(self._lead + (1,), dtype=bool)  # stopped
        self._any_stopped = False
        self._n_stopped = 0

    # ------------------------------------------------------------------ the run

    def damping_cap(self, dt: float) -> np.ndarray:
        """The largest damping-mode B_j that stays clear of ringing [N·m·s/rad] (inf: no cap).

        κ·min(ω_j, 1/dt)·I_j with κ = :data:`DAMPING_BANDWIDTH_FRACTION`: B_j/I_j, the rate at
        which the stopped joint's velocity decays, a quarter of the velocity estimate's bandwidth
        (B_j·dt/I_j ≤ κ, far from the flip at 1). Shape (n,) for one run, (B, n) for a batch.
        """
        shape = self._lead + (len(self.joint_names),)
        if self.inertia is None:
            return np.full(shape, np.inf)
        bandwidth = np.full(shape, 1.0 / dt)
        if self.velocity_bandwidth is not None:
            bandwidth = np.minimum(bandwidth, self.velocity_bandwidth)
        return DAMPING_BANDWIDTH_FRACTION * bandwidth * self.inertia

    def reset(self, dt: float) -> None:
        """Clear the counters and events before a run with control period dt [s]."""
        n = len(self.joint_names)
        shape = self._lead + (n,)  # (n,) or (B, n)
        self.dt = float(dt)
        # Ticks a condition must hold: ⌈t/dt⌉ (at least 1), with a guard against rounding.
        self._hold_e = max(1, int(np.ceil(self.tau_e_time / dt - 1e-9)))
        sat = self.saturation_time
        self._hold_sat = np.inf if not np.isfinite(sat) else max(1, int(np.ceil(sat / dt - 1e-9)))
        self._count_e = np.zeros(shape)
        # The saturation window: a ring of the last W ticks' flags and the count of True in it
        # (one ring index for every run: a run's ring is all zeros while it does not count, and
        # then where the window starts does not matter).
        window = 1  # no saturation check: no window to keep
        if np.isfinite(sat):
            window = max(self._hold_sat, int(np.ceil(self.saturation_window / dt - 1e-9)))
        self._sat_ring = np.zeros((window,) + shape, dtype=np.int64)
        self._sat_index = 0
        self._count_sat = np.zeros(shape, dtype=np.int64)
        self._counting = False
        # One comparison per tick of the stacked rows [|τ_e|, |τ_cmd|, |θ − mid|, |θ̂̇|] against
        # [τ̄_e, the effort limit (≥ as >: its next float down), half the range, θ̇_max].
        lo, hi = self.rom_lower, self.rom_upper
        finite = np.isfinite(lo) & np.isfinite(hi)
        self._mid = 0.5 * (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0))
        half = np.where(finite, 0.5 * (hi - lo), np.inf)
        vel = np.full(shape, np.inf) if self.velocity_limit is None else self.velocity_limit
        limit = np.nextafter(self.effort_limit, 0.0)
        self._thresholds = np.array([self.tau_e_limit, limit, half, vel], dtype=float)
        self._rows = np.zeros((4,) + shape)
        self._flags = np.zeros((4,) + shape, dtype=bool)
        # The chattering watch: the raw commands of one block (row 0: the last of the previous
        # block, zero before the run), their |Δτ| sums per block in a ring of CHATTERING_BLOCKS.
        block = max(1, int(round(self.chattering_window / dt / CHATTERING_BLOCKS)))
        span = CHATTERING_BLOCKS * block * dt  # the window as the blocks cover it [s]
        self._chat_span = span
        self._block = np.zeros((block + 1,) + shape)
        self._clipped = np.zeros((block + 1,) + shape)
        self._deltas = np.zeros((block,) + shape)
        self._partial = np.zeros((block,) + shape)  # running sums: the block's Σ in tick order
        self._block_sums = np.zeros((CHATTERING_BLOCKS,) + shape)
        self._block_ring = 0
        self._window_sum = np.zeros(shape)
        self._neg_limit = -self.effort_limit
        self._chat_flags = np.zeros(shape, dtype=bool)
        self._block_last = block
        self._chat_threshold = self.chattering_limit * self.effort_limit * span  # Σ|Δτ| [N·m]
        self._block_index = 1 if np.isfinite(self.chattering_limit) else -1
        self._out = np.zeros(shape)
        self._tau_stop = np.zeros(shape)
        self._frac = np.zeros(self._lead + (1,))
        self._clear()
        cap = self.damping_cap(dt)
        self.damping_applied = np.minimum(self.damping, cap)
        capped = self.damping > cap
        if capped.any() and self._warned_dt != dt:
            self._warned_dt = float(dt)
            damping, caps, hits = self._runs(self.damping, cap, capped)
            joints = ", ".join(
                ("" if self.batch is None else f"run {b}: ")
                + f"{self.joint_names[j]} {damping[b, j]:g} > {caps[b, j]:.3g}"
                for b, j in zip(*np.nonzero(hits), strict=True)
            )
            warnings.warn(
                f"safety.damping too high for the joint's inertia ({joints} N·m·s/rad): the "
                "damping stop would ring, so it uses the cap κ·ω·I instead; set safety.damping "
                "at or below the cap for these joints to silence this",
                UserWarning,
                stacklevel=2,
            )

    def _runs(self, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
        """Views of (..., n) arrays with the runs' axis before the joints: (..., 1, n) for one run.

        Made on demand (the rare path), so that they are views of the state after a copy too.
        """
        if self.batch is not None:
            return arrays
        return tuple(np.asarray(a)[..., None, :] for a in arrays)

    def _stop(self, b: int, kind: str, j: int, t: float, value: float, tau_cmd: np.ndarray) -> None:
        """Stop run b (not yet stopped) at t: its event, its stop torque; it no longer counts."""
        self._events[b].append(SafetyEvent(kind, self.joint_names[j], float(t), True, value))
        self._stopped[b] = True
        self._live[b] = False
        self._dead[b] = True
        self._stop_time[b] = t
        self._t_stop = float(t)
        tau_stop, tau_cmd, thresholds, chat_threshold, count_e, count_sat, ring = self._runs(
            self._tau_stop,
            tau_cmd,
            self._thresholds,
            self._chat_threshold,
            self._count_e,
            self._count_sat,
            self._sat_ring,
        )
        tau_stop[b] = tau_cmd[b]
        # A stopped run watches only its velocity: its counters empty, its other thresholds inf.
        thresholds[:3, b] = np.inf
        chat_threshold[b] = np.inf
        count_e[b] = 0.0
        count_sat[b] = 0
        ring[:, b] = 0
        self._any_stopped = True
        self._n_stopped += 1
        if self._n_stopped == len(self._stopped):
            self._block_index = -1  # the chattering watch ends with the controller's torque

    def step(
        self, t: float, q: np.ndarray, qd: np.ndarray, tau_e: np.ndarray, tau_cmd: np.ndarray
    ) -> np.ndarray:
        """Check one tick and return the torque to command [N·m] (``tau_cmd`` unless stopped).

        Every array is (n,) for one run, (B, n) for a batch: the rows of the stopped runs are
        their stop torque, the others ``tau_cmd``'s (``tau_cmd`` itself while no run has
        stopped; otherwise an array the supervisor owns: copy it to keep it).

        Args:
            t: time [s] (shared by the runs of a batch).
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
        if not self._any_stopped:
            return tau_cmd
        out = self._out
        if self._n_stopped == 1 == len(self._stopped):  # one run (a batch of one): it stopped
            if self.stop_mode == "ramp":
                rt = self.ramp_time
                fraction = 1.0 - (t - self._t_stop) / rt if rt > 0 else 0.0
                np.multiply(self._tau_stop, max(fraction, 0.0), out=out)
            else:
                np.multiply(qd, self.damping_applied, out=out)
                np.negative(out, out=out)
            return out
        # A batch: the same arithmetic on the stopped rows only (the others get tau_cmd).
        dead = self._dead
        if self.stop_mode == "ramp":
            frac = self._frac
            if self.ramp_time > 0:
                np.subtract(t, self._stop_time, out=frac)  # NaN on the running rows: unused
                np.divide(frac, self.ramp_time, out=frac)
                np.subtract(1.0, frac, out=frac)
                np.maximum(frac, 0.0, out=frac)
            np.multiply(self._tau_stop, frac, out=out, where=dead)
        else:
            np.multiply(qd, self.damping_applied, out=out, where=dead)
            np.negative(out, out=out, where=dead)
        if self._n_stopped < len(self._stopped):
            np.copyto(out, tau_cmd, where=self._live)
        return out

    def _check(self, t, q, qd, tau_e, tau_cmd) -> None:
        """Count the held conditions, stop if one has held long enough, report fast joints.

        The counting is vectorised over the runs of a batch (a stopped run has no flags and
        empty counters, so it stays at zero); the stops and events are per run.
        """
        flags = self._flags
        count_e, count_sat = self._count_e, self._count_sat
        count_e += 1.0
        count_e *= flags[0]
        # The saturation window: the oldest tick leaves, this one enters.
        ring, k = self._sat_ring, self._sat_index
        count_sat -= ring[k]
        ring[k] = flags[1]
        count_sat += ring[k]
        self._sat_index = k + 1 if k + 1 < len(ring) else 0
        hold_e, hold_sat = self._hold_e, self._hold_sat
        if count_e.max() >= hold_e or flags[2].any() or count_sat.max() >= hold_sat:
            self._stops(t, q, tau_e, tau_cmd)
        self._counting = bool(np.count_nonzero(count_e) or np.count_nonzero(count_sat))
        if np.count_nonzero(flags[3]):  # reported once per joint: its threshold becomes inf
            qd, fast, thresholds = self._runs(qd, flags[3], self._thresholds[3])
            for b, j in zip(*np.nonzero(fast), strict=True):
                self._events[b].append(
                    SafetyEvent(
                        "velocity_limit", self.joint_names[j], float(t), False, float(qd[b, j])
                    )
                )
                thresholds[b, j] = np.inf

    def _stops(self, t, q, tau_e, tau_cmd) -> None:
        """Stop the runs in which a condition has held long enough (the first that holds)."""
        count_e, count_sat, flags, rows, thresholds, tau_e, q, tau_cmd_runs = self._runs(
            self._count_e, self._count_sat, self._flags, self._rows, self._thresholds, tau_e, q,
            tau_cmd,
        )  # fmt: skip
        hold_e, hold_sat = self._hold_e, self._hold_sat
        hit = (count_e >= hold_e).any(axis=-1)
        hit |= flags[2].any(axis=-1)
        hit |= (count_sat >= hold_sat).any(axis=-1)
        for b in np.flatnonzero(hit).tolist():
            if count_e[b].max() >= hold_e:
                j = int(np.argmax(count_e[b]))
                self._stop(b, "interaction", j, t, float(tau_e[b, j]), tau_cmd)
            elif flags[2, b].any():
                j = int(np.argmax(rows[2, b] - thresholds[2, b]))
                self._stop(b, "range_of_motion", j, t, float(q[b, j]), tau_cmd)
            else:
                j = int(np.argmax(count_sat[b]))
                self._stop(b, "saturation", j, t, float(tau_cmd_runs[b, j]), tau_cmd)

    def _chattering(self, t: float, tau_cmd: np.ndarray) -> None:
        """End a block of the chattering watch: Σ|Δτ| of the saturated command; stop if high."""
        clipped, deltas, partial = self._clipped, self._deltas, self._partial
        np.minimum(self._block, self.effort_limit, out=clipped)
        np.maximum(clipped, self._neg_limit, out=clipped)
        np.subtract(clipped[1:], clipped[:-1], out=deltas)
        np.abs(deltas, out=deltas)
        total, r = self._window_sum, self._block_ring
        oldest = self._block_sums[r]
        total -= oldest  # the running Σ|Δτ| of the window [N·m]: the oldest block leaves...
        # The block's Σ in tick order (accumulate is sequential for every shape, whereas a
        # reduction may sum pairwise when the runs and joints are few: rows would differ).
        np.add.accumulate(deltas, axis=0, out=partial)
        oldest[...] = partial[-1]
        total += oldest  # ...and this one enters
        self._block_ring = r + 1 if r + 1 < CHATTERING_BLOCKS else 0
        self._block[0] = self._block[-1]
        self._block_index = 1
        if np.count_nonzero(np.greater(total, self._chat_threshold, out=self._chat_flags)):
            totals, thresholds, flags = self._runs(total, self._chat_threshold, self._chat_flags)
            for b in np.flatnonzero(flags.any(axis=-1)).tolist():
                j = int(np.argmax(totals[b] / thresholds[b]))
                value = float(totals[b, j] / self._chat_span)
                self._stop(b, "chattering", j, t, value, tau_cmd)
