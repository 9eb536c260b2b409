r"""Han's nonlinear extended state observer (ESO) of every joint (paper eq 43–51).

See docs/method/observer.md.

Each joint is modelled as θ̈ = ψ + b τ with the lumped, unknown ψ (gravity, Coriolis, coupling,
disturbance, model error) and a nominal input gain b0 ≈ b. With the measured angle y and the
observer's output error ε = ẑ1 − y, the observer is (J. Han, "From PID to active disturbance
rejection control", IEEE T-IE 56(3), 2009)

.. math::

    \dot{\hat z}_1 = \hat z_2 - β_1 ε, \quad
    \dot{\hat z}_2 = \hat z_3 - β_2\,\mathrm{fal}(ε, 1/2, h) + b_0 τ, \quad
    \dot{\hat z}_3 = -β_3\,\mathrm{fal}(ε, 1/4, h).

ẑ1 estimates θ [rad], ẑ2 the velocity θ̇ [rad/s] that every controller uses, ẑ3 the lumped ψ
[rad/s²].

Departure from the printed paper: eq 48–51 as printed are not a usable observer (they mix the
errors z̃ with the estimates ẑ, feed back z̃3 where ẑ3 belongs and multiply fal by σ²; what was
printed and why, term by term: docs/method/observer.md#what-the-paper-printed). The form above is
Han's standard one.

Gains. The starting rule is the bandwidth parameterisation of a linear ESO, β1 = 3ω0,
β2 = 3ω0², β3 = ω0³ (all three observer poles at −ω0). With fal, however, the gain seen by a
small error is β2 h^(−1/2) and β3 h^(−3/4) (fal's slope inside |ε| ≤ h), so these β's would make
the observer much faster than ω0 (31× on β3 for h = 0.01 rad) and unstable at dt = 1 ms. This
module therefore scales them by fal's slope:

.. math::

    β_1 = 3ω_0, \quad β_2 = 3ω_0^2 h^{1/2}, \quad β_3 = ω_0^3 h^{3/4},

so that inside the linear region |ε| ≤ h the observer *is* the linear ESO with its three poles at
−ω0 (a predictable bandwidth, and the regime of steady operation with sensor noise), while outside
it fal's sub-linear growth lowers the effective gains, which is what limits the peaking of the
estimates after a large initial error (Han's reason for fal).

Discretisation: forward Euler at the control period dt (the usual discrete ESO). Inside the
linear region its poles are at z = 1 − ω0·dt (triple), stable for ω0·dt < 2 and within 2.5 %
of the exact exp(−ω0·dt) at the default ω0·dt = 0.2; the constructor refuses ω0·dt ≥ 1.
Outside the linear region the effective gains are smaller, so the bound still holds.
Defaults: ω0 = :data:`DEFAULT_OMEGA0`, h = :data:`DEFAULT_H`, b0 from :func:`nominal_b0`.

Batches: :meth:`ExtendedStateObserver.stack` runs B observers (per-run b0, ω0, h; one dt) as
one, on (B, n) arrays; every operation of a tick is element-wise, so each run of a batch is
bit-identical to the same run alone (and to the observer built directly).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from exopin.errors import ConfigError
from exopin.io.validation import joint_array

__all__ = ["DEFAULT_H", "DEFAULT_OMEGA0", "ExtendedStateObserver", "fal", "nominal_b0"]

#: Default bandwidth ω0 [rad/s]: 8 ω_c for exopin's common closed-loop bandwidth ω_c = 25 rad/s
#: (ω0·dt = 0.2 at 1 kHz). Measured in closed loop (20 % uncertainty, active patient, default
#: gains): at ω0 = 100 the observer's lag destabilised ASTSM (hip saturated two thirds of the
#: time) and nearly quadrupled ASMC's knee error; ω0 = 150 left 0.3 rad/s of velocity error
#: at the knee (0.17 at 200); ω0 = 300 put 2.5× more encoder noise into the hip-abduction torque.
DEFAULT_OMEGA0 = 200.0
#: Default width of fal's linear region h [rad]: well above the encoder noise (5e-5 rad) and the
#: steady observer error, so that steady operation is linear, while start-up errors are not.
DEFAULT_H = 0.005


def _fal_core(x: np.ndarray, mag: np.ndarray, sigma: float, out: np.ndarray) -> np.ndarray:
    """Return fal from ``mag`` = max(|x|, h), without checks: x · max(|x|, h)^(σ−1), into ``out``.

    Inside |x| ≤ h this is x / h^(1−σ); outside it is x |x|^(σ−1) = |x|^σ sgn(x). One formula
    for both branches, so fal is continuous at |x| = h by construction.
    """
    np.power(mag, sigma - 1.0, out=out)
    np.multiply(out, x, out=out)
    return out


def fal(x: np.typing.ArrayLike, sigma: float, h: np.typing.ArrayLike) -> np.ndarray:
    r"""Han's fal function: linear near zero, fractional power outside.

    See docs/method/observer.md#the-fal-function.

    .. math::

        \mathrm{fal}(x, σ, h) = \begin{cases} x / h^{1-σ} & |x| \le h \\
        |x|^σ \operatorname{sgn}(x) & |x| > h \end{cases}

    Both branches equal ±h^σ at |x| = h, so fal is continuous there. (The paper's eq 51
    multiplies both branches by σ², a typo; some public implementations divide by h^σ instead
    of h^(1−σ), which breaks continuity.)

    Args:
        x: the argument (any shape).
        sigma: the exponent σ, 0 < σ ≤ 1.
        h: the width of the linear region [same unit as x], > 0 (scalar, or broadcastable to x).

    Returns:
        fal(x, σ, h), a float array of the broadcast shape.

    Raises:
        ConfigError: σ outside (0, 1] or h not positive and finite.
    """
    if not 0.0 < sigma <= 1.0:
        raise ConfigError(f"fal exponent sigma must lie in (0, 1], got {sigma!r}")
    h_arr = np.asarray(h, dtype=float)
    if not (np.all(np.isfinite(h_arr)) and np.all(h_arr > 0.0)):
        raise ConfigError(f"fal linear-region width h must be positive and finite, got {h!r}")
    x_arr = np.asarray(x, dtype=float)
    mag = np.maximum(np.abs(x_arr), h_arr)
    return _fal_core(x_arr, mag, sigma, np.empty_like(mag))


def nominal_b0(
    model: pin.Model, q: np.typing.ArrayLike | None = None, *, coupled: bool = True
) -> np.ndarray:
    """Nominal input gains b0 of the observer from the nominal joint-space inertia M̂.

    M̂ is Pinocchio's CRBA of the *nominal* (unperturbed) model at the neutral configuration
    (all joint angles zero for this leg: straight and hanging) unless ``q`` is given.

    - ``coupled=True`` (the default): b0_j = (M̂⁻¹)_jj, the true input gain of joint j when
      every joint is driven (θ̈ = M⁻¹τ + ...); the other joints' torques enter ψ through the
      off-diagonal terms of M⁻¹.
    - ``coupled=False``: b0_j = 1/M̂_jj, the gain with the other joints locked (the example
      of docs/method/observer.md#input-gain-b0).

    Departure from that example: for this leg 1/M̂_jj underestimates the knee's input
    gain five-fold (1.99 against (M̂⁻¹)_33 = 9.53 /(kg·m²): the shank's coupling to the thigh
    makes the knee feel 0.105 kg·m², not 0.50), and in closed loop with the high-gain ASMC
    this mismatch made the observer's velocity error grow from about 0.1 to 1–2 rad/s at the
    knee. Both choices are model-free in the control law; b0 is one constant per joint.

    Args:
        model: the nominal Pinocchio model.
        q: configuration [rad], shape (nq,); default ``pinocchio.neutral(model)``.
        coupled: (M̂⁻¹)_jj if True, 1/M̂_jj if False.

    Returns:
        b0 [1/(kg·m²)], shape (nv,).
    """
    data = model.createData()
    q_arr = pin.neutral(model) if q is None else np.asarray(q, dtype=float)
    if q_arr.shape != (model.nq,):
        raise ConfigError(f"q must have shape ({model.nq},) for this model, got {q_arr.shape}")
    inertia = pin.crba(model, data, q_arr)
    inertia = np.triu(inertia) + np.triu(inertia, 1).T  # CRBA fills the upper triangle
    if coupled:
        return np.diag(np.linalg.inv(inertia)).copy()
    return 1.0 / np.diag(inertia).copy()


def _per_joint(value: np.typing.ArrayLike, n: int, name: str) -> np.ndarray:
    return joint_array(value, n, f"observer {name}")


class ExtendedStateObserver:
    """Han's nonlinear third-order ESO, vectorised over the joints (and over the runs of a batch).

    Call :meth:`reset` before a run, then once per control tick :meth:`update` with the measured
    angle y_k and the torque τ_k actually applied over the coming period (after saturation):
    the estimates then predict the state at t_{k+1}. ẑ2 (:attr:`z2`) is the velocity estimate the
    controllers use at the next tick.

    **Batches.** :meth:`stack` makes one observer of B runs (per-run b0, ω0, h; one dt) whose
    arrays are (B, n); an observer built directly works on (n,) arrays. The update is element-wise,
    so run b of a batch is bit-identical to the same run alone.

    Args:
        b0: nominal input gain per joint [1/(kg·m²)], shape (n,) (see :func:`nominal_b0`).
        omega0: observer bandwidth ω0 [rad/s], scalar or per joint.
        h: width of fal's linear region [rad], scalar or per joint.
        dt: control period [s] (default 1 ms).

    Attributes:
        z1: estimate of θ [rad], shape (n,) for one run, (B, n) for a batch.
        z2: estimate of θ̇ [rad/s].
        z3: estimate of the lumped ψ [rad/s²].
        b0, omega0, h: the parameters, (n,) for one run, (B, n) for a batch.
        beta1, beta2, beta3: the gains β1 [1/s], β2 [rad^(1/2)/s²], β3 [rad^(1/4)/s³] per joint,
            (n,) for one run, (B, n) for a batch.
        batch: B for a stacked observer, None for one built directly.

    Raises:
        ConfigError: non-positive or mis-shaped b0, ω0, h or dt, or ω0·dt ≥ 1 (forward Euler
            would be inaccurate or unstable: lower ω0 or the control period).
    """

    batch: int | None = None

    def __init__(
        self,
        b0: np.typing.ArrayLike,
        omega0: np.typing.ArrayLike = DEFAULT_OMEGA0,
        h: np.typing.ArrayLike = DEFAULT_H,
        dt: float = 1e-3,
    ):
        b0_arr = np.atleast_1d(np.asarray(b0, dtype=float))
        if b0_arr.ndim != 1:
            raise ConfigError(f"observer b0 must be one value per joint, got shape {b0_arr.shape}")
        n = b0_arr.shape[0]
        b0_arr = _per_joint(b0_arr, n, "b0")
        omega0_arr = _per_joint(omega0, n, "omega0")
        h_arr = _per_joint(h, n, "h")
        if not (np.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"observer dt must be positive, got {dt!r}")
        if np.any(omega0_arr * dt >= 1.0):
            raise ConfigError(
                f"observer bandwidth omega0 = {omega0_arr.tolist()} rad/s is too high for "
                f"dt = {dt} s (need omega0*dt < 1); lower omega0 or the control period"
            )
        beta = (
            3.0 * omega0_arr,
            3.0 * omega0_arr**2 * np.sqrt(h_arr),
            omega0_arr**3 * h_arr**0.75,
        )
        self._build(b0_arr, omega0_arr, h_arr, beta, float(dt))

    def _build(
        self,
        b0: np.ndarray,
        omega0: np.ndarray,
        h: np.ndarray,
        beta: tuple[np.ndarray, np.ndarray, np.ndarray],
        dt: float,
    ) -> None:
        """Set the parameters ((n,) or (B, n) arrays) and allocate the state and the buffers."""
        shape = b0.shape
        self.dt = dt
        self.n = shape[-1]
        self.b0, self.omega0, self.h = b0, omega0, h
        self.beta1, self.beta2, self.beta3 = beta
        # The state as one (3, n) or (3, B, n) array Z = [ẑ1; ẑ2; ẑ3], so that one tick is a few
        # element-wise calls on it.
        self._Z = np.zeros((3,) + shape)
        self.z1, self.z2, self.z3 = self._Z[0], self._Z[1], self._Z[2]
        self._z12, self._z23 = self._Z[:2], self._Z[1:]  # [ẑ1; ẑ2] and [ẑ2; ẑ3]
        # fal(ε, σ, h) = ε max(|ε|, h)^(σ−1) for σ = 1, 1/2, 1/4 (σ = 1: ε itself), times dt β_i.
        self._exponents = np.array([0.0, -0.5, -0.75]).reshape((3,) + (1,) * len(shape))
        self._dt_beta = dt * np.array(beta)
        self._dt_b0 = dt * b0
        self._corr = np.zeros((3,) + shape)
        self._drift = np.zeros((2,) + shape)
        self._err = np.zeros(shape)
        self._mag = np.zeros(shape)
        self._tmp = np.zeros(shape)

    @classmethod
    def stack(cls, members: Sequence[ExtendedStateObserver]) -> ExtendedStateObserver:
        """One observer that runs ``members`` as a batch, in order (the members are unchanged).

        b0, ω0, h (hence β1..β3) are per run, stacked to (B, n); the joint count and dt must
        agree. The stacked observer's state is (B, n) after :meth:`reset`.

        Raises:
            ConfigError: an empty batch, a member that is not an ExtendedStateObserver (or is
                itself stacked), or members that differ in the joint count or dt.
        """
        from exopin.control.base import check_members

        members = check_members(members, cls, "batch observers of one class together")
        for member in members:
            if member.batch is not None:
                raise ConfigError("a stacked observer cannot be a member of a batch: stack runs")
        for attribute, what in (("n", "joint count n"), ("dt", "control period dt")):
            values = [getattr(m, attribute) for m in members]
            if any(v != values[0] for v in values[1:]):
                raise ConfigError(
                    f"the members of a batch differ in the observer's {what} ({values[0]!r} and "
                    f"{next(v for v in values if v != values[0])!r}); it is not a per-run "
                    "parameter: run them in separate batches"
                )
        new = cls.__new__(cls)
        rows = {name: np.stack([getattr(m, name) for m in members]) for name in _PER_RUN}
        new._build(
            rows["b0"],
            rows["omega0"],
            rows["h"],
            (rows["beta1"], rows["beta2"], rows["beta3"]),
            members[0].dt,
        )
        new.batch = len(members)
        return new

    def reset(
        self,
        q0: np.typing.ArrayLike,
        qd0: np.typing.ArrayLike | None = None,
        psi0: np.typing.ArrayLike | None = None,
    ) -> None:
        """Start the estimates at ẑ1 = q0, ẑ2 = qd0 (default 0), ẑ3 = psi0 (default 0).

        The closed loop (:func:`exopin.simulation.loop.run`) starts ẑ1 at the first measurement and
        ẑ2 at ``[observer] initial_estimate``: θ̇_d(0) (``"measured"``, the default: the plant's
        true θ̇(0) in every scenario of :func:`exopin.scenario.build_world`) or 0 (``"zero"``),
        plus ``initial_velocity_offset``; ẑ3 at 0 (the lumped ψ is unknown before a measurement).
        From an error e2(0) in ẑ2 alone the linear region's error decays as
        e2(0) e^(−ω0 t) (1 + ω0 t − (ω0 t)²) (all three poles at −ω0; paper Fig 4).

        Args:
            q0: initial angle estimate ẑ1 [rad], shape (n,) for one run, (B, n) for a batch (or
                anything that broadcasts to it, e.g. a scalar).
            qd0: initial velocity estimate ẑ2 [rad/s], same shapes; None: 0.
            psi0: initial estimate of the lumped ψ, ẑ3 [rad/s²], same shapes; None: 0.
        """
        self.z1[...] = q0
        self.z2[...] = 0.0 if qd0 is None else qd0
        self.z3[...] = 0.0 if psi0 is None else psi0

    def update(self, y: np.ndarray, tau: np.ndarray) -> None:
        """Advance the estimates by one control period (forward Euler).

        Every operation is element-wise (no matrix product), so the rows of a batch do not
        interact and a row's result does not depend on the batch size; a NaN or inf in one run's
        input stays in that run. (An inf gives numpy's "invalid value" RuntimeWarning, not an
        error, unless numpy is set to raise; the closed loop runs under ``np.errstate(invalid=
        "ignore", ...)``. The per-tick ``errstate`` here would cost 1.6 µs, 15 % of the tick.)

        Args:
            y: measured joint angles [rad], shape (n,) for one run, (B, n) for a batch.
            tau: torque applied over this period, after saturation [N·m], same shape.
        """
        err, mag, corr, drift = self._err, self._mag, self._corr, self._drift
        np.subtract(self.z1, y, out=err)
        np.abs(err, out=mag)
        np.maximum(mag, self.h, out=mag)
        np.power(mag, self._exponents, out=corr)
        corr *= err  # rows: ε, fal(ε, 1/2, h), fal(ε, 1/4, h)  (the formula of _fal_core)
        corr *= self._dt_beta
        np.multiply(self._z23, self.dt, out=drift)  # dt [ẑ2; ẑ3], the old values
        self._z12 += drift
        self._Z -= corr
        np.multiply(self._dt_b0, tau, out=self._tmp)
        self.z2 += self._tmp


#: The per-run parameters of an observer, stacked along a leading axis in a batch.
_PER_RUN = ("b0", "omega0", "h", "beta1", "beta2", "beta3")
