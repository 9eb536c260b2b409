"""A batch of runs whose controllers differ: groups of one kind, each stacked, side by side.

:meth:`Controller.stack` batches controllers of one kind (one class; for an impedance wrapper,
one inner class too). A comparison runs several kinds in one world (IMP-ASMC, SMC, CTC...), and
its runs can still share one closed loop: :func:`stack_controllers` splits the members into
consecutive groups of one kind, stacks each group, and :class:`MixedBatch` steps each group on
its rows of the batch. The rows of a group are a slice, so the group sees views of the batch's
arrays (nothing is copied in) and its torque is written into its rows; a group is exactly the
stacked controller it would be alone, so every run stays bit-identical to the same run alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from exopin.control.admittance import ImpedanceController
from exopin.control.base import Controller, Measurement
from exopin.errors import ConfigError

__all__ = ["MixedBatch", "kind", "stack_controllers"]


def kind(controller: Controller) -> tuple[object, ...]:
    """What must agree for controllers to stack.

    The class; for an impedance wrapper also the kind of impedance, whether it has an energy
    tank, and its inner controller's kind.
    """
    if isinstance(controller, ImpedanceController):
        tank = controller.tank is not None
        return (type(controller), type(controller.impedance), tank, *kind(controller.inner))
    return (type(controller),)


def groups(members: Sequence[Controller]) -> list[slice]:
    """The consecutive runs of members of one :func:`kind`, as slices of the batch."""
    out, start = [], 0
    for b in range(1, len(members) + 1):
        if b == len(members) or kind(members[b]) != kind(members[start]):
            out.append(slice(start, b))
            start = b
    return out


def stack_controllers(members: Sequence[Controller]) -> Controller:
    """One controller for a batch: the members' stack if of one kind, else a :class:`MixedBatch`.

    Raises:
        ConfigError: an empty batch, or members of one kind that cannot be stacked (the
            controller's own ``stack`` says why).
    """
    members = list(members)
    if not members:
        raise ConfigError("a batch needs at least one controller")
    parts = groups(members)
    if len(parts) == 1:
        return type(members[0]).stack(members)
    return MixedBatch([type(members[s.start]).stack(members[s]) for s in parts], parts)


class MixedBatch(Controller):
    """Groups of stacked controllers of different kinds, each on its slice of the batch.

    Args:
        parts: the stacked controller of each group.
        slices: each group's rows of the batch (consecutive, covering it in order).

    Attributes:
        parts, slices: as given.
        batch: the number of runs.
    """

    name = "mixed"

    def __init__(self, parts: Sequence[Controller], slices: Sequence[slice]):
        self.parts, self.slices = list(parts), list(slices)
        self.batch = self.slices[-1].stop
        self.n = getattr(self.parts[0], "n", None)
        self._m: Measurement | None = None
        self._views: list[Measurement] = []
        self._tau: np.ndarray | None = None

    def reset(self, dt: float) -> None:
        """Reset every group."""
        for part in self.parts:
            part.reset(dt)
        self._m = None

    def _bind(self, m: Measurement) -> None:
        """Give each group a Measurement whose arrays are views of its rows of ``m``."""
        self._views = [m.view(s) for s in self.slices]
        self._tau = np.empty_like(m.q)
        self._m = m

    def step(self, m: Measurement) -> np.ndarray:
        """Each group's torque on its rows, (B, n) (an impedance group rewrites its θ_r rows)."""
        if m is not self._m:
            self._bind(m)
        tau, t = self._tau, m.t
        for part, s, view in zip(self.parts, self.slices, self._views, strict=True):
            view.t = t
            tau[s] = part.step(view)
        return tau
