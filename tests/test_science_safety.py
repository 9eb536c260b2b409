r"""The safety supervisor's counting, windows, reports and stop torques on hand-made signals.

Written for the mutants of ``exopin.control.supervisor`` the older tests let through
(``docs/mutation.md``): the saturation window's exact length, the interaction count across joints,
which joint a range-of-motion stop names, the torque of the ramp stop over time, and the damping
cap's warning when only some joints are capped. Every expected tick is derived in the test's
docstring from the rule in the module docstring (N = ⌈t/dt⌉ ticks, W = ⌈t_win/dt⌉).
"""

from __future__ import annotations

import numpy as np
import pytest

from exopin.control.supervisor import SafetySupervisor

DT = 1e-3
LIMIT = 10.0


def _supervisor(n=1, **kwargs):
    options = {
        "tau_e_limit": np.inf,
        "tau_e_time": 0.1,
        "rom_lower": -np.inf,
        "rom_upper": np.inf,
        "saturation_time": 0.2,
        "effort_limit": LIMIT,
        "stop_mode": "ramp",
        "ramp_time": 0.0,
        "chattering_limit": np.inf,
    }
    options.update(kwargs)
    sup = SafetySupervisor(tuple(f"j{i}" for i in range(n)), **options)
    sup.reset(DT)
    return sup


def _first_stop(sup, n, commands=None, tau_e=None, q=None):
    """Feed per-tick arrays (ticks, n); return the tick of the first stop, or None."""
    ticks = len(next(a for a in (commands, tau_e, q) if a is not None))
    zero = np.zeros(n)
    for k in range(ticks):
        sup.step(
            k * DT,
            zero if q is None else q[k],
            zero,
            zero if tau_e is None else tau_e[k],
            zero if commands is None else commands[k],
        )
        if sup.stopped:
            return k
    return None


def test_the_saturation_window_holds_exactly_t_win_over_dt_ticks():
    """t_sat = 0.2 s (N = 200), t_win = 0.5 s (W = 500): two 100-tick bursts at the limit.

    Bursts on ticks 0–99 and 400–499: at tick 499 the last 500 ticks (0–499) hold 200 saturated
    ticks, so the stop fires there. Bursts on 0–99 and 401–500: at tick 500 the window is 1–500
    and holds 99 + 100 = 199 (tick 0 has left), and the count never reaches 200: no stop. A
    window one tick longer (501) would stop the second case at tick 500.
    """

    def bursts(second_start):
        c = np.zeros((1200, 1))
        c[0:100] = LIMIT
        c[second_start : second_start + 100] = LIMIT
        return c

    assert _first_stop(_supervisor(saturation_window=0.5), 1, commands=bursts(400)) == 499
    assert _first_stop(_supervisor(saturation_window=0.5), 1, commands=bursts(401)) is None


def test_an_interaction_count_restarts_after_a_gap_when_only_one_of_several_joints_counted():
    """t_e = 0.1 s (N = 100) on joint 0 of two; joint 1 never pushes.

    Two pushes of 60 ticks above the limit separated by 20 ticks below: neither holds for 100
    ticks in a row, so nothing stops. (A count that survived the gap would reach 100 during the
    second push and stop at its 40th tick.) A third push of 100 ticks stops at its 100th tick.
    """
    tau_e = np.zeros((400, 2))
    tau_e[0:60, 0] = 50.0
    tau_e[80:140, 0] = 50.0
    assert _first_stop(_supervisor(2, tau_e_limit=30.0), 2, tau_e=tau_e) is None
    tau_e[200:300, 0] = 50.0
    assert _first_stop(_supervisor(2, tau_e_limit=30.0), 2, tau_e=tau_e) == 299


def test_a_range_of_motion_stop_names_the_joint_outside_its_range_not_the_busiest_one():
    """Joint 1 leaves its range [−1, 1] rad at tick 5 while joint 0 commands far more torque."""
    q = np.zeros((10, 2))
    q[5:, 1] = 1.2
    commands = np.tile([9.0, 0.0], (10, 1))  # below the effort limit: no saturation
    sup = _supervisor(2, rom_lower=-1.0, rom_upper=1.0)
    assert _first_stop(sup, 2, commands=commands, q=q) == 5
    event = sup.events[0]
    assert (event.kind, event.joint, event.value) == ("range_of_motion", "j1", 1.2)


