"""What exopin costs: per-step costs of each controller, closed loops against a bare Pinocchio loop.

The headline figure is the ratio of a full closed loop's cost per simulated second (controller,
observer, impedance loop, patient, sensors, RK4 plant at 1 ms, logging) to that of a *bare
reference loop* measured in the same process: Pinocchio's ABA integrated by RK4 at 1 ms under a
PD-plus-gravity law, written as plainly as possible (:func:`bare_loop`).

Every figure is the median of repeated measurements (``time.perf_counter``); timing is only ever
reported, never asserted in a test.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from exopin.control import Measurement
from exopin.io.config import load_config
from exopin.scenario import (
    CONTROLLER_NAMES,
    build_impedance,
    build_reference,
    build_robot,
    build_world,
    impedance_table,
    make_controller,
    uses_impedance,
)
from exopin.simulation.loop import World, run

#: The targets of the performance issue: a ratio to the bare loop, or seconds.
TARGETS = {
    "batch64": 0.25,  # per world and simulated second, B = 64, against the bare loop
    "single": 2.0,  # the single run (B = 1) against the bare loop
    "study_s": 180.0,  # 100 samples × 7 controllers × 2 gaits × 10 s on 2 workers
    "paper_s": 10.0,  # the paper reproduction
    "tuning_s": 60.0,  # a 512-simulation tuning of one controller
}


def median_time(fn: Callable[[], Any], repeats: int = 5) -> float:
    """Median wall time [s] of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def min_time(fn: Callable[[], Any], repeats: int = 5) -> float:
    """Smallest wall time [s] of ``repeats`` calls of ``fn``.

    What the code costs when nothing else on the machine interrupts it; the median moves with
    the load of a shared machine.
    """
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bare_loop(world: World, kp: float = 625.0, kv: float = 50.0) -> np.ndarray:
    """The reference loop: PD plus gravity on the true model, ABA and RK4 at the control period.

    τ = K_p(θ_d − θ) + K_v(θ̇_d − θ̇) + G(θ), held over each step; returns the final state.
    """
    model = world.true_model
    data = model.createData()
    q, v = world.q0.copy(), world.v0.copy()
    h = world.dt
    for k in range(len(world.t)):
        tau = kp * (world.q_d[k] - q) + kv * (world.qd_d[k] - v)
        tau += pin.computeGeneralizedGravity(model, data, q)
        a1 = pin.aba(model, data, q, v, tau)
        a2 = pin.aba(model, data, q + 0.5 * h * v, v + 0.5 * h * a1, tau)
        a3 = pin.aba(model, data, q + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2, tau)
        a4 = pin.aba(model, data, q + h * (v + 0.5 * h * a2), v + h * a3, tau)
        q = q + h * v + h * h / 6.0 * (a1 + a2 + a3)
        v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return np.concatenate([q, v])


def step_costs(config: dict, calls: int = 5000) -> dict[str, float]:
    """Cost of one step [µs] (median of 5 batches) of each controller, the observer, the patient."""
    robot = build_robot(config)
    reference = build_reference(config, robot)
    world = build_world(config, robot, reference)
    design = build_impedance(config, robot, reference.period)
    table = impedance_table(design, reference.period, world.dt)
    m = Measurement(robot.n)
    m.q[:], m.qd[:] = world.q0, world.v0
    m.q_ref[:], m.qd_ref[:], m.qdd_ref[:] = world.q_d[0], world.qd_d[0], world.qdd_d[0]
    out: dict[str, float] = {}
    for name in CONTROLLER_NAMES:
        ctrl = make_controller(name, robot, config, table if uses_impedance(name) else None)
        ctrl.reset(world.dt)

        def batch(ctrl=ctrl):
            for i in range(calls):
                m.t = i * world.dt
                ctrl.step(m)

        out[name] = 1e6 * median_time(batch) / calls
    observer = world.make_observer()
    observer.reset(world.q0)
    tau = np.zeros(robot.n)
    observer_batch = [observer.update(world.q0, tau) for _ in range(calls)]
    del observer_batch
    out["observer"] = (
        1e6 * median_time(lambda: [observer.update(world.q0, tau) for _ in range(calls)]) / calls
    )
    patient = world.patient
    out["patient"] = (
        1e6
        * median_time(lambda: [patient.torque_at(i, world.q0, world.v0) for i in range(calls)])
        / calls
    )
    out["impedance loop (IMP-ASMC − ASMC)"] = out["imp-asmc"] - out["asmc"]
    return out


