"""Fair tuning: the rule, the search spaces, the objective, the optimiser loop, the tuned file."""

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from exopin.control import ASMCGains, ASTSMGains, CTCGains, SMCGains
from exopin.errors import ConfigError
from exopin.io.config import DEFAULT_CONFIG, load_config
from exopin.scenario import build_robot, gains_for
from exopin.scenario.gains import ABSOLUTE_KEYS
from exopin.simulation.metrics import METRIC_KEYS
from exopin.studies import Objective, RunResult
from exopin.studies.tuning import (
    RULE_GAINS,
    SEARCH_SPACES,
    TUNED_VARIANT,
    TuningSettings,
    gains_table,
    tune_controller,
    tuned_config_text,
)

CLASSES = {"asmc": ASMCGains, "smc": SMCGains, "ctc": CTCGains, "astsm": ASTSMGains}
TUNED_FILE = Path(DEFAULT_CONFIG).parent / "tuned_gains.toml"


@pytest.fixture(scope="module")
def robot():
    return build_robot(load_config())


def _as_gains(name, table, robot):
    config = load_config()
    config["controllers"] = {name: table}
    return gains_for(name, config, robot)


def _assert_same_gains(a, b, rtol=1e-12):
    for f in dataclasses.fields(a):
        if not f.init:
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(y, str) or y is None:
            assert x == y, f.name
        else:
            np.testing.assert_allclose(np.asarray(x, float), np.asarray(y, float), rtol=rtol)


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_rule_is_the_gains_classes_defaults(name, robot):
    """Multipliers of 1 give the documented ω_c rule, not whatever the config ships (the class
    defaults are the rule on the shipped leg, printed to 5 significant digits: rtol 1e-4;
    measured 7.4e-5 for ASMC, 2.5e-5 for ASTSM, exact for CTC and SMC)."""
    _assert_same_gains(_as_gains(name, RULE_GAINS[name], robot), CLASSES[name](), rtol=1e-4)


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_search_space_is_comparable_and_names_real_gains(name):
    space = SEARCH_SPACES[name]
    assert 2 <= len(space) <= 4
    fields = {f.name for f in dataclasses.fields(CLASSES[name]) if f.init}
    keys = [k for g in space for k in g.keys]
    assert set(keys) <= fields and len(keys) == len(set(keys))  # each gain in one group at most
    assert all((g.low, g.high) == (0.25, 4.0) for g in space)
    assert TUNED_VARIANT[name].removeprefix("imp-") == name


def test_gains_table_holds_the_rounded_multipliers_of_each_group():
    table = gains_table("asmc", {"Gamma": 2.0, "rho": 0.5})
    assert table == {"Gamma": 2.0, "lambda1": 1.0, "lambda2": 1.0, "rho": 0.5, "phi": 1.0}
    assert gains_table("astsm", {"alpha": 4.0})["alpha_min"] == 4.0  # both keys of the group
    assert gains_table("ctc", {}) == RULE_GAINS["ctc"] == {"Kp": 1.0, "Kv": 1.0}
    assert gains_table("ctc", {"Kp": 1.23456})["Kp"] == 1.23  # 3 significant digits
    with pytest.raises(ConfigError, match="unknown inner controller"):
        gains_table("pid", {})


def test_multipliers_scale_the_rule_and_keep_joint_ratios(robot):
    rule = _as_gains("asmc", RULE_GAINS["asmc"], robot)
    doubled = _as_gains("asmc", gains_table("asmc", {"Gamma": 2.0, "rho": 0.5}), robot)
    # multiplying by 2 and 0.5 is exact in binary (measured exact); 1e-15 ≈ 5 ulp of slack
    np.testing.assert_allclose(np.divide(doubled.Gamma, rule.Gamma), 2.0, rtol=1e-15)
    np.testing.assert_allclose(np.divide(doubled.rho, rule.rho), 0.5, rtol=1e-15)
    assert (doubled.lambda1, doubled.phi) == (rule.lambda1, rule.phi)
    ctc = _as_gains("ctc", gains_table("ctc", {"Kp": 1.23456}), robot)
    assert ctc.Kp == pytest.approx(625.0 * 1.23, rel=1e-15)  # one product: measured exact


