r"""The impedance outer loop's input checks and naming, against hand-built matrices.

Written for the mutants of ``exopin.control.admittance`` that the older tests let through
(``docs/mutation.md``): the symmetry check's relative threshold and its guard for an all-zero
matrix, the strictness of the positive-definiteness check, the refusal of a 2-D table, and the
default name. The closed-form behaviour of the loop itself (exact steady state, passivity, the
energy tank's balance) is checked in tests/test_controllers.py and tests/test_energy.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from exopin.control.admittance import FixedImpedance, ImpedanceController, TabulatedImpedance
from exopin.control.base import Controller
from exopin.errors import ImpedanceError


class Zero(Controller):
    """An inner controller that asks for nothing."""

    name = "zero"

    def __init__(self, n):
        self.n = n

    def reset(self, dt):
        pass

    def step(self, m):
        return np.zeros(self.n)


SPD = np.array([[100.0, 10.0], [10.0, 50.0]])  # eigenvalues ≈ 48, 102: well inside SPD


def test_asymmetry_below_one_part_in_a_billion_of_the_largest_entry_is_accepted():
    # 1e-8 off on entries of 100: 1e-10 relative, below the documented 1e-9 threshold (a
    # rounding-level asymmetry a design written to a file and read back may carry).
    nearly = SPD.copy()
    nearly[0, 1] += 1e-8
    FixedImpedance(nearly, SPD, SPD)


def test_asymmetry_above_one_part_in_a_billion_is_refused_with_symmetrise_hint():
    off = SPD.copy()
    off[0, 1] += 1e-5  # 1e-7 relative: 100× the threshold
    with pytest.raises(ImpedanceError, match="not symmetric.*symmetrise"):
        FixedImpedance(off, SPD, SPD)


def test_all_zero_matrix_is_refused_as_not_positive_definite_not_as_asymmetric():
    # A zero damping matrix is symmetric; what is wrong with it is definiteness. (The symmetry
    # threshold is relative to the largest entry, guarded against a zero scale.)
    with pytest.raises(ImpedanceError, match="not positive definite"):
        FixedImpedance(SPD, np.zeros((2, 2)), SPD)


def test_singular_positive_semidefinite_matrix_is_refused():
    # diag(1, 0): smallest eigenvalue exactly 0, semidefinite but not definite: a joint with
    # no stiffness at all would drift under any constant τ_e (K_d⁻¹ does not exist).
    singular = np.diag([1.0, 0.0])
    assert np.linalg.eigvalsh(singular)[0] == 0.0
    with pytest.raises(ImpedanceError, match="not positive definite"):
        FixedImpedance(SPD, SPD, singular)


def test_tabulated_impedance_refuses_a_single_matrix_instead_of_a_table():
    # (n, n) arrays are one sample, not a (k, n, n) table: refused with the count it needs,
    # even when period = dt would make a table of one sample fit.
    with pytest.raises(ImpedanceError, match="k = period/dt samples"):
        TabulatedImpedance(0.001, 0.001, SPD, SPD, SPD)


def test_default_name_prefixes_imp_to_the_inner_controllers_name():
    ctrl = ImpedanceController(Zero(2), FixedImpedance(SPD, SPD, SPD))
    assert ctrl.name == "imp-zero"
    assert ImpedanceController(Zero(2), FixedImpedance(SPD, SPD, SPD), name="mine").name == "mine"


def test_no_energy_dissipated_before_the_first_tick():
    ctrl = ImpedanceController(Zero(2), FixedImpedance(SPD, SPD, SPD))
    assert ctrl.dissipated == 0.0
    ctrl.reset(0.001)
    assert ctrl.dissipated == 0.0


def test_a_batch_keeps_the_name_its_members_share():
    members = [
        ImpedanceController(Zero(2), FixedImpedance(SPD, SPD, SPD), name="mine") for _ in range(2)
    ]
    assert ImpedanceController.stack(members).name == "mine"