def loop_costs(
    config: dict,
    duration: float = 5.0,
    repeats: int = 3,
    controllers: tuple[str, ...] = CONTROLLER_NAMES,
) -> dict[str, float]:
    """Wall seconds per simulated second of each closed loop and of the bare reference loop."""
    config = {**config, "scenario": {**config["scenario"], "duration": duration}}
    robot = build_robot(config)
    reference = build_reference(config, robot)
    world = build_world(config, robot, reference)
    design = build_impedance(config, robot, reference.period)
    table = impedance_table(design, reference.period, world.dt)
    bare_loop(world)  # warm-up: first calls into Pinocchio, BLAS and the allocator
    out = {"bare": median_time(lambda: bare_loop(world), repeats) / duration}
    for name in controllers:
        ctrl = make_controller(name, robot, config, table if uses_impedance(name) else None)
        run(world, ctrl)  # warm-up
        out[name] = median_time(lambda ctrl=ctrl: run(world, ctrl), repeats) / duration
    return out


def sampled_worlds(config: dict, count: int, name: str = "imp-asmc") -> tuple[list, list]:
    """``count`` sampled worlds of the robustness study and their controllers ``name``.

    The samples' plants, patients and noise differ: what one batch of a study advances.
    """
    from exopin.simulation.comparison import assemble_run
    from exopin.studies.sampling import draw_samples

    robot = build_robot(config)
    reference = build_reference(config, robot)
    table = None
    if uses_impedance(name):
        world = build_world(config, robot, reference)
        design = build_impedance(config, robot, reference.period)
        table = impedance_table(design, reference.period, world.dt)
    worlds, controllers = [], []
    for sample in draw_samples(config, robot.joint_names, 0, count):
        world, controller = assemble_run(
            sample.apply(config), name, robot=robot, reference=reference, impedance=table
        )
        worlds.append(world)
        controllers.append(controller)
    return worlds, controllers


def batch_costs(
    config: dict,
    sizes: tuple[int, ...] = (1, 8, 16, 32, 64, 256),
    duration: float = 2.0,
    name: str = "imp-asmc",
    repeats: int = 3,
) -> dict[str, Any]:
    """Wall seconds per world and simulated second of batches of ``sizes`` runs, and the bare loop.

    Each batch holds different sampled worlds (the robustness study's samples); the bare loop
    (:func:`bare_loop`) and the single run (:func:`run`) are timed in the same process on the
    first world, interleaved with the batches, each the minimum over ``repeats`` rounds.

    Returns:
        ``bare`` and ``single`` [s per simulated s], ``per_world`` {B: s per world and simulated
        s}, their ratios to the bare loop, and ``bytes_per_run``: the memory a batch's run holds
        (its logs and stacked inputs, measured by tracemalloc at B = 8); the ``streamed_`` figure
        is that of a study's run, which keeps only its measures (one block of logs).
    """
    import tracemalloc

    from exopin.simulation.loop import run_batch

    config = {**config, "scenario": {**config["scenario"], "duration": duration}}
    worlds, controllers = sampled_worlds(config, max(sizes), name)
    bare_loop(worlds[0])  # warm-up: first calls into Pinocchio, BLAS and the allocator
    run_batch(worlds[:2], controllers[:2])
    bare, single, per_world = [], [], {size: [] for size in sizes}
    for _ in range(repeats):  # interleaved, so that a change of the machine's load shows in all
        bare.append(min_time(lambda: bare_loop(worlds[0]), 2) / duration)
        single.append(min_time(lambda: run(worlds[0], controllers[0]), 2) / duration)
        for size in sizes:
            wall = min_time(lambda s=size: run_batch(worlds[:s], controllers[:s]), 1)
            per_world[size].append(wall / duration / size)
    bare_s, single = min(bare), min(single)
    per_world = {size: min(values) for size, values in per_world.items()}
    peaks = {}
    for logs in (True, False):  # a comparison's full logs; a study's measures only
        tracemalloc.start()
        run_batch(worlds[:8], controllers[:8], logs=logs)
        peaks[logs] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    peak = peaks[True]
    return {
        "controller": name,
        "duration_s": duration,
        "bare": bare_s,
        "bare_samples": bare,
        "repeats": repeats,
        "single": single,
        "single_ratio": single / bare_s,
        "per_world": per_world,
        "per_world_ratio": {size: value / bare_s for size, value in per_world.items()},
        "bytes_per_run": peak / 8,
        "bytes_per_run_and_simulated_s": peak / 8 / duration,
        "streamed_bytes_per_run_and_simulated_s": peaks[False] / 8 / duration,
    }


