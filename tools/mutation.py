"""Mutation testing of exopin's core: a small AST mutator (developer tool, not part of the package).

Usage::

    python tools/mutation.py --module exopin.control.asmc [--tests tests/test_controllers.py]
        [--max N] [--json out.json] [--workdir DIR] [--timeout-factor 3]
    python tools/mutation.py --module M --rerun before/M.json --json after/M.json
                                                        # only the earlier run's survivors
    python tools/mutation.py --list                     # the default module → tests mapping
    python tools/mutation.py --count --module M         # how many mutants M has
    python tools/mutation.py --report docs/mutation.md --before /tmp/mutation_before \
        --after /tmp/mutation_after

What it does, for one module: parse the source with :mod:`ast`, enumerate the mutation sites
(below), and for each mutant replace only the mutated node's source segment (the rest of the file,
comments and line numbers included, is unchanged), write it over the module's file *in a private
copy of the repository*, run the selected tests with ``pytest -x -q -p no:cacheprovider`` in a
subprocess with a timeout, and record the mutant as killed (tests fail, or the run times out
twice: a timeout is retried once with 3× the time, since the machine may just be busy) or
survived. It prints the score per module and every survivor (file:line, the mutated line) and can
write everything to JSON; ``--report`` turns JSON files of two runs into the Markdown table of
``docs/mutation.md``.

Why a home-made mutator and not mutmut or cosmic-ray: both are built to mutate a whole package
against a whole suite (329 tests, several minutes a run), and restricting each module to the few
test files that exercise it needs per-tool plumbing (mutmut 3 runs its own test-mapping pass over
the whole suite; cosmic-ray needs a session database and a config per module). Here the mapping
is one dict (:data:`DEFAULT_TESTS`), one mutant costs one run of a few test files (2–10 s), the
operators are exactly the ones that matter for numerical code (signs, exponents, constants,
comparisons, dropped terms, swapped arguments), and the tool is one file with no dependency
beyond the standard library and pytest.

Mutation operators (one mutant per site and replacement):

- arithmetic: ``+`` ↔ ``-``, ``*`` ↔ ``/``, ``//`` → ``/``, ``%`` → ``*``, ``**`` → ``*``
  (an exponent change), also in augmented assignments (``+=`` ↔ ``-=``, ``*=`` ↔ ``/=``);
- dropped term: ``a + b`` → ``a``, ``a - b`` → ``a`` (and ``a + b`` → ``b`` when ``a`` is not a
  plain constant);
- comparison: ``<`` ↔ ``<=``, ``>`` ↔ ``>=``, ``==`` ↔ ``!=``, ``is`` ↔ ``is not``, ``in`` ↔
  ``not in``;
- numeric constants: 0 → 1, 1 → 0, 2 → 1, any other x → 2x (a 1 % change is too small to be
  worth a test; doubling or zeroing is what a typo does);
- unary: ``-x`` → ``x``, ``not x`` → ``x``;
- boolean: ``and`` ↔ ``or``;
- swapped arguments of non-commutative numerical calls (``subtract``, ``divide``, ``power``,
  ``arctan2``, ``dot``, ``matmul``, ``cross``, ``solve``, the two bounds of ``clip``);
- swapped functions: ``min`` ↔ ``max``, ``minimum`` ↔ ``maximum``, ``any`` ↔ ``all``,
  ``floor`` ↔ ``ceil``;
- ``return x`` → ``return -x`` in functions annotated to return a float or an array.

Not mutated: docstrings and other strings, f-strings, annotations, ``__all__``, ``raise``
statements and logging/warning calls (messages), and — unless
``--include-guards`` — the condition and body of an ``if`` whose body only raises (input
validation, which ``tests/test_faults_*.py`` cover by message, not science).

Safety: the tool never writes under the repository's ``src``. It copies ``src``, ``tests``,
``pyproject.toml`` (and the small ``urdf``, ``configs``, ``scripts``) to ``--workdir`` (default: a
fresh temporary directory), mutates the copy, and runs pytest there through a wrapper that drops
the editable-install finder (``__editable___exopin_finder`` in :data:`sys.meta_path` takes
precedence over ``PYTHONPATH``) and checks that ``exopin.__file__`` lies inside the copy. The
original of the mutated file is kept as ``<file>.orig`` and restored in a ``finally`` (Ctrl-C and
exceptions included) and at start if a backup is found. Bytecode is neither written nor read from
a stale cache (``PYTHONDONTWRITEBYTECODE=1`` and the copy's ``__pycache__`` removed): two mutants
of the same size written within one second would otherwise share a cached ``.pyc``.
"""

from __future__ import annotations