def test_the_ramp_stop_falls_linearly_from_the_stop_torque_to_zero_over_the_ramp_time():
    """Ramp over t_ramp = 0.1 s from a stop at t_s = 0.199 s (saturated from tick 0, N = 200).

    τ(t) = τ_s (1 − (t − t_s)/t_ramp) for t_s ≤ t ≤ t_s + t_ramp, then 0: τ_s at the stop tick,
    τ_s/2 fifty ticks later, 0 from a hundred ticks on.
    """
    sup = _supervisor(ramp_time=0.1, saturation_window=0.2)
    out = {}
    for k in range(400):
        tau = sup.step(k * DT, np.zeros(1), np.zeros(1), np.zeros(1), np.array([LIMIT]))
        out[k] = float(tau[0])
    assert sup.stop_time == pytest.approx(0.199, abs=1e-12)  # 199 ticks of 1 ms, float rounding
    # rel 1e-9: (t − t_s)/t_ramp of ticks ~0.2 s apart carries ~1e-16/1e-4 ≈ 1e-12 of rounding
    assert out[199] == pytest.approx(LIMIT, rel=1e-9)
    assert out[249] == pytest.approx(LIMIT / 2, rel=1e-9)
    assert out[274] == pytest.approx(LIMIT / 4, rel=1e-9)
    assert out[299] == pytest.approx(0.0, abs=1e-9)
    assert out[350] == 0.0


def test_the_damping_cap_warns_when_only_some_joints_are_capped():
    """Cap κ·min(ω, 1/dt)·I = 0.25 · 200 · I: 0.5 N·m·s/rad for I = 0.01, 50 for I = 1."""
    with pytest.warns(UserWarning, match=r"j0 20 > 0\.5"):
        sup = SafetySupervisor(
            ("j0", "j1"), tau_e_limit=np.inf, tau_e_time=0.1, rom_lower=-np.inf,
            rom_upper=np.inf, saturation_time=0.2, effort_limit=LIMIT, damping=20.0,
            inertia=(0.01, 1.0), velocity_bandwidth=200.0,
        )  # fmt: skip
        sup.reset(DT)
    np.testing.assert_allclose(sup.damping_applied, [0.5, 20.0], rtol=1e-12)  # 3 float products


def test_a_zero_interaction_time_stops_at_the_first_tick_over_the_limit_and_not_before():
    """t_e = 0 holds for one tick (N = max(1, ⌈0⌉) = 1): a saturated command with no interaction
    at all starts the supervisor's counting, yet no interaction stop may come of it."""
    commands = np.full((50, 1), LIMIT)  # saturated from tick 0: the counting path runs
    sup = _supervisor(tau_e_limit=30.0, tau_e_time=0.0, saturation_time=1.0, saturation_window=1.0)
    assert _first_stop(sup, 1, commands=commands) is None
    tau_e = np.zeros((50, 1))
    tau_e[20] = 31.0
    sup = _supervisor(tau_e_limit=30.0, tau_e_time=0.0)
    assert _first_stop(sup, 1, tau_e=tau_e) == 20 and sup.events[0].kind == "interaction"


def test_a_command_exactly_at_a_sub_newton_metre_limit_counts_as_saturated():
    """An effort limit of 0.5 N·m (a small drive) and a command held exactly at it: saturated
    from tick 0, so with t_sat = 0.2 s (N = 200) the stop comes at tick 199."""
    commands = np.full((400, 1), 0.5)
    sup = _supervisor(effort_limit=0.5, saturation_window=0.2)
    assert _first_stop(sup, 1, commands=commands) == 199


def test_a_chattering_window_shorter_than_ten_ticks_still_watches_in_one_tick_blocks():
    """t_c = 2 ms: a tenth of it rounds to 0 ticks, so the blocks are one tick (at least one)
    and the window spans 10 ticks = 0.01 s; with c = 100 the threshold is c·L·0.01 s = 10 N·m of
    Σ|Δτ|, and a command swinging between ±L every tick adds 2L = 20 N·m a tick: it stops."""
    commands = LIMIT * (-1.0) ** np.arange(100)[:, None]
    sup = _supervisor(chattering_limit=100.0, chattering_window=0.002, saturation_time=np.inf)
    stop = _first_stop(sup, 1, commands=commands)
    assert stop is not None and sup.events[0].kind == "chattering"


def test_the_chattering_window_forgets_a_burst_once_it_has_slid_past():
    """Blocks of 20 ticks, a window of 10 blocks (t_c = 0.2 s); the threshold is c·L·t_c =
    100·10·0.2 = 200 N·m of Σ|Δτ|. Two bursts of 6 flips between ±L (Σ|Δτ| = 6·20 = 120 N·m
    each, below 200 alone) 400 ticks (20 blocks) apart: the window never holds both, so nothing
    stops; the same bursts 100 ticks apart (inside one window: 240 N·m) do stop."""

    def bursts(gap):
        c = np.zeros((700, 1))
        for start in (5, 5 + gap):
            c[start : start + 6] = LIMIT * (-1.0) ** np.arange(6)[:, None]
        return c

    options = {"chattering_limit": 100.0, "chattering_window": 0.2, "saturation_time": np.inf}
    assert _first_stop(_supervisor(**options), 1, commands=bursts(400)) is None
    sup = _supervisor(**options)
    assert _first_stop(sup, 1, commands=bursts(100)) is not None
    assert sup.events[0].kind == "chattering"