#: The stages of a tick that :func:`stage_costs` times in place, each exclusive of the others
#: (the plant's ABA calls are not in its RK4 arithmetic, an impedance controller's inner law not
#: in its impedance loop); ``loop`` is what the loop does itself: measurement, checks, logs.
STAGES = (
    "aba",
    "rk4",
    "impedance",
    "law",
    "observer",
    "patient",
    "supervisor",
    "measures",
    "loop",
)


def _timed(fn: Callable, key: str, totals: dict, calls: dict) -> Callable:
    """``fn`` adding its wall time to ``totals[key]`` and its calls to ``calls[key]``."""
    clock = time.perf_counter

    def timed(*args, **kwargs):
        start = clock()
        out = fn(*args, **kwargs)
        totals[key] += clock() - start
        calls[key] += 1
        return out

    return timed


def timed_batch(worlds: list, controllers: list, logs: bool = True) -> tuple:
    """:func:`~exopin.simulation.loop.run_batch` with its stages timed.

    Returns:
        ``(total [s], seconds per stage, calls per stage, the runs' results)``; the results are
        run_batch's, bit for bit (tested): the timers wrap the stages, they change none.
    """
    from exopin.simulation.loop import _Batch

    batch = _Batch(worlds, controllers, logs)
    keys = ("plant", "aba", "controller", "law", "observer", "patient", "supervisor", "measures")
    totals = dict.fromkeys(keys, 0.0)
    calls = dict.fromkeys(totals, 0)
    # Instance attributes shadow the methods the loop looks up when it starts (and the plant and
    # an impedance controller at every call), so the loop itself runs unchanged.
    plant, controller = batch.plant, batch.controller
    plant._aba = _timed(plant._aba, "aba", totals, calls)
    plant.step = _timed(plant.step, "plant", totals, calls)
    inner = getattr(controller, "inner", None)
    if inner is not None:
        inner.step = _timed(inner.step, "law", totals, calls)
    controller.step = _timed(controller.step, "controller", totals, calls)
    batch.observer.update = _timed(batch.observer.update, "observer", totals, calls)
    batch.patient.torque_at = _timed(batch.patient.torque_at, "patient", totals, calls)
    if batch.supervisor is not None:
        batch.supervisor.step = _timed(batch.supervisor.step, "supervisor", totals, calls)
    batch._feed = _timed(batch._feed, "measures", totals, calls)
    start = time.perf_counter()
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        results = batch.simulate()
    return time.perf_counter() - start, totals, calls, results


def stage_costs(
    config: dict,
    size: int,
    duration: float = 2.0,
    name: str = "imp-asmc",
    repeats: int = 3,
    logs: bool = True,
) -> dict[str, Any]:
    """Where a batch's tick goes: each stage of the loop timed in place [µs per world and tick].

    ``size`` sampled worlds of the robustness study (as :func:`batch_costs` times them) run as
    one batch whose stages are wrapped in timers (:data:`STAGES`): ``aba`` the plant's ABA calls,
    ``rk4`` the rest of its step (the RK4 arithmetic, saturation), ``impedance`` the impedance
    loop around the inner law (with the motion limits of θ_r), ``law`` the control law (all of
    it for a controller without impedance), ``observer``, ``patient``, ``supervisor``,
    ``measures`` (only with ``logs=False``, a study's mode) and ``loop``: the rest of the
    loop's time, its own work (the measurement, the checks, the logs), as timed.

    Returns:
        ``{"size", "ticks", "stages_us": {stage: µs}, "timed_us", "plain_us", "calls"}``: the
        repeat with the smallest timed total; ``timed_us`` is its total per world and tick and
        ``plain_us`` the same batch without timers (the smallest of ``repeats``), so that the
        timers' own cost shows.
    """
    from exopin.simulation.loop import run_batch

    config = {**config, "scenario": {**config["scenario"], "duration": duration}}
    worlds, controllers = sampled_worlds(config, size, name)
    run_batch(worlds, controllers, logs=logs)  # warm-up
    ticks = len(worlds[0].t)
    best = None
    plain = []
    for _ in range(repeats):
        start = time.perf_counter()
        run_batch(worlds, controllers, logs=logs)
        plain.append(time.perf_counter() - start)
        timed = timed_batch(worlds, controllers, logs)
        if best is None or timed[0] < best[0]:
            best = timed
    total, totals, calls, _ = best
    scale = 1e6 / (ticks * size)
    law = totals["law"] if calls["law"] else totals["controller"]  # no impedance: all of it
    stages = {
        "aba": totals["aba"],
        "rk4": totals["plant"] - totals["aba"],
        "impedance": totals["controller"] - law,
        "law": law,
        "observer": totals["observer"],
        "patient": totals["patient"],
        "supervisor": totals["supervisor"],
        "measures": totals["measures"],
    }
    stages["loop"] = total - sum(stages.values())
    return {
        "size": size,
        "ticks": ticks,
        "controller": name,
        "logs": logs,
        "stages_us": {key: scale * stages[key] for key in STAGES},
        "timed_us": scale * total,
        "plain_us": scale * min(plain),
        "calls": calls,
    }