import argparse
import ast
import copy
import dataclasses
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: module → the test files that exercise it (a run is minutes, not hours). The module's
#: ``tests/test_science_<short name>.py`` is added when it exists.
DEFAULT_TESTS: dict[str, list[str]] = {
    "exopin.control.asmc": ["tests/test_controllers.py", "tests/test_batch_controllers.py"],
    "exopin.control.observer": [
        "tests/test_observer.py",
        "tests/test_safety.py",
        "tests/test_batch_impedance_observer.py",
    ],
    "exopin.control.smc": ["tests/test_controllers.py", "tests/test_batch_controllers.py"],
    "exopin.control.ctc": [
        "tests/test_controllers.py",
        "tests/test_simulation.py",
        "tests/test_batch_controllers.py",
    ],
    "exopin.control.admittance": [
        "tests/test_controllers.py",
        "tests/test_impedance_certificate.py",
        "tests/test_impedance_conditions.py",
        "tests/test_energy.py",
        "tests/test_batch_impedance_observer.py",
    ],
    "exopin.simulation.metrics": [
        "tests/test_simulation.py",
        "tests/test_safety.py",
        "tests/test_stop_reporting.py",
    ],
    "exopin.model.plant": [
        "tests/test_plant.py",
        "tests/test_observer.py",
        "tests/test_actuator.py",
        "tests/test_batch_loop.py",
    ],
    "exopin.simulation.loop": [
        "tests/test_simulation.py",
        "tests/test_actuator.py",
        "tests/test_safety.py",
        "tests/test_batch_loop.py",
    ],
    "exopin.model.uncertainty": ["tests/test_uncertainty.py"],
    "exopin.control.supervisor": [
        "tests/test_safety.py",
        "tests/test_stop_reporting.py",
        "tests/test_batch_safety_patient.py",
    ],
    "exopin.human.patient": ["tests/test_patient.py", "tests/test_batch_safety_patient.py"],
    "exopin.impedance.conditions": ["tests/test_impedance_conditions.py"],
    "exopin.impedance.certificate": ["tests/test_impedance_certificate.py"],
    "exopin.control.astsm": ["tests/test_controllers.py", "tests/test_batch_controllers.py"],
}

#: Mutants that cannot change behaviour, by module, keyed by :attr:`Mutant.key`, with why.
#: Survivors that are not equivalent but accepted for now, by module and key, with why.
ACCEPTED: dict[str, dict[str, str]] = {
    "exopin.control.asmc": {
        "_NORM_FLOOR = 1e-150 ## const 1e-150->2e-150@14": (
            "the floor that makes u/‖u‖ := 0 at u = 0 without a branch: it changes the integral's "
            "increment only for 0 < ‖u‖ < 2e-150 rad (rad/s), where the increment is below "
            "1e-150 either way"
        ),
    },
    "exopin.impedance.certificate": {
        "alphas = np.logspace(-2, 3, 41) if alphas is None else np.asarray(alphas, dtype=float) "
        "## const 3->6@29": (
            "the scan's upper end (1e3 1/s, documented): for M_d ⪰ 0 the score has one peak, so a "
            "wider scan finds the same α whenever α* ≤ 1e3 1/s (the control rate); only a decay "
            "rate faster than the control loop would differ"
        ),
    },
    "exopin.simulation.loop": {
        "divergence_limit: float = 10.0 ## const 10.0->20.0@30": (
            "a dataclass default no code path uses: World is only built by build_world, which "
            "always passes scenario.divergence_limit_rad (whose own default is tested)"
        ),
    },
}

