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
import platform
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
    lines = [
        f"Measured by `{command}` (Python {load['python']}, {load['cpus']} CPUs; load average "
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
        lines.append(
            f"| paper reproduction (7 controllers × 2 gaits × 10 s, figures) | {paper:.1f} s | "
            f"≤ {targets['paper_s']:g} s: {_verdict(paper, targets['paper_s'])} |"
        )
    aba = result["aba_us"]
    tick = batch["bare"] / 1000.0  # s per tick of the bare loop
    floor = 4 * aba["stacked_aba_us"] * 1e-6 / tick
    at64 = batch["per_world"].get(64, batch["per_world"].get("64"))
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
    if at64 is not None:
        rest = at64 / 1000.0 - 4 * aba["stacked_aba_us"] * 1e-6
        lines.append("")
        lines.append(
            f"At B = 64 a world's tick costs {1e6 * at64 / 1000.0:.1f} µs: "
            f"{4 * aba['stacked_aba_us']:.1f} µs of ABA and {1e6 * rest:.1f} µs "
            f"({rest / tick:.2f}× the bare tick) for everything else (RK4 arithmetic, the "
            "observer, the impedance loop, ASMC, the patient, the supervisor, logging), each a "
            "numpy call on (64, 3) arrays."
        )
    steps = result.get("step_us", {})
    if {"imp-asmc", "asmc", "observer", "patient"} <= set(steps):
        bare_us = 1e6 * tick
        stages = bare_us + steps["imp-asmc"] + steps["observer"] + steps["patient"]
        lines += [
            "",
            "The single run: timed alone (`step_us` of the JSON), the stages of one IMP-ASMC tick "
            f"add up to {stages:.1f} µs = {stages / bare_us:.2f}× the bare tick before any of the "
            "loop's own work (measurement, supervisor, actuator, logging): the bare loop's tick "
            f"(the plant and a PD law) {bare_us:.1f} µs, the IMP-ASMC step "
            f"{steps['imp-asmc']:.1f} µs (ASMC alone {steps['asmc']:.1f}), the observer "
            f"{steps['observer']:.1f} µs and the patient {steps['patient']:.1f} µs. A bound of "
            f"{targets['single']:g}× on the single run is then a bound on the cost of the "
            "control law itself, which numpy's per-call cost on 3-vectors sets, not the loop.",
        ]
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
    """The machine a benchmark runs on: Python, CPUs, processor, the load average now."""
    return {
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "load_average_at_start": list(os.getloadavg()),
    }


def paper_reproduction_time() -> float:
    """Wall seconds of ``exopin reproduce`` (all seven controllers on both gaits, figures).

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
        ``{"machine", "targets", "step_us", "loop_s_per_simulated_s", "batch", "aba_us"}`` and,
        unless ``quick``, ``"study"``, ``"study_samples"``, ``"tuning"``, ``"impedance_design"``,
        ``"paper_reproduction_s"``.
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
            result["paper_reproduction_s"] = paper_reproduction_time()
            emit(f"\npaper reproduction (7 controllers × 2 trajectories × 10 s, figures): "
                 f"{result['paper_reproduction_s']:.1f} s")  # fmt: skip
    result["machine"]["load_average_at_end"] = list(os.getloadavg())
    return result