def plant_call_costs(config: dict, batch: int = 64, calls: int = 200) -> dict[str, float]:
    """µs per ABA of B different sampled plants, three ways.

    A loop of ``pinocchio.aba`` over their models; the batched plant's own call
    (:meth:`Plant.acceleration` of :meth:`Plant.stack`: one ``pinocchio.aba`` per stack of up to
    :data:`~exopin.model.stack.STACK` models); and ``pinocchio.abaInParallel`` on a ModelPool (one
    model for every column: what it can do; it takes one model per thread, not one per column, so
    it cannot integrate B different plants).
    """
    from exopin.model.plant import Plant
    from exopin.model.stack import STACK

    worlds, _ = sampled_worlds(config, batch, "ctc")
    models = [w.true_model for w in worlds]
    datas = [m.createData() for m in models]
    rng = np.random.default_rng(0)
    q, v, tau = (rng.normal(size=(batch, models[0].nv)) for _ in range(3))

    def loop():
        return np.array([pin.aba(*a) for a in zip(models, datas, q, v, tau, strict=True)])

    out = {"loop_of_aba_us": 1e6 * median_time(lambda: [loop() for _ in range(calls)]) / calls}
    out["loop_of_aba_us"] /= batch
    plant = Plant.stack([Plant(m) for m in models])

    def stacked():
        return plant.acceleration(q, v, tau)

    out["stacked_aba_us"] = 1e6 * median_time(lambda: [stacked() for _ in range(calls)]) / calls
    out["stacked_aba_us"] /= batch
    out["stack_size"] = min(STACK, batch)
    if hasattr(pin, "abaInParallel"):
        Q, V, T = (np.asfortranarray(a.T) for a in (q, v, tau))
        res = np.zeros_like(Q)
        for threads in (1, 2):
            pool = pin.ModelPool(models[0], threads)

            def parallel(pool=pool, threads=threads):
                pin.abaInParallel(threads, pool, Q, V, T, res)

            cost = median_time(lambda f=parallel: [f() for _ in range(calls)]) / calls
            out[f"abaInParallel_{threads}_threads_one_model_us"] = 1e6 * cost / batch
    return out


def study_throughput(
    config: dict,
    workers: tuple[int, ...] = (1, 2),
    samples: int = 8,
    duration: float = 10.0,
    batch: int | None = None,
) -> dict[int, dict[str, float]]:
    """Simulated seconds per wall second of a robustness study on 1 and 2 local workers.

    Every controller, both gaits, ``samples`` samples of ``duration`` s, through batches.
    """
    from exopin.simulation.resources import DEFAULT_BATCH
    from exopin.studies import Study, open_backend, run_study

    config = {**config, "scenario": {**config["scenario"], "duration": duration}}
    study = Study(config, CONTROLLER_NAMES, samples=samples, seed=0)
    out = {}
    for count in workers:
        with open_backend(count) as backend:
            start = time.perf_counter()
            result = run_study(study, backend=backend, batch=batch or DEFAULT_BATCH)
            wall = time.perf_counter() - start
        simulated = sum(r.simulated_s for r in result.results)
        out[count] = {"wall_s": wall, "simulated_s": simulated, "throughput": simulated / wall}
    return out


def tuning_wall_time(config: dict, workers: int = 2, name: str = "asmc") -> dict[str, float]:
    """Wall time of a 512-simulation tuning of one controller.

    tune.py's defaults: 32 trials × 8 training samples × 2 gaits of 3.3 s, then the rule and the
    tuned gains on 2 × 8 held-out 10 s runs.
    """
    from exopin.studies import open_backend
    from exopin.studies.tuning import TuningSettings, tune_controller

    settings = TuningSettings()
    with open_backend(workers) as backend:
        start = time.perf_counter()
        tuning = tune_controller(name, config, settings, backend=backend)
        wall = time.perf_counter() - start
    return {
        "controller": name,
        "simulations": tuning.simulations,
        "wall_s": wall,
        "workers": workers,
    }


