"""Stacked grid expressions of the design SDP: coefficient variables to batched LMIs.

One layout per structure: ``"diagonal"`` (variables (m, n), each LMI a set of scalar inequalities)
or ``"full"`` (variables (m, p) in svec coordinates, p = n(n+1)/2, each LMI one batched PSD
constraint of shape (k, n, n)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import cvxpy as cp


def _svec_map(n: int) -> np.ndarray:
    """S (p, n²): vec(X) = svec(X) @ S, svec with √2 on off-diagonals (‖svec X‖ = ‖X‖_F)."""
    rows, cols = np.triu_indices(n)
    smap = np.zeros((len(rows), n * n))
    for k, (i, j) in enumerate(zip(rows, cols, strict=True)):
        if i == j:
            smap[k, i * n + i] = 1.0
        else:
            smap[k, i * n + j] = smap[k, j * n + i] = 1.0 / np.sqrt(2.0)
    return smap


class Lift:
    """Maps coefficient variables to stacked grid values, for one structure (diagonal or full)."""

    def __init__(self, n: int, structure: str):
        self.n, self.structure = n, structure
        self.smap = _svec_map(n) if structure == "full" else None
        self.width = n if structure == "diagonal" else n * (n + 1) // 2

    def to_coords(self, mats: np.ndarray) -> np.ndarray:
        """(k, n, n) symmetric matrices → (k, width) coordinates of the variables."""
        if self.structure == "diagonal":
            return np.einsum("kii->ki", mats)
        return mats.reshape(len(mats), -1) @ np.linalg.pinv(self.smap)

    def to_matrices(self, coords: np.ndarray) -> np.ndarray:
        """(k, width) coordinates → (k, n, n) matrices."""
        if self.structure == "diagonal":
            return coords[:, :, None] * np.eye(self.n)
        return (coords @ self.smap).reshape(len(coords), self.n, self.n)

    def identity(self, k: int) -> np.ndarray:
        """The identity in the expression layout, stacked k times."""
        eye = np.ones(self.n) if self.structure == "diagonal" else np.eye(self.n).ravel()
        return np.tile(eye, (k, 1))

    def expr(self, basis: np.ndarray, var: cp.Variable) -> cp.Expression:
        """Grid values B @ X in the expression layout: (k, n) diagonal or (k, n²) full."""
        out = basis @ var
        return out if self.structure == "diagonal" else out @ self.smap

    def layout(self, mats: np.ndarray) -> np.ndarray:
        """(k, n, n) constant matrices in the expression layout."""
        if self.structure == "diagonal":
            return np.einsum("kii->ki", mats)
        return mats.reshape(len(mats), -1)

    def psd(self, expr: cp.Expression) -> cp.Constraint:
        """The constraint "expr ⪰ 0" for every stacked matrix."""
        import cvxpy as cp

        if self.structure == "diagonal":
            return expr >= 0
        k = expr.shape[0]
        return cp.PSD(cp.reshape(expr, (k, self.n, self.n), order="C"))
