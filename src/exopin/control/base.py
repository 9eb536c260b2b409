"""The controller protocol: reset, then one step from measurements to torque.

Saturation, logging and timing live in the closed loop (:mod:`exopin.simulation.loop`), once; a
controller only maps what the robot measures to the torque it asks for. Controllers hold their
own integrator states (sliding integrals, adaptive gains) and must be :meth:`Controller.reset`
before a run.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence

import numpy as np

from exopin.errors import ConfigError
from exopin.io.validation import joint_array


class Measurement:
    """What a controller sees at one control tick, for one run or a batch of runs.

    The closed loop owns one instance and updates its arrays in place every tick (no per-step
    allocation); a controller must not keep references to these arrays across steps.

    Args:
        n: number of joints.
        batch: None for one run (arrays of shape (n,)), or B for a batch of B runs advanced
            together (arrays of shape (B, n), one row per run; see :class:`Controller`).

    Attributes:
        t: time [s] (one time for every run of a batch: they share the control grid).
        q: measured joint angles θ (encoder, with noise) [rad], shape (n,) or (B, n).
        qd: estimated joint velocities (the extended state observer's ẑ2) [rad/s].
        q_ref: the reference the controller tracks [rad]: θ_d for a pure controller; an impedance
            wrapper replaces it by θ_r before calling its inner controller.
        qd_ref: its first derivative [rad/s].
        qdd_ref: its second derivative [rad/s²].
        tau_e: measured interaction torque (cuff sensor, with noise) [N·m].
        tau_prev: the torque applied at the previous tick, after saturation [N·m].
    """

    __slots__ = ("t", "q", "qd", "q_ref", "qd_ref", "qdd_ref", "tau_e", "tau_prev")

    def __init__(self, n: int, batch: int | None = None):
        shape = (n,) if batch is None else (int(batch), n)
        self.t = 0.0
        self.q = np.zeros(shape)
        self.qd = np.zeros(shape)
        self.q_ref = np.zeros(shape)
        self.qd_ref = np.zeros(shape)
        self.qdd_ref = np.zeros(shape)
        self.tau_e = np.zeros(shape)
        self.tau_prev = np.zeros(shape)

    @property
    def batch(self) -> int | None:
        """B for a batch, None for one run."""
        return None if self.q.ndim == 1 else self.q.shape[0]

    def copy(self) -> Measurement:
        """Return an independent copy (for tests and debugging)."""
        other = Measurement(self.q.shape[-1], self.batch)
        other.t = self.t
        for name in self.__slots__[1:]:
            getattr(other, name)[:] = getattr(self, name)
        return other

    def view(self, rows: int | slice) -> Measurement:
        """A Measurement whose arrays are views of ``rows`` of this batch's (nothing copied).

        An int gives a Measurement of one run, a slice one of a smaller batch; what a controller
        writes into it (an impedance wrapper's θ_r) reaches this Measurement. ``t`` is copied:
        set it on the view each tick.
        """
        other = Measurement.__new__(Measurement)
        other.t = self.t
        for name in self.__slots__[1:]:
            setattr(other, name, getattr(self, name)[rows])
        return other

    def row(self, b: int) -> Measurement:
        """Run b of a batch as a Measurement of one run (a copy)."""
        other = Measurement(self.q.shape[-1])
        other.t = self.t
        for name in self.__slots__[1:]:
            getattr(other, name)[:] = getattr(self, name)[b]
        return other


class Controller(ABC):
    """A joint-torque controller behind the one protocol of exopin.

    **Batches.** One implementation serves one run and a batch of B runs advanced together
    (different plants, patients, noise and gain sets; one robot structure and one time grid):
    :meth:`stack` makes, from B controllers of one class, one controller whose per-run
    parameters are stacked along a leading axis ((B, n), scalars (B, 1)) and whose states are
    (B, n) after :meth:`reset`; :meth:`step` then takes a :class:`Measurement` of batch B and
    returns a (B, n) torque. A controller built directly (not stacked) works on (n,) arrays, as
    a batch without the batch axis. The laws use element-wise operations and reductions along
    the joint axis only, so run b of a batch is bit-identical to the same run alone
    (``stack([member])``): nothing couples the rows.

    Attributes:
        name: a short name used in logs and tables (``"asmc"``, ``"imp-asmc"``...).
        batch: B for a stacked controller, None for one built directly.
    """

    name: str = "controller"
    batch: int | None = None

    @classmethod
    def stack(cls, members: Sequence[Controller]) -> Controller:
        """One controller that runs ``members`` (all of this class) as a batch, in order.

        The default, for a controller written for one run only (a user's own law), steps each
        member on its own row (:class:`RowByRow`): it works in every batch, one member at a
        time; the shipped controllers override it with a law on (B, n) arrays.

        Raises:
            ConfigError: members of another class, or differing in something that is not a
                per-run parameter (the joint count, the nominal model, a mode switch); the
                message names it.
        """
        return RowByRow(check_members(members, cls))

    @abstractmethod
    def reset(self, dt: float) -> None:
        """Clear every internal state before a run.

        Args:
            dt: control period [s]; integrator states are advanced by this step in :meth:`step`.
        """

    @abstractmethod
    def step(self, m: Measurement) -> np.ndarray:
        """Return the torque τ [N·m] (before saturation) for one control tick.

        Shape (n,) for one run, (B, n) for a stacked controller (``m`` of batch B).
        """


class RowByRow(Controller):
    """A batch of controllers written for one run: each member steps on its row of the batch.

    Each member sees a :class:`Measurement` of one run whose arrays are views of its row of the
    batch's (so what an impedance wrapper writes into its reference reaches the batch), and its
    torque is copied into its row. Nothing is shared between the members, so each run is exactly
    the member's run alone.

    Attributes:
        members: the controllers, one per run.
        log_signals: the members' (read as (B, n) stacks of their values).
    """

    def __init__(self, members: Sequence[Controller]):
        self.members = list(members)
        self.batch = len(self.members)
        self.name = self.members[0].name
        self.n = getattr(self.members[0], "n", None)
        self.log_signals = tuple(getattr(self.members[0], "log_signals", ()))
        self._m: Measurement | None = None
        self._views: list[Measurement] = []
        self._tau: np.ndarray | None = None

    def __getattr__(self, name: str):
        if name in self.__dict__.get("log_signals", ()):
            return np.stack([getattr(m, name) for m in self.__dict__["members"]])
        raise AttributeError(name)

    def reset(self, dt: float) -> None:
        """Reset every member."""
        for member in self.members:
            member.reset(dt)
        self._m = None

    def step(self, m: Measurement) -> np.ndarray:
        """Each member's torque on its row, (B, n)."""
        if m is not self._m:
            self._views = [m.view(b) for b in range(self.batch)]
            self._tau = np.empty_like(m.q)
            self._m = m
        tau = self._tau
        for b, (member, view) in enumerate(zip(self.members, self._views, strict=True)):
            view.t = m.t
            tau[b] = member.step(view)
        return tau


def check_members(
    members: Sequence[object], cls: type, hint: str = "batch runs of one class together"
) -> list:
    """The members of a batch as a list: at least one, all of class ``cls``.

    Args:
        members: the batch's members.
        cls: the class every member must have.
        hint: what to do instead, in the message.

    Raises:
        ConfigError: an empty batch or a member of another class.
    """
    members = list(members)
    if not members:
        raise ConfigError(f"a batch of {cls.__name__} needs at least one member")
    for member in members:
        if type(member) is not cls:
            raise ConfigError(
                f"a batch of {cls.__name__} cannot hold a {type(member).__name__}: {hint}"
            )
    return members


def same_option(members: Sequence[object], attribute: str, what: str | None = None) -> object:
    """The value of ``attribute`` that every member of a batch shares.

    Raises:
        ConfigError: members that differ in it (the message names it and the values).
    """
    values = [getattr(m, attribute) for m in members]
    first = values[0]
    for value in values[1:]:
        same = value is first or (
            np.array_equal(value, first) if isinstance(value, np.ndarray) else value == first
        )
        if not same:
            raise ConfigError(
                f"the members of a batch differ in {what or attribute} ({first!r} and {value!r}); "
                "it is not a per-run parameter: run them in separate batches"
            )
    return first


def stack_rows(values: Sequence[object], n: int, name: str) -> np.ndarray:
    """Per-run parameters as one (B, n) array: each a scalar or n values (see joint_array)."""
    return np.stack([joint_array(v, n, name) for v in values])


def stack_scalars(values: Sequence[object]) -> np.ndarray:
    """Per-run scalar parameters as one (B, 1) array (broadcasts against (B, n))."""
    return np.array([float(v) for v in values], dtype=float).reshape(-1, 1)


def same_object(members: Sequence[object], attribute: str, what: str | None = None) -> object:
    """The one object every member of a batch holds as ``attribute``, compared by identity.

    For objects such as a nominal ``pinocchio.Model``, which a batch shares.

    Raises:
        ConfigError: members holding different objects, even equal ones.
    """
    first = getattr(members[0], attribute)
    if any(getattr(m, attribute) is not first for m in members[1:]):
        raise ConfigError(
            f"the members of a batch hold different {what or attribute} objects; a batch shares "
            "one: build every member with the same object"
        )
    return first


def stack_per_run(members: Sequence[object], get: str | Callable[[object], object]) -> np.ndarray:
    """A per-run value of every member as one array with the batch axis first.

    ``get`` is an attribute name or a function of the member. A member built directly
    (``batch`` None) gives one row: a float becomes (1, 1), an (n,) array (1, n), a (k, n)
    array (1, k, n); a stacked member gives its B rows as they are.
    """
    rows = []
    for m in members:
        value = np.asarray(getattr(m, get) if isinstance(get, str) else get(m), dtype=float)
        if getattr(m, "batch", None) is None:
            value = value.reshape(1, *(value.shape or (1,)))
        rows.append(value)
    return np.concatenate(rows)


def stack_objects(members: Sequence[object], attribute: str) -> tuple:
    """A per-run object (e.g. a gains dataclass) of every member, as one tuple in run order.

    A member built directly gives its ``attribute``; a stacked one, whose ``attribute`` is
    already such a tuple, gives each of its items.
    """
    out: list = []
    for m in members:
        value = getattr(m, attribute)
        out.extend(value if getattr(m, "batch", None) is not None else (value,))
    return tuple(out)