def _verdict(value: float | None, bound: float) -> str:
    if value is None:
        return "not measured"
    return "met" if value <= bound else f"**missed** ({value / bound:.1f}× the bound)"


#: How :func:`performance_markdown` names the stages of :data:`STAGES`.
STAGE_LABELS = {
    "aba": "plant: ABA, four calls per tick (one per stack of runs)",
    "rk4": "plant: RK4 arithmetic and saturation",
    "impedance": "impedance loop (ξ, θ_r and its motion limits)",
    "law": "control law (ASMC inside IMP-ASMC)",
    "observer": "extended state observer",
    "patient": "patient (interaction torque)",
    "supervisor": "safety supervisor",
    "measures": "measures (a study's, fed block by block)",
    "loop": "the loop's own work (measurement, checks, logs)",
}


#: The batch sizes at which :func:`run_benchmark` times every stage of a tick.
STAGE_SIZES = (1, 64, 256)


def _stage_lines(stages: Mapping, tick: float, targets: Mapping[str, float]) -> list[str]:
    """The table of :func:`stage_costs` at B = 1, 64 (and 256), and what the targets leave."""
    by_size = {  # the JSON holds the sizes as strings
        size: entry for size in STAGE_SIZES if (entry := stages.get(size) or stages.get(str(size)))
    }
    one, many = by_size.get(1), by_size.get(64)
    if not (one and many):
        return []
    bare_us = 1e6 * tick

    def cell(us: float) -> str:
        return f"{us:.2f} µs = {us / bare_us:.3f}×"

    sizes = list(by_size)
    lines = [
        "",
        "Where a tick goes: each stage of IMP-ASMC's loop timed in place "
        "(`exopin.studies.performance.stage_costs`, the same sampled worlds, with full logs), in "
        "µs per world and tick and as a multiple of the bare loop's tick:",
        "",
        "| stage | " + " | ".join(f"B = {size}" for size in sizes) + " |",
        "|---|" + "---|" * len(sizes),
    ]
    for key in STAGES:
        values = [by_size[size]["stages_us"][key] for size in sizes]
        if any(values):
            lines.append(f"| {STAGE_LABELS[key]} | " + " | ".join(map(cell, values)) + " |")
    plain = [f"{by_size[size]['plain_us']:.{1 if size == 1 else 2}f}" for size in sizes]
    plain = ", ".join(plain[:-1]) + " and " + plain[-1]
    lines.append(
        f"| total, timed (without the timers: {plain} µs) | "
        + " | ".join(cell(by_size[size]["timed_us"]) for size in sizes)
        + " |"
    )

    def split(entry: Mapping) -> tuple[float, float]:
        plant = entry["stages_us"]["aba"] + entry["stages_us"]["rk4"]
        return plant, entry["timed_us"] - plant

    plant1, other1 = split(one)
    plant64, other64 = split(many)
    left64 = targets["batch64"] * bare_us - plant64
    left1 = targets["single"] * bare_us - plant1
    lines += [
        "",
        f"At B = 64 the plant alone costs {plant64:.2f} µs = {plant64 / bare_us:.3f}× the bare "
        f"tick: the {targets['batch64']:g}× target leaves "
        + (
            f"{left64:.2f} µs for every other stage, which cost {other64:.2f} µs"
            if left64 > 0
            else "nothing for the other stages"
        )
        + f". At B = 1 the plant costs {plant1:.1f} µs = {plant1 / bare_us:.2f}× and the "
        f"other stages {other1:.1f} µs = {other1 / bare_us:.2f}×: the {targets['single']:g}× "
        f"target leaves them {left1:.1f} µs.",
    ]
    large = 256
    if large in by_size:
        plant_l, other_l = split(by_size[large])
        # other(B) = w + c / B through B = 64 and 256: w the work on a run's elements, c the
        # calls' fixed cost a tick, shared by the batch
        work = (large * other_l - 64 * other64) / (large - 64)
        lines[-1] += (
            f" At B = {large}, where each numpy call's fixed cost is shared by four times as many "
            f"runs as at B = 64, the stages other than the plant still cost {other_l:.2f} µs a "
            f"run (against {other64:.2f} µs at B = 64), and the tick is "
            f"{by_size[large]['timed_us'] / bare_us:.3f}× the bare one. Fitted as w + c/B to the "
            f"two, they are a fixed cost c of {64 * (other64 - work):.0f} µs a tick, shared by "
            f"the batch, and {work:.2f} µs a run of work on the elements, which no batch size "
            f"removes: with the plant's {plant_l:.2f} µs at B = {large} that floor is "
            f"{(plant_l + work) / bare_us:.3f}× the bare tick."
        )
    calls = stages.get("numpy_call_us")
    if calls:
        small, large = calls["(3,)"], calls["(64, 3)"]
        lines[-1] += (
            f" Each stage is a sequence of numpy calls; one (`np.add` into a buffer) costs "
            f"{small:.2f} µs on a (3,) array and {large:.2f} µs on a (64, 3) one, so the targets "
            f"leave the stages other than the plant about {max(left1, 0.0) / small:.0f} such "
            f"calls a tick at B = 1 and {max(left64, 0.0) * 64 / large:.0f} at B = 64."
        )
    return lines


