"""The batched closed loop: every run of a batch is, bit for bit, the same run alone.

:func:`exopin.simulation.loop.run_batch` advances B runs in one loop over time with every stage on
(B, n) arrays; :func:`exopin.simulation.loop.run` is its batch of one. These tests build batches
whose members differ in everything that is drawn or chosen per run (the sampled plant, patient,
disturbance and noise, the gains), including members that are stopped by the supervisor, that
saturate and that diverge while their neighbours go on, and compare each member's log with the
same run alone with ``assert_array_equal`` (no tolerance: the loop is element-wise per run). The
study tests check that the journal's results do not depend on the batch size or the workers.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from exopin.control.base import Controller, RowByRow
from exopin.control.batch import MixedBatch, stack_controllers
from exopin.errors import ConfigError, SimulationDiverged
from exopin.io.config import load_config
from exopin.model.plant import Plant
from exopin.model.uncertainty import perturb_model
from exopin.scenario import CONTROLLER_NAMES, build_robot
from exopin.simulation.comparison import assemble_run, run_controllers
from exopin.simulation.loop import SIGNALS, run, run_batch
from exopin.studies import Study, run_study
from exopin.studies.executor import PoolBackend
from exopin.studies.montecarlo import run_specs
from exopin.studies.runs import batches, evaluate_batch, evaluate_run
from exopin.studies.sampling import draw_samples

DURATION = 0.6  # s: past the smooth start (0.5 s) and long enough for several safety windows


def _config(**overrides):
    base = {"scenario.duration": DURATION}
    base.update(overrides)
    return load_config(None, base)


def _members(name, configs):
    return [assemble_run(c, name) for c in configs]


def _seeded(config, seeds, **per_seed):
    """One configuration per seed (another plant, patient, disturbance and noise each)."""
    out = []
    for i, seed in enumerate(seeds):
        c = copy.deepcopy(config)
        c["scenario"]["seed"] = seed
        for dotted, values in per_seed.items():
            section, _, key = dotted.partition(".")
            c.setdefault(section, {})[key] = values[i]
        out.append(c)
    return out


def _assert_same_log(alone, batched, where):
    for name in SIGNALS:
        np.testing.assert_array_equal(getattr(batched, name), getattr(alone, name), err_msg=where)
    assert batched.extra.keys() == alone.extra.keys(), where
    for key, value in alone.extra.items():
        np.testing.assert_array_equal(batched.extra[key], value, err_msg=f"{where} {key}")
    assert batched.events == alone.events, where
    assert batched.controller == alone.controller


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_every_run_of_a_batch_of_sampled_worlds_is_bit_identical_to_the_run_alone(name):
    configs = _seeded(_config(), (1, 2, 3, 4))
    members = _members(name, configs)
    logs = run_batch([w for w, _ in members], [c for _, c in members])
    for b, config in enumerate(configs):
        _assert_same_log(run(*assemble_run(config, name)), logs[b], f"{name} run {b}")
    # the members differ (another plant and patient each): not one run copied four times
    assert not np.array_equal(logs[0].tau, logs[1].tau)


def test_members_with_different_gains_batch_and_stay_bit_identical():
    configs = _seeded(_config(), (1, 1, 1), **{"controllers.asmc": [{}, {}, {}]})
    for c, gamma in zip(configs, (0.5, 1.0, 2.0), strict=True):
        c["controllers"]["asmc"] = {**c["controllers"]["asmc"], "Gamma": gamma}
    members = _members("imp-asmc", configs)
    logs = run_batch([w for w, _ in members], [c for _, c in members])
    for b, config in enumerate(configs):
        _assert_same_log(run(*assemble_run(config, "imp-asmc")), logs[b], f"gain set {b}")
    assert not np.array_equal(logs[0].tau, logs[2].tau)


def test_a_stopped_a_saturating_and_a_diverging_member_do_not_disturb_their_neighbours():
    """Stopped, saturating and diverging members next to a quiet one.

    Run 0 is stopped by the supervisor (interaction limit far below the cuff torque), run 1
    saturates (sliding gain ×50), run 2 diverges (a divergence limit of 0.46 rad: ‖θ‖ starts at
    0.40 and the gait reaches 0.50 at 0.11 s), run 3 is the default. Each is reported as alone;
    the diverged one as the same exception.
    """
    base = _config()
    quiet = _config()
    stopped = _config(**{"safety.interaction_limit": 0.5})
    diverging = _config(**{"scenario.divergence_limit_rad": 0.46})
    saturating = _config(**{"controllers.asmc.Gamma": 50.0})
    configs = [stopped, saturating, diverging, quiet]
    members = _members("imp-asmc", configs)
    logs = run_batch([w for w, _ in members], [c for _, c in members])
    assert isinstance(logs[2], SimulationDiverged)
    with pytest.raises(SimulationDiverged) as alone:
        run(*assemble_run(diverging, "imp-asmc"))
    assert str(logs[2]) == str(alone.value) and logs[2].time == alone.value.time
    assert 0.0 < logs[2].time < DURATION  # mid-run: the neighbours ran on after it
    for b in (0, 1, 3):
        _assert_same_log(run(*assemble_run(configs[b], "imp-asmc")), logs[b], f"run {b}")
    assert logs[0].stops and logs[0].stops[0]["kind"] == "interaction"
    assert np.any(np.abs(logs[1].tau) >= np.abs(logs[1].effort_limit) * (1 - 1e-12))
    assert not logs[3].stops and base["scenario"]["seed"] == configs[3]["scenario"]["seed"]


def test_a_comparison_batch_of_every_controller_equals_each_controller_alone():
    config = _config()
    logs = run_controllers(config, list(CONTROLLER_NAMES))
    for name, log in zip(CONTROLLER_NAMES, logs, strict=True):
        _assert_same_log(run(*assemble_run(config, name)), log, name)


def test_mixed_controllers_are_grouped_into_consecutive_stacks():
    config = _config()
    names = ["asmc", "asmc", "ctc", "imp-asmc", "imp-smc", "imp-smc"]
    controllers = [assemble_run(config, n)[1] for n in names]
    mixed = stack_controllers(controllers)
    assert isinstance(mixed, MixedBatch)
    assert [(s.start, s.stop) for s in mixed.slices] == [(0, 2), (2, 3), (3, 4), (4, 6)]
    single = stack_controllers(controllers[:2])
    assert not isinstance(single, MixedBatch) and single.batch == 2


class _Damper(Controller):
    """A user's controller written for one run only: τ = −K(θ − θ_r) − D(θ̇ − θ̇_r)."""

    name = "mine"
    log_signals = ("e",)

    def __init__(self, gain):
        self.gain, self.e = gain, None

    def reset(self, dt):
        self.e = None

    def step(self, m):
        self.e = m.q - m.q_ref
        return -self.gain * self.e - 0.1 * self.gain * (m.qd - m.qd_ref)