_RESET = "overwritten by reset(), which the Controller protocol requires before the first step"
EQUIVALENT: dict[str, dict[str, str]] = {
    "exopin.control.asmc": {
        "self._kappa = None if np.all(kappa == 1.0) else kappa ## const 1.0->0.0@46": (
            "κ is positive (joint_array), so κ == 0 never holds and κ is always applied; "
            "multiplying by κ ≡ 1 changes nothing (None is only a shortcut)"
        ),
        "self.dt = 0.0 ## const 0.0->1.0@18": _RESET,
        "self._decay = (1.0, 1.0, 1.0) ## const 1.0->0.0@23": _RESET,
        "self._decay = (1.0, 1.0, 1.0) ## const 1.0->0.0@28": _RESET,
        "self._decay = (1.0, 1.0, 1.0) ## const 1.0->0.0@33": _RESET,
        "self._drive = (0.0, 0.0, 0.0) ## const 0.0->1.0@23": _RESET,
        "self._drive = (0.0, 0.0, 0.0) ## const 0.0->1.0@28": _RESET,
        "self._drive = (0.0, 0.0, 0.0) ## const 0.0->1.0@33": _RESET,
    },
    "exopin.control.astsm": {"self.dt = 0.0 ## const 0.0->1.0@18": _RESET},
    "exopin.control.supervisor": {
        "self._hold_e = max(1, int(np.ceil(self.tau_e_time / dt - 1e-9))) "
        "## const 1e-09->2e-09@65": (
            "the size of a rounding guard: only a time within 2e-9 ticks (2 ps at 1 kHz) above a "
            "whole number of ticks would count differently"
        ),
        "self._mid = 0.5 * (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0)) "
        "## const 0.0->1.0@48": (
            "where the range is not finite its half-width is inf, so |θ − mid| > inf never "
            "holds whatever mid is"
        ),
        "self._block_index = 1 if np.isfinite(self.chattering_limit) else -1 ## drop USub@73": (
            "with an infinite limit the watch's threshold c·τ_max·t_c is inf, so it runs but can "
            "never stop (speed only)"
        ),
    },
    "exopin.control.admittance": {
        "self.n = self.M_d.shape[0] ## const 0->1@32": (
            "M_d is checked square, so shape[1] == shape[0]"
        ),
        "self._G = np.zeros((0, 3 * n, 3 * n)) ## const 0->1@28": (
            "replaced at reset() for a fixed or tabulated impedance; a general callable never "
            "reads it"
        ),
        "self._G = np.zeros((0, 3 * n, 3 * n)) ## const 3->6@38": (
            "replaced at reset() for a fixed or tabulated impedance; a general callable never "
            "reads it"
        ),
        "with threadpool_limits(limits=1): ## const 1->0@42": (
            "a BLAS thread count: the same products with any thread count (speed only)"
        ),
        "self._res[:] = 0.0 ## const 0.0->1.0@23": (
            "the first step's product writes the whole buffer (out=) before anything reads it"
        ),
        "self._use = 0 ## const 0->1@20": (
            "at the first tick ξ = ξ̇ = 0, so switching from triple 1 to the scheduled triple 0 "
            "costs ΔH = 0, which EnergyTank.request always grants: the first tick uses triple 0"
        ),
    },
    "exopin.model.plant": {
        "if np.any(b > 0.0) or np.any(c > 0.0): ## Gt->GtE@22": (
            "with zero friction it selects the general RK4 path with zero friction terms: the "
            "same method (test_science_plant: both paths agree to rounding)"
        ),
    },
    "exopin.human.patient": {
        "if all(np.shape(a)[:1] == (len(t_grid),) and np.ndim(a) == 2 for a in out): "
        "## const 1->0@28": (
            "shape[:0] == () never matches, so every grid takes the point-by-point path, which "
            "returns the same values (only slower)"
        ),
        "return np.zeros(self.n) ## return -x@8": "−0.0 == 0.0: the passive torque is zero",
        "n = np.shape(intent.evaluate(0.0)[0])[0] ## const 0->1@42": (
            "θ_h and θ̇_h have the same shape (n,), so either gives n"
        ),
        "self._qh = np.zeros((0, n)) ## const 0->1@29": (
            "overwritten by prepare(), which the closed loop calls before torque_at"
        ),
    },
    "exopin.model.uncertainty": {
        "return rng.uniform(-level, level, size) ## return -x@12": (
            "−U(−a, a) is U(−a, a): the same distribution of plants (the δ reported stay those "
            "applied); only which plant a given seed names changes"
        ),
        "return level * rng.choice((-1.0, 1.0), size) ## Mult->Div@15": (
            "level / (±1) = level · (±1) exactly"
        ),
    },
    "exopin.simulation.loop": {
        "inv_resolution = 1.0 / resolution if resolution > 0.0 else 0.0 ## const 0.0->1.0@63": (
            "inv_resolution is only read inside `if resolution > 0.0`"
        ),
    },
    "exopin.impedance.conditions": {
        "s[:, term.power] += c * (lo if c > 0 else hi) ## Gt->GtE@43": (
            "c > 0 and c >= 0 differ only for c == 0, and no term of a ⪰ condition has a zero "
            "coefficient (the only one, (μ), has 1, 1, −1, −1; CONDITIONS is a constant table)"
        ),
    },
    "exopin.impedance.certificate": {
        "if -res.fun > scores[i]: ## Gt->GtE@7": (
            "differs only on a bit-exact tie of Brent's best value with the scan's, where both "
            "branches return the same score (only the α reaching it may differ); the score is "
            "concave in α (M_d ⪰ 0), so a tie needs a plateau (a binding condition whose "
            "α-coefficient is exactly 0) or Brent landing exactly on the scan point: not with "
            "continuous data"
        ),
    },
}

#: Equivalent mutants of the batched code (the re-run on it), by module.
_BATCHED: dict[str, dict[str, str]] = {
    "exopin.human.patient": {
        "self._qdh = np.zeros((0, n)) ## const 0->1@30": (
            "overwritten by prepare(), which the closed loop calls before torque_at"
        ),
        "new._r = np.zeros((0, new.batch, 1)) ## const 0->1@27": (
            "replaced by the members' tables (when prepared) or by prepare() before torque_at"
        ),
    },
    "exopin.control.admittance": {
        "self._G = np.zeros((0, 3 * n, 3 * n)) ## const 3->6@31": "replaced at reset() for a fixed or tabulated impedance; a general callable never reads it",  # noqa: E501
        'lengths = {getattr(m.impedance, "k", 1) for m in members} ## const 1->0@45': "the default only has to be the same for every member (a fixed impedance has no k): one value either way, so the same-k check passes alike",  # noqa: E501
        "self._uses[:] = 0 ## const 0->1@24": "at the first tick xi = xi_dot = 0, so switching from triple 1 to the scheduled triple 0 costs dH = 0, which the tank always grants: the first tick uses triple 0",  # noqa: E501
    },
    "exopin.model.plant": {
        "if np.any(b > 0.0) or np.any(c > 0.0): ## Gt->GtE@41": "with zero friction it selects the general RK4 path with zero friction terms: the same method (test_science_plant: both paths agree to rounding)",  # noqa: E501
    },
    "exopin.control.supervisor": {
        "self._block_ring = 0 ## const 0->1@27": "every block sum starts at 0, so which slot of the ring is overwritten first does not change the window sum",  # noqa: E501
        "self._block_index = -1  # the chattering watch ends with the controller's torque ## const -1->-0@32": "set when every run has stopped, and a stopped run's chattering threshold is inf: a watch that runs on cannot fire (speed only)",  # noqa: E501
        "if i >= 0:  # the chattering watch: one copy per tick, the work once per block ## const 0->1@16": "the block index is -1 (off) or >= 1 (it restarts at 1 after each block), never 0",  # noqa: E501
        "hit = (count_e >= hold_e).any(axis=-1) ## drop USub@43": "the counts are (B, n) in every batch (a run alone is a batch of one), so axis 1 is axis -1",  # noqa: E501
    },
    "exopin.simulation.loop": {
        "return all(present) ## all->any@11": "a mixed list raises just before, so present is all True or all False, where all and any agree",  # noqa: E501
        "finite = np.isfinite(np.add.reduce(tau_cmd * tau_cmd, axis=-1)) ## drop USub@71": "the torques are (B, n) in the loop (a run alone is a batch of one), so axis 1 is axis -1",  # noqa: E501
        "if B == 1 and (not events or isinstance(events[0], dict)): ## const 1->0@12": "the loop always stacks its supervisor, whose event_dicts() is one list per run: the flat-list branch is never taken",  # noqa: E501
    },
}
for _module, _reasons in _BATCHED.items():
    EQUIVALENT.setdefault(_module, {}).update(_reasons)