def numpy_call_us(repeats: int = 5, calls: int = 20000) -> dict[str, float]:
    """The cost [µs] of one small numpy call, ``np.add(a, b, out=c)``, on (3,) and (64, 3) arrays.

    What each of a tick's numpy operations costs at least: for arrays this small it is the call,
    not the arithmetic.
    """
    out = {}
    for label, shape in (("(3,)", (3,)), ("(64, 3)", (64, 3))):
        a, b, c = np.ones(shape), np.ones(shape), np.empty(shape)

        def many(a=a, b=b, c=c):
            for _ in range(calls):
                np.add(a, b, out=c)

        out[label] = 1e6 * min_time(many, repeats) / calls
    return out


def performance_markdown(
    result: Mapping[str, Any], targets: Mapping[str, float], command: str
) -> str:
    """The README's performance table from one run of ``exopin benchmark`` (its JSON)."""
    batch = result["batch"]
    ratio = batch["per_world_ratio"]
    study = result.get("study", {})
    two = study.get(2) or study.get("2")
    one = study.get(1) or study.get("1")
    paper = result.get("paper_reproduction_s")
    tuning = result.get("tuning")
    load = result["machine"]
    env = load["environment"]
    named = [f"Python {env['python']}"]
    named += [f"{label} {env[key]}" for key, label in (("numpy", "NumPy"), ("pin", "Pinocchio"))
              if key in env]  # fmt: skip
    named += [f"{load['cpus']} CPUs"] + ([env["cpu"]] if env.get("cpu") else [])
    lines = [
        f"Measured by `{command}` ({', '.join(named)}; load average "
        f"{load['load_average_at_start'][0]:.2f} at the start, "
        f"{load['load_average_at_end'][0]:.2f} at the end). Ratios are against the bare loop "
        f"(Pinocchio ABA + RK4 at 1 ms under PD plus gravity, "
        f"{1e6 * batch['bare'] / 1000:.1f} µs a tick) timed in the same run.",
        "",
        "| what | measured | target |",
        "|---|---|---|",
        f"| single run (B = 1), IMP-ASMC, per simulated second | {batch['single']:.4f} s = "
        f"{batch['single_ratio']:.2f}× bare | ≤ {targets['single']:g}×: "
        f"{_verdict(batch['single_ratio'], targets['single'])} |",
    ]
    for size in sorted(batch["per_world"], key=int):
        bound = targets["batch64"] if int(size) == 64 else None
        cell = f"≤ {bound:g}×: {_verdict(ratio[size], bound)}" if bound else ""
        lines.append(
            f"| batch B = {size}, per world and simulated second | "
            f"{batch['per_world'][size]:.5f} s = {ratio[size]:.3f}× bare | {cell} |"
        )
    if one and two:
        runs = result["study_samples"] * 7 * 2
        lines.append(
            f"| robustness study ({result['study_samples']} samples × 7 controllers × 2 gaits × "
            f"10 s = {runs} runs), simulated s per wall s | 1 worker {one['throughput']:.1f}, "
            f"2 workers {two['throughput']:.1f} | |"
        )
        if result["study_samples"] == 100:
            lines.append(
                f"| the 1,400-run study on 2 workers | {two['wall_s']:.0f} s | "
                f"≤ {targets['study_s']:g} s: {_verdict(two['wall_s'], targets['study_s'])} |"
            )
    if tuning:
        lines.append(
            f"| tuning of {tuning['controller']}: {tuning['simulations']} training simulations "
            f"(+ 32 held-out), {tuning['workers']} workers | {tuning['wall_s']:.1f} s | "
            f"≤ {targets['tuning_s']:g} s: {_verdict(tuning['wall_s'], targets['tuning_s'])} |"
        )
    if paper is not None:
        samples = result.get("paper_reproduction_samples_s") or [paper]
        paper = statistics.median(samples)
        spread = "" if len(samples) == 1 else (
            f" (median of {len(samples)} runs: {', '.join(f'{x:.1f}' for x in sorted(samples))} s)"
        )  # fmt: skip
        lines.append(
            f"| paper reproduction (7 controllers × 2 gaits × 10 s, figures) | {paper:.1f} s"
            f"{spread} | ≤ {targets['paper_s']:g} s: {_verdict(paper, targets['paper_s'])} |"
        )
    aba = result["aba_us"]
    tick = batch["bare"] / 1000.0  # s per tick of the bare loop
    floor = 4 * aba["stacked_aba_us"] * 1e-6 / tick
    lines += [
        "",
        "The plant sets a floor for a batch: four ABA calls per run and tick (RK4). The batched "
        f"plant makes one call per stack of {aba['stack_size']} sampled models "
        "(`exopin.model.stack`; each run bit-identical to its model alone), "
        f"{aba['stacked_aba_us']:.2f} µs per run, against {aba['loop_of_aba_us']:.2f} µs for a "
        "loop of `pinocchio.aba` over the runs' models. The four calls of a tick are "
        f"{4 * aba['stacked_aba_us']:.1f} µs = {floor:.2f}× the bare loop's tick (which makes "
        "the same four calls on one model plus its PD law).",
    ]
    lines += _stage_lines(result.get("stages", {}), tick, targets)
    lines += [
        "",
        "`pinocchio.abaInParallel` takes one model per thread, not per column, so it cannot "
        "integrate different plants (on one model it costs "
        f"{aba.get('abaInParallel_1_threads_one_model_us', float('nan')):.2f} µs per column with "
        "one thread). A batch's run holds "
        f"{batch['bytes_per_run_and_simulated_s'] / 1e6:.2f} MB per simulated second with its "
        "full logs (a comparison's) and "
        f"{batch['streamed_bytes_per_run_and_simulated_s'] / 1e6:.2f} MB with its measures only "
        "(a study's: its logs are one block of ticks whatever the duration; what still grows "
        "with it is the batch's stacked copy of the runs' inputs, the reference, noise and "
        "disturbance). Both count what the batch allocates, not the worlds built before it.",
        "",
    ]
    return "\n".join(lines)


