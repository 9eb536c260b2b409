"""Design timings against the grid size: build, compile and solve apart (for scripts/benchmark.py).

Wall-clock numbers on a shared machine: measurements to report, never assertions in tests.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from exopin.impedance.certificate import certify
from exopin.impedance.design import build_design_problem
from exopin.impedance.search import design_impedance
from exopin.impedance.solve import solve_design
from exopin.impedance.targets import ImpedanceTargets

DEFAULT_JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")


def benchmark_design(
    grids: Sequence[int] = (50, 100, 200, 400),
    structures: Sequence[str] = ("diagonal",),
    joint_names: Sequence[str] = DEFAULT_JOINTS,
    period: float = 1.1,
    auto: bool = True,
) -> list[dict]:
    """Time the default-target design for each grid size and structure.

    Each row: ``grid``, ``structure``, ``build_s``, ``compile_s``, ``solve_s`` (one solve at the
    α of the auto design), ``certify_s``, ``fixed_total_s`` (build + compile + solve + certify
    at that fixed α), and, with ``auto``, ``auto_total_s`` and ``auto_solves`` (the whole
    ``--alpha auto`` design, certificate included) and ``alpha``.
    """
    targets = ImpedanceTargets.default(joint_names)
    rows = []
    for structure in structures:
        for grid in grids:
            row: dict = {"grid": grid, "structure": structure}
            alpha = 8.0
            if auto:
                t0 = time.perf_counter()
                design = design_impedance(targets, period, grid=grid, structure=structure)
                row["auto_total_s"] = time.perf_counter() - t0
                row["auto_solves"] = design.timings["n_solves"]
                alpha = design.alpha
            row["alpha"] = alpha
            t0 = time.perf_counter()
            problem = build_design_problem(targets, period, grid, structure=structure)
            t1 = time.perf_counter()
            problem.compile()
            t2 = time.perf_counter()
            solution = solve_design(problem, alpha)
            t3 = time.perf_counter()
            certify(solution.profile, period, alpha, grid=grid)
            t4 = time.perf_counter()
            row.update(
                build_s=t1 - t0, compile_s=t2 - t1, solve_s=t3 - t2, solver_s=solution.solve_s,
                certify_s=t4 - t3, fixed_total_s=t4 - t0,
            )  # fmt: skip
            rows.append(row)
    return rows


def format_benchmark(rows: list[dict]) -> str:
    """The rows of :func:`benchmark_design` as a text table (times in seconds)."""
    head = (
        f"{'structure':>9} {'grid':>5} {'build':>7} {'compile':>8} {'solve':>7} {'(solver)':>8} "
        f"{'certify':>8} {'fixed α':>8} {'auto α':>8} {'solves':>6}"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r['structure']:>9} {r['grid']:>5} {r['build_s']:7.3f} {r['compile_s']:8.3f} "
            f"{r['solve_s']:7.3f} {r['solver_s']:8.3f} {r['certify_s']:8.3f} "
            f"{r['fixed_total_s']:8.3f} {r.get('auto_total_s', float('nan')):8.3f} "
            f"{r.get('auto_solves', 0):>6}"
        )
    return "\n".join(lines)