_COPY_DIRS = ("src", "tests", "urdf", "configs", "scripts")
_COPY_FILES = ("pyproject.toml", "README.md")

_BINOP_SWAP: dict[type, list[type]] = {
    ast.Add: [ast.Sub],
    ast.Sub: [ast.Add],
    ast.Mult: [ast.Div],
    ast.Div: [ast.Mult],
    ast.FloorDiv: [ast.Div],
    ast.Mod: [ast.Mult],
    ast.Pow: [ast.Mult],
}
_CMP_SWAP: dict[type, type] = {
    ast.Lt: ast.LtE,
    ast.LtE: ast.Lt,
    ast.Gt: ast.GtE,
    ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq,
    ast.NotEq: ast.Eq,
    ast.Is: ast.IsNot,
    ast.IsNot: ast.Is,
    ast.In: ast.NotIn,
    ast.NotIn: ast.In,
}
_NAME_SWAP = {
    "min": "max",
    "max": "min",
    "minimum": "maximum",
    "maximum": "minimum",
    "amin": "amax",
    "amax": "amin",
    "any": "all",
    "all": "any",
    "floor": "ceil",
    "ceil": "floor",
}
_NONCOMMUTATIVE = {"subtract", "divide", "power", "arctan2", "atan2", "dot", "matmul", "cross"}
_NONCOMMUTATIVE |= {"solve"}
_NUMERIC_RETURN = ("float", "ndarray", "NDArray", "ArrayLike")


@dataclasses.dataclass
class Mutant:
    """One mutant: where, what, and the replacement text of one source segment.

    Attributes:
        index: position in the module's list of mutants.
        line: 1-based line of the mutated node.
        col: 0-based column of the mutated node.
        end_line: last line of the mutated node.
        end_col: end column of the mutated node.
        op: the operator, e.g. ``"Add->Sub"``.
        replacement: the new source text of the segment.
        original_line: the original source line (stripped).
        mutated_line: the mutated source line (stripped, first line only).
        occurrence: how many mutants before this one have the same line text, column and op.
    """

    index: int
    line: int
    col: int
    end_line: int
    end_col: int
    op: str
    replacement: str
    original_line: str = ""
    mutated_line: str = ""
    occurrence: int = 0

    @property
    def key(self) -> str:
        """A key stable under edits elsewhere in the file: the line's text, column and operator.

        ``#k`` is appended for the k-th repetition of the same text, column and operator.
        """
        base = f"{self.original_line} ## {self.op}@{self.col}"
        return f"{base} #{self.occurrence}" if self.occurrence else base


def _bin_name(op: ast.AST) -> str:
    return type(op).__name__


def _parents(tree: ast.AST) -> dict[ast.AST, ast.AST]:
    parents: dict[ast.AST, ast.AST] = {}
    for node in ast.walk(tree):
        for child in ast.iter_child_nodes(node):
            parents[child] = node
    return parents


def _excluded_nodes(tree: ast.AST, include_guards: bool) -> set[int]:
    """Ids of nodes not to mutate: docstrings, f-strings, annotations, __all__, raise guards."""
    skip: set[int] = set()

    def skip_subtree(node: ast.AST | None) -> None:
        if node is not None:
            skip.update(id(n) for n in ast.walk(node))

    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr):
            skip_subtree(node)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            skip_subtree(node.returns)
            for arg in node.args.args + node.args.kwonlyargs + node.args.posonlyargs:
                skip_subtree(arg.annotation)
        elif isinstance(node, ast.AnnAssign):
            skip_subtree(node.annotation)
        elif isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            skip_subtree(node)
        elif isinstance(node, ast.Raise):
            skip_subtree(node)
        elif (
            not include_guards
            and isinstance(node, ast.If)
            and all(isinstance(s, ast.Raise) for s in node.body)
        ):
            skip_subtree(node.test)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            if node.func.attr in ("warn", "debug", "info", "warning", "error"):
                skip_subtree(node)
    return skip


def _negated_const(value: object) -> list[object]:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return []
    if value == 0:
        return [type(value)(1)]
    if value == 1:
        return [type(value)(0)]
    if value == 2:
        return [type(value)(1)]
    return [value * 2]


def _returns_numeric(func: ast.AST | None) -> bool:
    if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)) or func.returns is None:
        return False
    text = ast.unparse(func.returns)
    bad = ("tuple", "dict", "list", "str", "bool", "None", "|")
    return any(t in text for t in _NUMERIC_RETURN) and not any(b in text for b in bad)