def default_config() -> dict:
    """The shipped scenario."""
    return load_config()


def machine() -> dict[str, Any]:
    """The machine a benchmark runs on: CPUs, the numerical environment, the load average now.

    Ratios to the bare loop move from one machine (or library version) to another: the bare
    loop's tick is itself numpy calls and Pinocchio calls. The environment
    (:func:`exopin.reports.environment.numerical_environment`) names the processor and the
    versions of Python, NumPy and Pinocchio.
    """
    from exopin.reports.environment import numerical_environment

    return {
        "cpus": os.cpu_count(),
        "environment": numerical_environment(),
        "load_average_at_start": list(os.getloadavg()),
    }


#: How many times the benchmark runs the paper reproduction; the table shows the median, and
#: every run. It is timed whole, imports and figures included, so one run's wall time moves with
#: whatever else the machine does; the median of three is what a verdict can rest on.
PAPER_REPEATS = 3


def paper_reproduction_time() -> float:
    """Wall seconds of one ``exopin reproduce`` (all seven controllers on both gaits, figures).

    Runs it as a separate process (``python -m exopin reproduce``) into a temporary folder.

    Raises:
        ExopinError: the reproduction failed (its last error line is quoted).
    """
    from exopin.errors import ExopinError

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-m", "exopin", "reproduce", "--out", tmp],
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - start
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise ExopinError(f"the timed paper reproduction failed: {last}")
    return wall