def _result(error, tau_e, tau, tv, saturation=0.0, diverged=False):
    m = {k: [0.0, 0.0, 0.0] for k in METRIC_KEYS}
    m.update(
        rms_error_steady_deg=[error, 2 * error, 3 * error],
        interaction_rms_nm=[tau_e] * 3,
        torque_rms_nm=[tau] * 3,
        chattering=[tv] * 3,
        saturation_fraction=[0.0, saturation, 0.0],
    )
    if diverged:
        m = {k: [math.nan] * 3 for k in METRIC_KEYS}
    return RunResult(0, "natural", "imp-ctc", diverged, 1.0 if diverged else None, m)


def test_objective_closed_form_and_penalties():
    o = Objective()
    # closed forms of a few exact terms each: pytest.approx's default rel 1e-6 is rounding
    # slack; a wrong weight or penalty moves a cost by ≥ 0.5
    plain = _result(0.5, 10.0, 50.0, 1e4)
    assert o.run_cost(plain) == pytest.approx(1.0 + 0.5 + 0.5 + 1.0)  # mean error 1.0 deg
    assert o.run_cost(_result(0.5, 10.0, 50.0, 1e4, saturation=0.02)) == pytest.approx(13.0)
    assert o.run_cost(_result(0.5, 10.0, 50.0, 1e4, saturation=0.005)) == pytest.approx(3.0)
    assert o.run_cost(_result(0, 0, 0, 0, diverged=True)) == o.divergence_penalty
    assert o.cost([plain, _result(0, 0, 0, 0, diverged=True)]) == pytest.approx(51.5)
    assert o.summary([plain, _result(0, 0, 0, 0, diverged=True)])["diverged"] == 1.0


@pytest.fixture(scope="module")
def tiny_tuning():
    config = load_config(None, {"scenario.duration": 0.4})
    settings = TuningSettings(
        trials=4,
        train_samples=1,
        test_samples=1,
        train_duration=0.4,
        trajectories=("natural",),
        seed=5,
        startup_trials=2,
    )
    return config, settings, tune_controller("ctc", config, settings)


def test_tuning_is_seeded_starts_from_the_rule_and_keeps_the_best(tiny_tuning):
    config, settings, t = tiny_tuning
    assert [h["trial"] for h in t.history] == [0, 1, 2, 3]
    assert t.history[0]["multipliers"] == {"Kp": 1.0, "Kv": 1.0}
    assert t.train_rule == t.history[0]["cost"]
    assert t.train_tuned == min(h["cost"] for h in t.history) <= t.train_rule
    best = min(t.history, key=lambda h: h["cost"])
    assert t.gains == gains_table("ctc", best["multipliers"])
    # inside the search space's bounds (the 0.25 and 4 of SEARCH_SPACES)
    assert all(0.25 <= m <= 4.0 for h in t.history for m in h["multipliers"].values())
    assert t.simulations == 4 * 1 * 1
    again = tune_controller("ctc", config, settings)
    assert again.history == t.history and again.test_tuned == t.test_tuned  # bit for bit


def test_tuned_config_is_read_by_the_simulator(tiny_tuning, tmp_path, robot):
    _, settings, t = tiny_tuning
    path = tmp_path / "tuned.toml"
    path.write_text(tuned_config_text([t], settings, Objective()))
    gains = gains_for("ctc", load_config(path), robot)
    # the file holds multipliers of the rule K_p = ω_c², K_v = 2ω_c (ω_c = 25 rad/s)
    assert (gains.Kp, gains.Kv) == (625.0 * t.gains["Kp"], 50.0 * t.gains["Kv"])


def test_shipped_tuned_gains_are_the_rule_scaled_within_the_space(robot):
    """Each shipped table is one in-range multiplier per group (plus ASMC's scale-free keys)."""
    shipped = tomllib.loads(TUNED_FILE.read_text())["controllers"]
    assert set(shipped) == set(SEARCH_SPACES)
    for name, table in shipped.items():
        multipliers = {group.name: table[group.keys[0]] for group in SEARCH_SPACES[name]}
        for group in SEARCH_SPACES[name]:
            assert group.low <= multipliers[group.name] <= group.high
        absolute = {k: v for k, v in table.items() if k in ABSOLUTE_KEYS[name]}
        assert table == {**absolute, **gains_table(name, multipliers)}
        _as_gains(name, table, robot)  # valid gains