def generate_mutants(source: str, include_guards: bool = False) -> list[Mutant]:
    """Return every mutant of a module's source, in source order.

    Args:
        source: the module's source text.
        include_guards: also mutate the conditions of ``if ...: raise`` guards.
    """
    tree = ast.parse(source)
    parents = _parents(tree)
    skip = _excluded_nodes(tree, include_guards)
    found: list[tuple[ast.AST, str, ast.AST, bool]] = []  # (node, op, new node, is statement)

    def enclosing_function(node: ast.AST) -> ast.AST | None:
        while node in parents:
            node = parents[node]
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                return node
        return None

    for node in ast.walk(tree):
        if id(node) in skip or not hasattr(node, "lineno"):
            continue
        if isinstance(node, ast.BinOp):
            for new_op in _BINOP_SWAP.get(type(node.op), []):
                new = copy.deepcopy(node)
                new.op = new_op()
                found.append((node, f"{_bin_name(node.op)}->{new_op.__name__}", new, False))
            if isinstance(node.op, (ast.Add, ast.Sub)):
                found.append((node, f"drop {_bin_name(node.op)} right", node.left, False))
                if isinstance(node.op, ast.Add) and not isinstance(node.left, ast.Constant):
                    found.append((node, "drop Add left", node.right, False))
        elif isinstance(node, ast.AugAssign):
            for new_op in _BINOP_SWAP.get(type(node.op), []):
                if isinstance(node.op, ast.Pow):
                    continue
                new = copy.deepcopy(node)
                new.op = new_op()
                found.append((node, f"{_bin_name(node.op)}=->{new_op.__name__}=", new, True))
        elif isinstance(node, ast.Compare):
            for k, cmp_op in enumerate(node.ops):
                if type(cmp_op) in _CMP_SWAP:
                    new = copy.deepcopy(node)
                    new_type = _CMP_SWAP[type(cmp_op)]
                    new.ops[k] = new_type()
                    found.append(
                        (node, f"{type(cmp_op).__name__}->{new_type.__name__}", new, False)
                    )
        elif isinstance(node, ast.Constant):
            parent = parents.get(node)
            if isinstance(parent, ast.UnaryOp) and isinstance(parent.op, ast.USub):
                continue  # -c: the UnaryOp mutation and the constant's own below cover it
            for value in _negated_const(node.value):
                found.append((node, f"const {node.value!r}->{value!r}", ast.Constant(value), False))
        elif isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                found.append((node, "drop USub", node.operand, False))
                if isinstance(node.operand, ast.Constant):
                    for value in _negated_const(node.operand.value):
                        found.append(
                            (
                                node,
                                f"const -{node.operand.value!r}->-{value!r}",
                                ast.UnaryOp(ast.USub(), ast.Constant(value)),
                                False,
                            )
                        )
            elif isinstance(node.op, ast.Not):
                found.append((node, "drop Not", node.operand, False))
        elif isinstance(node, ast.BoolOp):
            other = ast.Or if isinstance(node.op, ast.And) else ast.And
            new = copy.deepcopy(node)
            new.op = other()
            found.append((node, f"{_bin_name(node.op)}->{other.__name__}", new, False))
        elif isinstance(node, ast.Call):
            func = node.func
            fname = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
            positional = [a for a in node.args if not isinstance(a, ast.Starred)]
            if len(positional) == len(node.args):
                if fname in _NONCOMMUTATIVE and len(node.args) >= 2:
                    new = copy.deepcopy(node)
                    new.args[0], new.args[1] = new.args[1], new.args[0]
                    found.append((node, f"swap args of {fname}", new, False))
                elif fname == "clip" and len(node.args) == 3:
                    new = copy.deepcopy(node)
                    new.args[1], new.args[2] = new.args[2], new.args[1]
                    found.append((node, "swap bounds of clip", new, False))
            if fname in _NAME_SWAP:
                new_func = copy.deepcopy(func)
                if isinstance(new_func, ast.Attribute):
                    new_func.attr = _NAME_SWAP[fname]
                else:
                    new_func.id = _NAME_SWAP[fname]
                found.append((func, f"{fname}->{_NAME_SWAP[fname]}", new_func, False))
        elif isinstance(node, ast.Return) and node.value is not None:
            if _returns_numeric(enclosing_function(node)):
                new = ast.Return(ast.UnaryOp(ast.USub(), node.value))
                found.append((node, "return -x", new, True))

    lines = source.splitlines()
    original_dump = ast.dump(tree)
    mutants: list[Mutant] = []
    found.sort(key=lambda f: (f[0].lineno, f[0].col_offset, f[1]))
    for node, op, new, statement in found:
        text = ast.unparse(new)
        extra = "\n" * (node.end_lineno - node.lineno)
        replacement = text + extra if statement else f"({text}{extra})"
        mutant = Mutant(
            index=len(mutants),
            line=node.lineno,
            col=node.col_offset,
            end_line=node.end_lineno,
            end_col=node.end_col_offset,
            op=op,
            replacement=replacement,
            original_line=lines[node.lineno - 1].strip(),
        )
        mutated = apply_mutant(source, mutant)
        try:
            mutated_tree = ast.parse(mutated)
        except SyntaxError:
            continue
        if ast.dump(mutated_tree) == original_dump:
            continue  # a no-op (e.g. a parenthesised identity)
        mutant.mutated_line = mutated.splitlines()[node.lineno - 1].strip()
        mutants.append(mutant)
    seen: dict[str, int] = {}
    for k, mutant in enumerate(mutants):
        mutant.index = k
        mutant.occurrence = seen.get(mutant.key, 0)
        seen[mutant.key] = mutant.occurrence + 1
    return mutants