def run_benchmark(
    config: dict,
    duration: float = 5.0,
    batch_duration: float = 2.0,
    study_samples: int = 100,
    quick: bool = False,
    paper: bool = True,
    emit: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Every measurement of ``exopin benchmark``, printed as it is made; the figures.

    Args:
        config: the scenario (:func:`default_config`).
        duration: simulated seconds per loop timing.
        batch_duration: simulated seconds of each batch timing.
        study_samples: samples of the timed robustness study.
        quick: skip the study, the tuning, the design and the reproduction.
        paper: time the paper reproduction (unless ``quick``).
        emit: where the lines go.

    Returns:
        ``{"machine", "targets", "step_us", "loop_s_per_simulated_s", "batch", "stages",
        "aba_us"}`` and,
        unless ``quick``, ``"study"``, ``"study_samples"``, ``"tuning"``, ``"impedance_design"``,
        ``"paper_reproduction_s"`` (the median of :data:`PAPER_REPEATS` runs, which
        ``"paper_reproduction_samples_s"`` lists).
    """
    result: dict[str, Any] = {"machine": machine(), "targets": TARGETS}
    steps = step_costs(config)
    result["step_us"] = steps
    emit("cost of one step [µs], median of 5 batches of 5000 calls")
    for name, value in steps.items():
        emit(f"  {name:<34s} {value:8.1f}")
    loops = loop_costs(config, duration)
    result["loop_s_per_simulated_s"] = loops
    emit(f"\nclosed loop, one run, wall s per simulated s (median of 3 runs of {duration:g} s)")
    for name, value in loops.items():
        emit(f"  {name:<10s} {value:8.4f}   {value / loops['bare']:5.2f}× bare")
    batches = batch_costs(config, duration=batch_duration)
    result["batch"] = batches
    emit(f"\nbatched closed loop, IMP-ASMC, {batch_duration:g} s runs on sampled worlds")
    emit(f"  bare loop {batches['bare']:.4f} s per simulated s; single run "
         f"{batches['single_ratio']:.2f}× bare")  # fmt: skip
    for size, value in batches["per_world"].items():
        ratio = batches["per_world_ratio"][size]
        emit(f"  B = {size:<4d} {value:8.5f} s per world and simulated s   {ratio:5.3f}× bare")
    full, streamed = (batches[key] / 1e6 for key in (
        "bytes_per_run_and_simulated_s", "streamed_bytes_per_run_and_simulated_s"))  # fmt: skip
    emit(f"  memory per run of a batch: {full:.2f} MB per simulated second with full logs, "
         f"{streamed:.2f} MB with the measures only")  # fmt: skip
    stages: dict[Any, Any] = {size: stage_costs(config, size) for size in STAGE_SIZES}
    stages["numpy_call_us"] = numpy_call_us()
    result["stages"] = stages
    emit("\nwhere a tick goes, IMP-ASMC, stages timed in place [µs per world and tick]")
    emit(f"  {'stage':<12s}" + "".join(f"{f'B = {size}':>10s}" for size in STAGE_SIZES))
    for key in (*STAGES, "total"):
        values = [stages[size]["stages_us"][key] if key != "total" else stages[size]["timed_us"]
                  for size in STAGE_SIZES]  # fmt: skip
        emit(f"  {key:<12s}" + "".join(f"{value:10.3f}" for value in values))
    plant = plant_call_costs(config)
    result["aba_us"] = plant
    emit("\none ABA of 64 different sampled plants [µs per plant]")
    for name, value in plant.items():
        emit(f"  {name:<44s} {value:6.2f}")
    if not quick:
        study = study_throughput(config, samples=study_samples)
        result["study"] = study
        result["study_samples"] = study_samples
        emit(f"\nrobustness study, {study_samples} samples × 7 controllers × 2 gaits × 10 s")
        for workers, value in study.items():
            emit(f"  {workers} worker(s): {value['wall_s']:.1f} s, "
                 f"{value['throughput']:.1f} simulated s per wall s")  # fmt: skip
        tuning = tuning_wall_time(config)
        result["tuning"] = tuning
        emit(f"\ntuning of {tuning['controller']} ({tuning['simulations']} training "
             f"simulations, 2 workers): {tuning['wall_s']:.1f} s")  # fmt: skip
        from exopin.impedance.timing import benchmark_design, format_benchmark

        rows = benchmark_design()
        result["impedance_design"] = rows
        emit("\nimpedance design, 3×3 default targets [s]\n" + format_benchmark(rows))
        if paper:
            samples = [paper_reproduction_time() for _ in range(PAPER_REPEATS)]
            result["paper_reproduction_samples_s"] = samples
            result["paper_reproduction_s"] = statistics.median(samples)
            emit(f"\npaper reproduction (7 controllers × 2 trajectories × 10 s, figures): "
                 f"{result['paper_reproduction_s']:.1f} s, the median of "
                 f"{', '.join(f'{x:.1f}' for x in samples)} s")  # fmt: skip
    result["machine"]["load_average_at_end"] = list(os.getloadavg())
    return result