def test_a_controller_without_stack_runs_row_by_row_in_a_batch():
    configs = _seeded(_config(), (1, 2))
    worlds = [assemble_run(c, "ctc")[0] for c in configs]
    logs = run_batch(worlds, [_Damper(200.0), _Damper(400.0)])
    assert isinstance(_Damper.stack([_Damper(1.0)]), RowByRow)
    for b, config in enumerate(configs):
        alone = run(assemble_run(config, "ctc")[0], _Damper((200.0, 400.0)[b]))
        _assert_same_log(alone, logs[b], f"user controller {b}")
    # the logged signal is what the law used: τ = −K e − 0.1 K (θ̂̇ − θ̇_r), θ̂̇ the observer's ẑ2
    # (no stop, so the logged command is the law's); rtol 1e-12: the same few float operations
    log = logs[0]
    assert not log.stops
    law = -200.0 * log.extra["e"] - 20.0 * (log.z2 - log.qd_r)
    np.testing.assert_allclose(log.tau_cmd, law, rtol=1e-12, atol=1e-12)


def test_a_batch_refuses_worlds_of_another_structure():
    a = assemble_run(_config(), "asmc")
    b = assemble_run(_config(**{"scenario.duration": 0.3}), "asmc")
    with pytest.raises(ConfigError, match="time grid"):
        run_batch([a[0], b[0]], [a[1], b[1]])
    with pytest.raises(ConfigError, match="one controller per world"):
        run_batch([a[0]], [a[1], b[1]])