def apply_mutant(source: str, mutant: Mutant) -> str:
    """Return the source with the mutant's segment replaced (every other character unchanged)."""
    lines = source.splitlines(keepends=True)
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line))

    # ast columns are UTF-8 byte offsets: convert them to character offsets on their line.
    def offset(line: int, col: int) -> int:
        text = lines[line - 1]
        return starts[line - 1] + len(text.encode("utf-8")[:col].decode("utf-8"))

    begin = offset(mutant.line, mutant.col)
    end = offset(mutant.end_line, mutant.end_col)
    return source[:begin] + mutant.replacement + source[end:]


def sample(mutants: list[Mutant], maximum: int | None) -> list[Mutant]:
    """Return at most ``maximum`` mutants, evenly spread over the list (deterministic)."""
    if maximum is None or len(mutants) <= maximum:
        return list(mutants)
    step = len(mutants) / maximum
    return [mutants[int(k * step)] for k in range(maximum)]


def module_file(root: Path, module: str) -> Path:
    """The source file of a dotted module name under ``root/src``."""
    base = root / "src" / Path(*module.split("."))
    return base / "__init__.py" if base.is_dir() else base.with_suffix(".py")


def default_tests(root: Path, module: str) -> list[str]:
    """The default test files of a module (and its ``tests/test_science_*.py`` if present)."""
    if module not in DEFAULT_TESTS:
        raise SystemExit(f"no default tests for {module}; give --tests")
    tests = list(DEFAULT_TESTS[module])
    science = f"tests/test_science_{module.rsplit('.', 1)[-1]}.py"
    if (root / science).exists():
        tests.insert(0, science)  # first: with -x, a mutant it kills costs only its run
    return [t for t in tests if (root / t).exists()]


def make_workdir(workdir: Path | None) -> Path:
    """Copy the repository's code and tests to ``workdir`` (a new temp dir by default)."""
    if workdir is None:
        workdir = Path(tempfile.mkdtemp(prefix="exopin-mutation-"))
    workdir = workdir.resolve()
    if workdir == ROOT or ROOT in workdir.parents and workdir.parts[len(ROOT.parts)] == "src":
        raise SystemExit("refusing to mutate the repository itself: choose another --workdir")
    workdir.mkdir(parents=True, exist_ok=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", ".pytest_cache")
    for name in _COPY_DIRS:
        if (ROOT / name).is_dir():
            shutil.rmtree(workdir / name, ignore_errors=True)
            shutil.copytree(ROOT / name, workdir / name, ignore=ignore)
    for name in _COPY_FILES:
        if (ROOT / name).is_file():
            shutil.copy2(ROOT / name, workdir / name)
    return workdir


def _wrapper(workdir: Path, args: list[str]) -> list[str]:
    code = (
        "import sys; sys.meta_path=[f for f in sys.meta_path if 'editable' not in "
        "repr(f).lower()]; "
        f"sys.path.insert(0, {str(workdir / 'src')!r}); "
        "import exopin, pathlib; "
        f"assert pathlib.Path(exopin.__file__).resolve().is_relative_to({str(workdir)!r}), "
        "exopin.__file__; "
        f"import pytest; sys.exit(pytest.main({args!r}))"
    )
    return [sys.executable, "-c", code]


def _env(workdir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(workdir / "src")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.setdefault("MPLBACKEND", "Agg")
    return env


def run_tests(workdir: Path, tests: list[str], timeout: float) -> tuple[str, float, str]:
    """Run the tests once in the copy; return (``"passed"``/``"failed"``/``"timeout"``, s, tail)."""
    args = ["-x", "-q", "-p", "no:cacheprovider", *tests]
    start = time.monotonic()
    try:
        proc = subprocess.run(
            _wrapper(workdir, args),
            cwd=workdir,
            env=_env(workdir),
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return "timeout", time.monotonic() - start, ""
    tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-3:])
    return ("passed" if proc.returncode == 0 else "failed"), time.monotonic() - start, tail


def _clear_pycache(workdir: Path) -> None:
    for cache in (workdir / "src").rglob("__pycache__"):
        shutil.rmtree(cache, ignore_errors=True)


def run_module(
    module: str,
    tests: list[str] | None,
    maximum: int | None,
    workdir: Path,
    timeout_factor: float,
    include_guards: bool,
    rerun: dict | None = None,
) -> dict:
    """Mutate one module in the copy and return the results.

    Args:
        module: dotted module name.
        tests: test files (None: :func:`default_tests`).
        maximum: run at most this many mutants, sampled evenly (:func:`sample`).
        workdir: the repository copy (see :func:`make_workdir`).
        timeout_factor: a run longer than this × the unmutated run (at least 20 s), and again
            longer than 3× that on a retry, counts as killed.
        include_guards: also mutate ``if ...: raise`` guards.
        rerun: the results of an earlier run of the same source: only its survivors are run
            again, its killed mutants are kept as killed (tests were only added since, so a
            mutant that failed a test still fails it).
    """
    target = module_file(workdir, module)
    backup = target.with_name(target.name + ".orig")
    if backup.exists():  # a previous run was killed before it could restore
        shutil.copy2(backup, target)
        backup.unlink()
    tests = tests or default_tests(workdir, module)
    source = target.read_text()
    all_mutants = generate_mutants(source, include_guards)
    chosen = sample(all_mutants, maximum)
    previous: dict[str, dict] = {}
    if rerun is not None:
        if rerun["source_sha256"] != hashlib.sha256(source.encode()).hexdigest():
            print(f"{module}: the source changed since the earlier run; sampling anew", flush=True)
            chosen = sample(all_mutants, maximum or rerun["run"])
        else:
            # Same source, same (deterministic) list of mutants: match them by index.
            # Kills by timeout are run again (they may have been load, not the mutant).
            previous = {
                r["index"]: r
                for r in rerun["mutants"]
                if r["status"] == "killed" and not r.get("timeout")
            }
            chosen = [all_mutants[r["index"]] for r in rerun["mutants"]]
    _clear_pycache(workdir)
    status, baseline, tail = run_tests(workdir, tests, timeout=600)
    if status != "passed":
        raise SystemExit(f"the unmutated tests do not pass in {workdir}:\n{tail}")
    timeout = max(20.0, timeout_factor * baseline)
    print(
        f"{module}: {len(all_mutants)} mutants, running {len(chosen)}; tests {' '.join(tests)} "
        f"(baseline {baseline:.1f} s, timeout {timeout:.0f} s)",
        flush=True,
    )
    equivalent = EQUIVALENT.get(module, {})
    results = []
    shutil.copy2(target, backup)
    try:
        for mutant in chosen:
            if mutant.index in previous:
                results.append(
                    {
                        **previous[mutant.index],
                        "key": mutant.key,
                        "equivalent": equivalent.get(mutant.key),
                    }
                )
                continue
            target.write_text(apply_mutant(source, mutant))
            status, seconds, tail = run_tests(workdir, tests, timeout)
            if status == "timeout":  # on a shared machine a slow run is not yet a kill: retry
                status, seconds, tail = run_tests(workdir, tests, 3.0 * timeout)
            outcome = {"passed": "survived", "failed": "killed", "timeout": "killed"}[status]
            results.append(
                {
                    **dataclasses.asdict(mutant),
                    "key": mutant.key,
                    "status": outcome,
                    "timeout": status == "timeout",
                    "seconds": round(seconds, 2),
                    "equivalent": equivalent.get(mutant.key),
                }
            )
            mark = "." if outcome == "killed" else ("e" if mutant.key in equivalent else "S")
            print(mark, end="", flush=True)
    finally:
        shutil.copy2(backup, target)
        backup.unlink()
    print()
    killed = sum(r["status"] == "killed" for r in results)
    n_equivalent = sum(r["status"] == "survived" and r["equivalent"] is not None for r in results)
    return {
        "module": module,
        "file": str(module_file(ROOT, module).relative_to(ROOT)),
        "source_sha256": hashlib.sha256(source.encode()).hexdigest(),
        "tests": tests,
        "total_mutants": len(all_mutants),
        "run": len(results),
        "sampled": len(chosen) < len(all_mutants),
        "killed": killed,
        "equivalent": n_equivalent,
        "score": killed / max(1, len(results) - n_equivalent),
        "mutants": results,
    }


def print_summary(result: dict) -> None:
    """Print a module's score and its survivors."""
    survivors = [r for r in result["mutants"] if r["status"] == "survived"]
    print(
        f"{result['module']}: killed {result['killed']}/{result['run']} "
        f"({result['equivalent']} equivalent) score {100 * result['score']:.1f} %"
        + (f" [sampled from {result['total_mutants']}]" if result["sampled"] else "")
    )
    for r in survivors:
        tag = f"  [equivalent: {r['equivalent']}]" if r["equivalent"] else ""
        print(f"  SURVIVED {result['file']}:{r['line']} {r['op']}: {r['mutated_line']}{tag}")


def _load(directory: Path | None) -> dict[str, dict]:
    if directory is None or not directory.is_dir():
        return {}
    out = {}
    for path in sorted(directory.glob("*.json")):
        data = json.loads(path.read_text())
        out[data["module"]] = data
    return out


def _why(module: str, mutant: dict) -> tuple[str, str]:
    """(kind, reason) of a survivor: ``equivalent``, ``accepted`` or ``open``."""
    key = mutant["key"]
    reason = EQUIVALENT.get(module, {}).get(key) or mutant.get("equivalent")
    if reason:
        return "equivalent", reason
    if key in ACCEPTED.get(module, {}):
        return "accepted", ACCEPTED[module][key]
    return "open", "not killed yet"


def write_report(path: Path, before_dir: Path | None, after_dir: Path | None) -> str:
    """Write the Markdown summary of a before and an after run (JSON directories).

    Equivalent and accepted survivors are classified with the current :data:`EQUIVALENT` and
    :data:`ACCEPTED` tables (so a classification does not need a new run).
    """
    before, after = _load(before_dir), _load(after_dir)
    order = list(DEFAULT_TESTS) + sorted((set(before) | set(after)) - set(DEFAULT_TESTS))
    rows = [
        "| module | mutants run / generated | killed before | killed after | equivalent | "
        "survivors after (not equivalent) | score after |",
        "|---|---|---|---|---|---|---|",
    ]
    details: list[str] = []
    not_run: list[str] = []
    outdated: list[str] = []
    for module in order:
        b, a = before.get(module), after.get(module)
        if b is None and a is None:
            not_run.append(f"`{module}`")
            continue
        ref = a or b

        def killed(d: dict | None) -> str:
            if d is None:
                return "—"
            slow = sum(bool(r.get("timeout")) for r in d["mutants"] if r["status"] == "killed")
            note = f", {slow} by timeout" if slow else ""
            return f"{d['killed']} ({100 * d['killed'] / max(1, d['run']):.0f} %{note})"

        survivors = [r for r in ref["mutants"] if r["status"] == "survived"]
        kinds = [_why(module, r) for r in survivors]
        n_equivalent = sum(kind == "equivalent" for kind, _ in kinds)
        n_other = len(survivors) - n_equivalent
        score = "—"
        if a is not None:
            score = f"{100 * a['killed'] / max(1, a['run'] - n_equivalent):.0f} %"
        changed = b is not None and a is not None and b["source_sha256"] != a["source_sha256"]
        current = ROOT / ref["file"]
        if (
            current.is_file()
            and ref["source_sha256"] != hashlib.sha256(current.read_text().encode()).hexdigest()
        ):
            outdated.append(module)
        rows.append(
            f"| `{module}`{' (source changed)' if changed else ''}"
            f"{' (measured on an earlier source)' if module in outdated else ''} | "
            f"{ref['run']} / {ref['total_mutants']} | {killed(b)} | {killed(a)} | "
            f"{n_equivalent} | {n_other} | {score} |"
        )
        if survivors:
            details.append(f"\n### `{module}`\n")
            for r, (kind, why) in zip(survivors, kinds, strict=True):
                snippet = r["mutated_line"].replace("|", "\\|")
                details.append(
                    f"- `{ref['file']}:{r['line']}` {r['op']}: `{snippet}` — {kind}: {why}"
                )
    text = "\n".join(
        [
            "# Mutation testing of the core",
            "",
            "<!-- Generated by tools/mutation.py --report; do not edit by hand. -->",
            "",
            "Generated by `python tools/mutation.py --report docs/mutation.md --before "
            f"{before_dir} --after {after_dir}` from the JSON files of two runs. Each mutant "
            "changes one node of one core module (operators listed in the docstring of "
            "`tools/mutation.py`) and is run against the module's test files (`DEFAULT_TESTS` "
            "in the tool, plus `tests/test_science_<module>.py` in the after run). *Killed*: a "
            "test fails or the run times out. Where *run* < *generated*, the mutants were "
            "sampled evenly (`--max`) to keep a module's run under ~8 minutes on a shared "
            "2-core machine; the after run re-ran the same mutants (`--rerun`: only the "
            "survivors of the before run are run again, killed ones stay killed since tests were "
            "only added; kills by timeout are run again). *Score after* = killed / (run − "
            "equivalent). The before runs counted a first timeout (3× the unmutated run) as a "
            "kill; the tool now retries a timeout once with 3× the time first.",
            "",
            "Run one module: `python tools/mutation.py --module exopin.control.asmc "
            "--json out.json` (on a temporary copy of the repository; `src/` is never written).",
            "",
            *rows,
            "",
            f"Not run yet: {', '.join(not_run)}." if not_run else "",
            "",
            (
                "Measured on an earlier source than the current one (the module changed since "
                "its after run; its tests still pass, but new mutants may survive): "
                + ", ".join(f"`{m}`" for m in outdated)
                + ". Re-run one with `python tools/mutation.py --module NAME --json "
                "docs/mutation/after/NAME.json --max 40`."
            )
            if outdated
            else "",
            "",
            "## Survivors after, with why" if details else "",
            *details,
            "",
        ]
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return text


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--module", action="append", help="dotted module name (repeatable)")
    parser.add_argument("--tests", nargs="+", help="test files (default: DEFAULT_TESTS)")
    parser.add_argument("--max", type=int, help="run at most N mutants, sampled evenly")
    parser.add_argument("--json", type=Path, help="write results here (one module)")
    parser.add_argument("--json-dir", type=Path, help="write <module>.json here (many modules)")
    parser.add_argument("--workdir", type=Path, help="copy of the repository (default: temp)")
    parser.add_argument("--timeout-factor", type=float, default=3.0)
    parser.add_argument("--include-guards", action="store_true")
    parser.add_argument(
        "--rerun",
        type=Path,
        help="JSON file or directory of an earlier run: re-run only its survivors",
    )
    parser.add_argument("--list", action="store_true", help="print the module → tests mapping")
    parser.add_argument("--count", action="store_true", help="only count the mutants")
    parser.add_argument("--report", type=Path, help="write the Markdown report here")
    parser.add_argument("--before", type=Path, help="directory of JSON files before")
    parser.add_argument("--after", type=Path, help="directory of JSON files after")
    args = parser.parse_args(argv)
    # A SIGTERM (kill PID) unwinds like Ctrl-C, so that the finally of run_module restores.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    if args.list:
        for module in DEFAULT_TESTS:
            print(f"{module}: {' '.join(default_tests(ROOT, module))}")
        return 0
    if args.report:
        print(write_report(args.report, args.before, args.after))
        return 0
    if not args.module:
        parser.error("give --module (or --list / --report)")
    if args.count:
        for module in args.module:
            source = module_file(ROOT, module).read_text()
            print(f"{module}: {len(generate_mutants(source, args.include_guards))} mutants")
        return 0
    if args.json and len(args.module) > 1:
        parser.error("--json takes one module; use --json-dir for several")
    workdir = make_workdir(args.workdir)
    print(f"working copy: {workdir}", flush=True)
    for module in args.module:
        rerun = None
        if args.rerun is not None:
            path = args.rerun / f"{module}.json" if args.rerun.is_dir() else args.rerun
            rerun = json.loads(path.read_text()) if path.exists() else None
        result = run_module(
            module,
            args.tests,
            args.max,
            workdir,
            args.timeout_factor,
            args.include_guards,
            rerun,
        )
        print_summary(result)
        out = args.json or (args.json_dir / f"{module}.json" if args.json_dir else None)
        if out is not None:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