def test_the_stacked_plant_integrates_each_sampled_model_as_alone():
    robot = build_robot(_config())
    rng = np.random.default_rng(0)
    models = [perturb_model(robot.model, 0.2, rng).model for _ in range(5)]
    plants = [Plant(m) for m in models]
    q0, v0 = rng.normal(size=(5, 3)) * 0.3, rng.normal(size=(5, 3))
    stacked = Plant.stack(plants)
    stacked.reset(q0, v0)
    taus = rng.normal(size=(50, 5, 3)) * 20.0
    for k in range(50):
        stacked.step(taus[k])
    for b, plant in enumerate(plants):
        plant.reset(q0[b], v0[b])
        for k in range(50):
            plant.step(taus[k, b])
        np.testing.assert_array_equal(stacked.q[b], plant.q)
        np.testing.assert_array_equal(stacked.v[b], plant.v)
    # the models differ, and each row followed its own: swapping two models changes the rows
    swapped = Plant.stack([plants[1], plants[0]])
    swapped.reset(q0[:2], v0[:2])
    swapped.step(taus[0, :2])
    assert not np.array_equal(swapped.v[0], Plant.stack(plants[:1]).v[0])


def _study(config, samples=3):
    return Study(config, ("imp-asmc", "ctc"), samples=samples, seed=0, trajectories=("natural",))


def test_a_studys_results_do_not_depend_on_the_batch_size():
    config = _config(**{"scenario.duration": 0.3})
    by_size = {}
    for size in (1, 2, 32):
        result = run_study(_study(config), batch=size)
        by_size[size] = [(r.run_id, r.to_json()["metrics"], r.stop) for r in result.results]
    assert by_size[1] == by_size[2] == by_size[32]


def test_a_studys_results_do_not_depend_on_the_workers():
    config = _config(**{"scenario.duration": 0.3})
    inline = run_study(_study(config, 4), batch=3)
    with PoolBackend(2) as backend:
        pooled = run_study(_study(config, 4), backend=backend, batch=3)
    assert [r.to_json()["metrics"] for r in inline.results] == [
        r.to_json()["metrics"] for r in pooled.results
    ]


def test_batches_group_one_controller_on_one_trajectory_in_order():
    config = _config()
    samples = draw_samples(config, build_robot(config).joint_names, 0, 5)
    specs = run_specs(config, samples, ["asmc", "ctc"], ["natural", "second"])
    parts = batches(specs, 2)
    assert all(len({(s.trajectory, s.controller) for s in p}) == 1 for p in parts)
    assert sorted(s.run_id for p in parts for s in p) == sorted(s.run_id for s in specs)
    assert [len(p) for p in parts] == [2, 2, 1] * 4
    with pytest.raises(ConfigError, match="batch size"):
        batches(specs, 0)


def test_evaluate_batch_gives_each_specs_own_result():
    config = _config(**{"scenario.duration": 0.3})
    samples = draw_samples(config, build_robot(config).joint_names, 0, 3)
    specs = run_specs(config, samples, ["asmc"], ["natural"])
    together = evaluate_batch(specs)
    for spec, result in zip(specs, together, strict=True):
        alone = evaluate_run(spec)
        assert result.run_id == spec.run_id
        assert result.to_json()["metrics"] == alone.to_json()["metrics"]
