"""Kalman-filter baselines: EKF and UKF with the sensor fault in the state.

Both filters estimate the augmented state :math:`\\bar x_k = [x_k; s_k]` of the model the
unknown input observer uses, eq (17) (or (37) with the Lipschitz term), with the sensor
fault given its own dynamics (a random walk by default):

.. math::

    x_{k+1} &= A x_k + B u_k \\;[+\\; \\phi(x_k, u_k)] + D_d d_k, \\\\
    s_{k+1} &= A_s s_k + w_k, \\qquad A_s = I_q \\text{ (random walk)}, \\\\
    y_k &= C x_k + F_s s_k + v_k .

The disturbance ``d`` and the fault increment ``w`` are process noise, ``v`` is
measurement noise. The Kalman filtering itself is filterpy's
(:class:`filterpy.kalman.ExtendedKalmanFilter`, subclassed to take the nonlinear
transition as filterpy's documentation suggests, and
:class:`filterpy.kalman.UnscentedKalmanFilter` with Van der Merwe's scaled sigma points);
this module only builds the augmented model, tunes it by one stated rule
(:func:`kalman_tuning`) and runs N filters in lock-step behind the batch interface of
:func:`sftc.simulate.simulate_closed_loop`, so that the EKF and the UKF sit in exactly the
same closed loop as the UIO: same residual ``y - C xhat``, same threshold, same
compensation (56).

Filters on the physical plant (``ekf-nl``, ``ukf-nl`` of the campaigns;
:meth:`FaultEKF.from_plant`): the same augmented state and fault model, with the
transition ``x_{k+1} = f(x_k, u_k)`` of the physical MMP over one sample (the plant's own
stepper, at one sub-step per sample by default where the simulated plant takes four,
eight in campaigns, :class:`sftc.baselines.physical.MMPFilterModel`: four states x_p, v_p, P_h, P_r in
mm, mm/s, MPa, MPa) and, for the EKF, its Jacobian: the tangent of the stepper's
sub-steps (or central differences, ``MMPFilterModel(jacobian="central")``).

Tuning rule: one for every filter, :func:`sftc.baselines.tuning.kalman_tuning`. On the
physical plant ``D_d`` is the stepper's sensitivity to the disturbance at the reference
state, ``C`` the position sensors, and ``mu = 1`` as on the linear models: the allowance
stays, since the filter's model still misses the disturbance's mean and the plant's
state is known only through noisy sensors.

Engines (``engine=``). ``"batched"`` (default): the batch interface runs filterpy's
equations for all the runs of a batch at once (:mod:`sftc.baselines.batched`, numba
kernels for the EKF when installed), agreeing with filterpy's objects to 1e-9 per step;
``"filterpy"``: one filterpy object per run, the reference. :meth:`~FaultEKF.step` and
:meth:`~FaultEKF.reset` (one run) always use a filterpy object, ``filter``.

filterpy is an optional dependency (the ``ekf`` extra); it is imported when a filter is
built, and its absence raises :class:`sftc.exceptions.BackendUnavailableError`.
"""

import math
import numbers

import numpy as np

from .._validate import (as_matrix, as_vector, check_covariance, check_name,
                         positive_scalar)
from ..exceptions import require
from . import _batched_kernels, batched
from ._iosystem import KalmanIOSystem
from ._nonlinear import VECTORIZED, Nonlinearity, numeric_jacobian
from .batched import BatchKalmanState
from .physical import FILTER_SUBSTEPS
from .tuning import (DEFAULT_FAULT_RATE, DEFAULT_RESOLUTION, KalmanTuning,  # noqa: F401
                     kalman_tuning, model_matrices)

__all__ = [
    "KalmanTuning",
    "kalman_tuning",
    "FaultEKF",
    "FaultUKF",
    "DEFAULT_FAULT_RATE",
    "DEFAULT_RESOLUTION",
]

def _covariance(name, value, size, definite):
    """A given covariance, size x size, checked symmetric and positive (semi)definite,
    returned as given (internal)."""
    M = as_matrix(name, value, (size, size))
    check_covariance(name, M, definite=definite)
    return M


def _as_step_vector(name, value):
    """``value`` as a flat float array; TypeError naming ``name`` if not numbers."""
    try:
        return np.asarray(value, float).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a vector of numbers; found "
                        f"{type(value).__name__}") from None


#: the implementations of the batch interface: sftc's batched equations, filterpy's objects
ENGINES = ("batched", "filterpy")


class _AugmentedKalman(KalmanIOSystem):
    """Model, tuning, batch interface and I/O system of EKF/UKF (internal)."""

    _kind = "kalman"

    def __init__(self, sys, Fs, Dd=None, *, noise_std=0.0, disturbance_rms=0.0,
                 fault_rate=None, resolution=None, model_error=1.0, fault_dynamics=None,
                 nonlinearity=None, jacobian=None, vectorized=None, model=None, Q=None,
                 R=None, P0=None, engine="batched", name=None):
        A, B, C, dt = model_matrices(sys)
        n, p = A.shape[0], C.shape[0]
        self._Fs = as_matrix("Fs", Fs, (p, None))
        q = self._Fs.shape[1]
        if q > p:
            raise ValueError(f"Fs must have at most p = {p} columns (faults); found {q}")
        self.dt = dt
        self.A, self.B, self.C = A, B, C
        self.Dd = np.zeros((n, 0)) if Dd is None else as_matrix("Dd", Dd, (n, None),
                                                                allow_empty=True)
        self.As = np.eye(q) if fault_dynamics is None else as_matrix(
            "fault_dynamics", fault_dynamics, (q, q))
        if vectorized not in VECTORIZED:
            raise ValueError(f"vectorized must be None, True or False; found {vectorized!r}")
        self._nl = None if nonlinearity is None else Nonlinearity(nonlinearity, n, vectorized)
        if jacobian is not None and not callable(jacobian):
            raise TypeError("jacobian must be callable dphi/dx(x, u) -> (n, n); "
                            f"found {type(jacobian).__name__}")
        if jacobian is not None and nonlinearity is None:
            raise ValueError("jacobian is the Jacobian of nonlinearity; give nonlinearity too")
        if model is not None:
            if nonlinearity is not None:
                raise ValueError("give either nonlinearity (added to A x + B u) or model "
                                 "(the whole transition), not both")
            for attr in ("transition", "jacobian", "model_state"):
                if not callable(getattr(model, attr, None)):
                    raise TypeError(f"model must have a callable {attr!r} (batched plant "
                                    f"model, e.g. MMPFilterModel); found "
                                    f"{type(model).__name__}")
            if getattr(model, "nstates", n) != n:
                raise ValueError(f"model must have nstates = {n} (the states of sys); "
                                 f"found {model.nstates}")
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {', '.join(map(repr, ENGINES))}; "
                             f"found {engine!r}")
        self.engine = engine
        self.model = model
        self.nonlinearity = nonlinearity
        self.jacobian = jacobian
        self.tuning = kalman_tuning(sys, self._Fs, self.Dd, noise_std=noise_std,
                                    disturbance_rms=disturbance_rms, fault_rate=fault_rate,
                                    resolution=resolution, model_error=model_error,
                                    fault_dynamics=fault_dynamics)
        nb = n + q
        # given covariances: symmetric, R positive definite (the innovation covariance
        # must be invertible whatever P), Q and P0 positive semidefinite
        self.Q = self.tuning.Q if Q is None else _covariance("Q", Q, nb, definite=False)
        self.R = self.tuning.R if R is None else _covariance("R", R, p, definite=True)
        self.P0 = self.tuning.P0 if P0 is None else _covariance("P0", P0, nb,
                                                                  definite=False)
        check_name(name)
        # augmented model: Abar = diag(A, As), Bbar = [B; 0], Cbar = [C, Fs]
        self.Abar = np.block([[A, np.zeros((n, q))], [np.zeros((q, n)), self.As]])
        self.Bbar = np.vstack([B, np.zeros((q, B.shape[1]))])
        self.Cbar = np.hstack([C, self._Fs])
        self.name = name or self._kind
        self._check_filterpy()

    @classmethod
    def from_observer(cls, observer, Dd=None, **kwargs):
        """Build the filter on the model an unknown input observer uses.

        Parameters
        ----------
        observer : UnknownInputObserver or LipschitzUIO
            Its ``descriptor`` gives A, B, C, Dd, Fs and dt; a LipschitzUIO's
            ``nonlinearity`` is used as the filter's.
        Dd : array_like, optional
            Disturbance matrix of the model, used when the observer's descriptor has
            none (an observer designed without ``Dd``); the descriptor's otherwise.
        **kwargs
            Tuning inputs and options of the class (``noise_std``, ``fault_rate``, ...).

        Returns
        -------
        FaultEKF or FaultUKF
        """
        import control as ct

        d = getattr(observer, "descriptor", None)
        if d is None:
            raise TypeError("observer must have a descriptor (an UnknownInputObserver); "
                            f"found {type(observer).__name__}")
        sys = ct.ss(d.plant_A, d.plant_B, d.plant_C, np.zeros_like(d.D), dt=d.dt)
        if Dd is not None:  # checked even when the descriptor's Dd is used instead
            as_matrix("Dd", Dd, (d.plant_A.shape[0], None), allow_empty=True)
        if d.plant_Dd.size and np.any(d.plant_Dd):
            Dd = d.plant_Dd
        if getattr(observer, "nonlinearity", None) is not None:
            kwargs.setdefault("nonlinearity", observer.nonlinearity)
        return cls(sys, d.Fs, Dd, **kwargs)

    @classmethod
    def from_plant(cls, plant, Fs, *, substeps=FILTER_SUBSTEPS, **kwargs):
        """Build the filter on the model of the plant a loop simulates.

        Parameters
        ----------
        plant : sftc.plants.mmp.MMPPlant or sftc.simulate.LinearPlant
            The physical MMP (the filter's transition is then its stepper over one
            sample, :class:`sftc.baselines.physical.MMPFilterModel`), or a linear plant
            (the filter is then the linear one on ``A``, ``B``, ``C``, ``Dd`` of it).
        Fs : array_like, shape (p, q)
            Sensor-fault matrix.
        substeps : int or None
            Sub-steps per sample of the filter's model of the physical MMP (default
            :data:`sftc.baselines.physical.FILTER_SUBSTEPS`, one; None: the plant's
            own, bitwise its simulation; see :class:`~sftc.baselines.MMPFilterModel`).
            Unused for a linear plant, whose model is exact.
        **kwargs
            Tuning inputs and options of the class (``noise_std``, ``engine``, ...).

        Returns
        -------
        FaultEKF or FaultUKF

        Notes
        -----
        On the physical plant, the tuning rule :func:`kalman_tuning` gets the
        linearisation of the stepper at the reference state (for ``C`` and ``dt``)
        and ``D_d`` = the stepper's sensitivity to the disturbance there; see
        :mod:`sftc.baselines.physical`.

        Examples
        --------
        >>> from sftc.plants.mmp import MMPPlant
        >>> ekf = FaultEKF.from_plant(MMPPlant(nsensors=2, model="reduced"), [[1.0], [0.0]],
        ...                           noise_std=0.002, fault_rate=7.5)   # mm, mm/s
        >>> ekf.nstates, ekf.model is not None
        (5, True)
        """
        import control as ct

        if all(hasattr(plant, a) for a in ("A", "B", "C", "Dd")) and not hasattr(
                plant, "x_op"):
            sys = ct.ss(plant.A, plant.B, plant.C, 0, dt=plant.dt)
            return cls(sys, Fs, plant.Dd, **kwargs)
        from .physical import MMPFilterModel

        model = MMPFilterModel(plant, substeps=substeps)
        A, B = model.linearization()
        sys = ct.ss(A, B, model.C, 0, dt=model.dt)
        return cls(sys, Fs, model.Dd, model=model, **kwargs)

    # sizes ---------------------------------------------------------------------------
    @property
    def Fs(self):
        """Sensor-fault matrix of the model (p x q)."""
        return self._Fs

    @property
    def plant_C(self):
        """Output matrix of the plant model (p x n)."""
        return self.C

    @property
    def nplant(self):
        """Plant state dimension n."""
        return self.A.shape[0]

    @property
    def nfaults(self):
        """Number of sensor faults q."""
        return self._Fs.shape[1]

    @property
    def nstates(self):
        """Filter state dimension n + q."""
        return self.nplant + self.nfaults

    @property
    def noutputs(self):
        """Number of measurements p."""
        return self.C.shape[0]

    @property
    def ninputs(self):
        """Number of known inputs m."""
        return self.B.shape[1]

    def __repr__(self):
        model = ("plant model" if self.model is not None else "nonlinear model"
                 if self.nonlinearity is not None else "linear model")
        return (f"{type(self).__name__}(name={self.name!r}, nstates={self.nstates}, "
                f"noutputs={self.noutputs}, ninputs={self.ninputs}, {model}, "
                f"engine={self.engine!r})")

    # model ---------------------------------------------------------------------------
    @property
    def vectorized(self):
        """Whether ``nonlinearity`` is called once per batch (None: not decided yet, or
        no nonlinearity; see ``vectorized`` of :class:`FaultEKF`)."""
        return None if self._nl is None else self._nl.vectorized

    def transition(self, xbar, u):
        """Augmented transition ``[f(x, u); A_s s]`` (noise-free), one run."""
        xbar = np.asarray(xbar, float)
        if self.model is not None:
            return self.batch_transition(xbar[None], np.asarray(u, float)[None])[0]
        out = self.Abar @ xbar + self.Bbar @ u
        if self.nonlinearity is not None:
            out[:self.nplant] += self._nl(xbar[:self.nplant], u)
        return out

    def transition_jacobian(self, xbar, u):
        """Jacobian of :meth:`transition` with respect to ``[x; s]``, one run."""
        if self.nonlinearity is None and self.model is None:
            return self.Abar
        n = self.nplant
        J = self.Abar.copy()
        if self.model is not None:
            J[:n, :n] = self.model.jacobian(np.asarray(xbar, float)[None, :n],
                                            np.asarray(u, float)[None])[0]
        elif self.jacobian is not None:
            J[:n, :n] += as_matrix("jacobian(x, u)", self.jacobian(xbar[:n], u), (n, n))
        else:
            J[:n, :n] += numeric_jacobian(self._nl, np.array(xbar[:n], float), u)
        return J

    def batch_transition(self, Xbar, U):
        """:meth:`transition` of M states at once: Xbar (M, n+q), U (M, m).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> ekf = FaultEKF(ct.ss([[0.5]], [[1.0]], [[1.0]], 0, dt=1.0), [[1.0]],
        ...                noise_std=0.1, fault_rate=1.0)
        >>> ekf.batch_transition(np.array([[2.0, 0.3]]), np.array([[1.0]])).tolist()
        [[2.0, 0.3]]
        """
        n = self.nplant
        out = Xbar @ self.Abar.T + U @ self.Bbar.T
        if self.model is not None:
            out[:, :n] = self.model.transition(Xbar[:, :n], U)
        elif self.nonlinearity is not None:
            out[:, :n] += self._nl.rows(Xbar[:, :n], U)
        return out

    def _batch_transition_and_jacobian(self, Xbar, U):
        """(transition, Jacobians (M, n+q, n+q)) of M states (internal)."""
        if self.nonlinearity is None and self.model is None:
            return Xbar @ self.Abar.T + U @ self.Bbar.T, self.Abar
        n = self.nplant
        J = np.repeat(self.Abar[None], Xbar.shape[0], axis=0)
        if self.model is not None:
            both = getattr(self.model, "transition_and_jacobian", None)
            if both is not None:
                xp, Jx = both(Xbar[:, :n], U)
            else:
                xp, Jx = self.model.transition(Xbar[:, :n], U), self.model.jacobian(
                    Xbar[:, :n], U)
            out = Xbar @ self.Abar.T
            out[:, :n] = xp
            J[:, :n, :n] = Jx
            return out, J
        out = self.batch_transition(Xbar, U)
        if self.jacobian is None:  # central differences, all runs at once
            J[:, :n, :n] += self._nl.jacobian_rows(np.array(Xbar[:, :n], float), U)
            return out, J
        for i in range(Xbar.shape[0]):
            J[i] = self.transition_jacobian(Xbar[i], U[i])
        return out, J

    @property
    def model_state(self):
        """Map from the plant's states to the filter's, or None (the plant's own map).

        A filter on a plant model (``model=``) works in that model's coordinates; the
        closed-loop simulator starts it at ``model_state(x_0)`` instead of the plant's
        ``model_state(x_0)`` (``observer_initial="exact"``).

        Examples
        --------
        >>> import control as ct
        >>> FaultEKF(ct.ss([[0.5]], [[1.0]], [[1.0]], 0, dt=1.0), [[1.0]], noise_std=0.1,
        ...          fault_rate=1.0).model_state is None
        True
        """
        return None if self.model is None else self.model.model_state

    # filterpy ------------------------------------------------------------------------
    def _check_filterpy(self):
        require("filterpy", "ekf")

    def _new_filter(self, x0):  # pragma: no cover - defined by subclasses
        raise NotImplementedError

    def _update(self, f, y):  # pragma: no cover
        raise NotImplementedError

    def _predict(self, f, u):  # pragma: no cover
        raise NotImplementedError

    # batch interface of the closed-loop simulator ----------------------------------
    def batch_start(self, N, xbar0, y0):
        """Start N filters at the prior ``xbar0`` (N, n+q), ``P0``.

        ``y0`` (N, p) is not used (it is the first measurement, used by
        :meth:`batch_correct`). Returns the batch state: a :class:`BatchKalmanState`
        (``engine="batched"``) or the list of filterpy objects (``engine="filterpy"``).
        """
        if isinstance(N, bool) or not isinstance(N, numbers.Integral) or N < 1:
            raise ValueError(f"N must be the number of runs, an int >= 1; found {N!r}")
        xbar0 = as_matrix("xbar0", xbar0)
        if xbar0.shape != (N, self.nstates):
            raise ValueError(f"xbar0 must have shape ({N}, {self.nstates}); "
                             f"found {xbar0.shape}")
        if self.engine == "filterpy":
            return [self._new_filter(xbar0[i]) for i in range(N)]
        P = np.repeat(self.P0[None], N, axis=0)
        return BatchKalmanState(xbar0.copy(), P, self._batch_sigmas(xbar0, P))

    def batch_correct(self, filters, y):
        """Measurement update with ``y_k`` (N, p); ``xhat_k`` (N, n+q).

        A run whose measurement is not finite (its plant failed, in a batch) is frozen
        for good: its estimate is NaN from then on and the other runs go on.
        """
        y = np.asarray(y, float)
        if y.shape != (len(filters), self.noutputs):  # O(1): the shape, not the values
            raise ValueError(f"y must have shape ({len(filters)}, {self.noutputs}) (runs, "
                             f"outputs); found {y.shape}")
        if isinstance(filters, BatchKalmanState):
            st = filters
            if math.isfinite(np.add.reduce(y, None)) and st.live.all():
                # every run live with a finite measurement (a NaN or an infinity makes
                # the sum NaN or infinite): every row of out is written
                out = np.empty((st.x.shape[0], self.nstates))
                self._batch_update(st, slice(None), np.ascontiguousarray(y), out)
                return out
            st.live &= np.all(np.isfinite(y), axis=1)
            out = np.full((st.x.shape[0], self.nstates), np.nan)
            rows = batched.live_rows(st.live)
            if rows is not None:
                self._batch_update(st, rows, np.ascontiguousarray(y[rows]), out)
            return out
        ok = np.all(np.isfinite(y), axis=1)
        out = np.full((len(filters), self.nstates), np.nan)
        for i, f in enumerate(filters):
            if ok[i] and not getattr(f, "frozen", False):
                out[i] = self._update(f, y[i])
            else:
                f.frozen = True
        return out

    def batch_advance(self, filters, xhat, y, u):
        """Time update with the control ``u_k`` (N, m); returns the batch state."""
        u = np.asarray(u, float)
        if u.shape != (len(filters), self.ninputs):
            raise ValueError(f"u must have shape ({len(filters)}, {self.ninputs}) (runs, "
                             f"inputs); found {u.shape}")
        if isinstance(filters, BatchKalmanState):
            st = filters
            rows = batched.live_rows(st.live)
            if rows is not None:
                self._batch_predict(st, rows, u[rows])
            return st
        for i, f in enumerate(filters):
            if not getattr(f, "frozen", False):
                self._predict(f, u[i])
        return filters

    def _batch_sigmas(self, x, P):  # sigma points of the batch (UKF only)
        return None

    # one run -------------------------------------------------------------------------
    def reset(self, initial_state=None):
        """Start one filter at ``initial_state`` (default 0), cov. P0."""
        x0 = np.zeros(self.nstates) if initial_state is None else as_vector(
            "initial_state", initial_state, self.nstates)
        self.filter = self._new_filter(x0)

    def step(self, y, u=None):
        """Update with y_k, predict with u_k; return [xhat_k; shat_k].

        Parameters
        ----------
        y : array_like
            Measurement ``y_k`` (length p).
        u : array_like, optional
            Known input ``u_k`` (length m; zeros when omitted).
        """
        if getattr(self, "filter", None) is None:
            self.reset()
        y, u = _as_step_vector("y", y), (np.zeros(self.ninputs) if u is None
                                         else _as_step_vector("u", u))
        if y.shape != (self.noutputs,) or not np.all(np.isfinite(y)):
            raise ValueError(f"y must be a finite vector of length {self.noutputs}; "
                             f"found {y!r}")
        if u.shape != (self.ninputs,):
            raise ValueError(f"u must have length {self.ninputs}; found shape {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError(f"u must be finite; found {u!r}")
        xhat = self._update(self.filter, y)
        self._predict(self.filter, u)
        return xhat


class FaultEKF(_AugmentedKalman):
    """Extended Kalman filter with the sensor fault in the state.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time model the UIO uses (``A``, ``B``, ``C``; ``D = 0``).
    Fs : array_like, shape (p, q)
        Sensor-fault matrix.
    Dd : array_like, shape (n, nd), optional
        Disturbance matrix of the model.
    noise_std, disturbance_rms, fault_rate, resolution, model_error, fault_dynamics
        Inputs of the tuning rule :func:`kalman_tuning` (and ``A_s`` of the fault
        model, identity: random walk). ``fault_rate`` is required, and ``resolution``
        when ``noise_std`` is 0; no default is in the case study's units.
    nonlinearity : callable, optional
        ``phi(x, u) -> R^n`` added to ``A x + B u`` (the Lipschitz term of (37)).
    jacobian : callable, optional
        ``dphi/dx (x, u) -> (n, n)``; central differences when omitted.
    vectorized : {None, True, False}
        Whether the batched engine calls ``nonlinearity`` once for the M states of a batch
        as columns (``x`` (n, M), ``u`` (m, M) -> (n, M), as
        :class:`~sftc.plants.base.NonlinearPlant`; also for the central differences)
        instead of once per run. None (default): batched if, on the first batch, it
        gives the per-run results to 1e-12 relative, else the loop (e.g. for
        ``np.linalg.norm(x)``); the decision is in :attr:`vectorized`. True: batched
        (an error if the shape is wrong); False: the loop.
    model : object, optional
        A plant model replacing ``A x + B u`` as the transition (see
        :meth:`from_plant`): batched ``transition(x (M, n), u (M, m)) -> (M, n)``,
        ``jacobian(x, u) -> (M, n, n)`` and ``model_state(x_plant) -> (N, n)``
        (e.g. :class:`sftc.baselines.physical.MMPFilterModel`). ``sys`` then only gives
        ``C``, ``dt`` and the sizes to the tuning rule.
    Q, R, P0 : array_like, optional
        Override the rule's covariances (for studies of the tuning only).
    engine : {"batched", "filterpy"}
        Implementation of the batch interface (module docstring).
    name : str, optional

    Attributes
    ----------
    Abar, Bbar, Cbar : ndarray
        Augmented model ``diag(A, A_s)``, ``[B; 0]``, ``[C, Fs]``.
    Q, R, P0 : ndarray
        Covariances in use; ``tuning`` holds the rule's.

    Notes
    -----
    Per sample, filterpy's ``update`` (with the Joseph-form covariance update) then,
    once the controller has computed ``u_k``, ``predict``:

    .. math::

        K_k &= P_k^- \\bar C^T (\\bar C P_k^- \\bar C^T + R)^{-1}, \\quad
        \\hat{\\bar x}_k = \\hat{\\bar x}_k^- + K_k (y_k - \\bar C \\hat{\\bar x}_k^-), \\\\
        \\hat{\\bar x}_{k+1}^- &= \\bar f(\\hat{\\bar x}_k, u_k), \\quad
        P_{k+1}^- = J_k P_k J_k^T + Q, \\quad J_k = \\partial\\bar f/\\partial\\bar x .

    On a linear model this is the Kalman filter (the tests check it against a
    hand-written one).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=1e-3)
    >>> ekf = FaultEKF(sys, Fs=[[1.0], [0.0]], noise_std=1e-3, fault_rate=100.0)
    >>> for k in range(400):                  # x = 0, bias 0.5 on sensor 0
    ...     xhat = ekf.step([0.5, 0.0], [0.0])
    >>> np.round(xhat, 3).tolist()
    [0.0, 0.5]
    """

    _kind = "ekf"

    def _check_filterpy(self):
        kalman = require("filterpy.kalman", "ekf")
        base = kalman.ExtendedKalmanFilter
        transition = self.transition
        linear = self.nonlinearity is None and self.model is None

        class _AugmentedEKF(base):
            # filterpy: "If you need to compute the next state yourself, override this
            # function" (ExtendedKalmanFilter.predict_x); F is set to the Jacobian first.
            def predict_x(self, u=0):
                if linear:
                    base.predict_x(self, u)
                else:
                    self.x = transition(self.x[:, 0], u[:, 0]).reshape(-1, 1)

        self._filter_class = _AugmentedEKF
        Cbar = self.Cbar
        self._H = lambda x: Cbar
        self._Hx = lambda x: Cbar @ x

    def __getstate__(self):
        state = dict(self.__dict__)
        for key in ("_filter_class", "_H", "_Hx", "filter"):
            state.pop(key, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._check_filterpy()

    def _new_filter(self, x0):
        f = self._filter_class(self.nstates, self.noutputs, self.ninputs)
        f.x = np.array(x0, float).reshape(-1, 1)
        f.P = self.P0.copy()
        f.Q = self.Q
        f.R = self.R
        f.F = self.Abar
        f.B = self.Bbar
        return f

    def _update(self, f, y):
        f.update(y.reshape(-1, 1), self._H, self._Hx)
        return f.x[:, 0]

    def _predict(self, f, u):
        if self.nonlinearity is not None or self.model is not None:
            f.F = self.transition_jacobian(f.x[:, 0], u)
        f.predict(u.reshape(-1, 1))

    # batched engine: filterpy's update / predict for N runs (sftc.baselines.batched)
    def _batch_update(self, st, rows, y, out):
        kernel = _batched_kernels.get("ekf_update", len(y), n=st.x.shape[1], p=y.shape[1])
        if kernel is not None:  # compiled: in place, run by run
            kernel(st.x, st.P, self.Cbar, self.R, y, batched.row_index(rows, len(st.x)), out)
            return
        st.x[rows], st.P[rows] = batched.ekf_update(st.x[rows], st.P[rows], self.Cbar,
                                                    self.R, y)
        out[rows] = st.x[rows]

    def _batch_predict(self, st, rows, u):
        xp, J = self._batch_transition_and_jacobian(st.x[rows], u)
        kernel = _batched_kernels.get("ekf_predict", len(u), n=st.x.shape[1])
        if kernel is not None:
            kernel(st.x, st.P, np.ascontiguousarray(xp),
                   np.ascontiguousarray(J if J.ndim == 3 else J[None]), self.Q,
                   batched.row_index(rows, st.x.shape[0]))
            return
        st.x[rows], st.P[rows] = batched.ekf_predict(xp, st.P[rows], J, self.Q)


class FaultUKF(_AugmentedKalman):
    """Unscented Kalman filter with the sensor fault in the state.

    Parameters
    ----------
    sys, Fs, Dd, noise_std, disturbance_rms, fault_rate, resolution, model_error
        As for :class:`FaultEKF`; also ``fault_dynamics``.
    nonlinearity, vectorized : optional
        ``phi(x, u) -> R^n`` added to ``A x + B u`` (no Jacobian needed), as for
        :class:`FaultEKF`.
    model : object, optional
        A plant model replacing the transition, as for :class:`FaultEKF`.
    engine : {"batched", "filterpy"}
        Implementation of the batch interface (module docstring).
    alpha, beta, kappa : float
        Van der Merwe's scaled sigma points (:class:`filterpy.kalman.MerweScaledSigmaPoints`):
        defaults ``alpha = 1``, ``beta = 2`` (Gaussian prior), ``kappa = 0``, i.e.
        ``2 (n+q)`` points at ``+-sqrt(n+q)`` standard deviations and a zero-weight
        centre point for the mean (no negative weights).
    Q, R, P0 : array_like, optional
        Override the rule's covariances.
    name : str, optional

    Notes
    -----
    filterpy's ``update`` then ``predict`` per sample, as for :class:`FaultEKF`. The
    covariance is symmetrised after each update (``(P + P^T) / 2``), so that rounding
    cannot break the Cholesky factorisation of the sigma points. On a linear model the
    unscented transform is exact and the UKF equals the Kalman filter.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=1e-3)
    >>> ukf = FaultUKF(sys, Fs=[[1.0], [0.0]], noise_std=1e-3, fault_rate=100.0)
    >>> for k in range(400):
    ...     xhat = ukf.step([0.5, 0.0], [0.0])
    >>> np.round(xhat, 3).tolist()
    [0.0, 0.5]
    """

    _kind = "ukf"

    def __init__(self, sys, Fs, Dd=None, *, alpha=1.0, beta=2.0, kappa=0.0, **kwargs):
        self.alpha = positive_scalar("alpha", alpha)
        self.beta = positive_scalar("beta", beta, allow_zero=True)
        if isinstance(kappa, bool) or not isinstance(kappa, numbers.Real):
            raise TypeError(f"kappa must be a real number; found {type(kappa).__name__}")
        if not np.isfinite(kappa):
            raise ValueError(f"kappa must be a finite number; found {kappa!r}")
        self.kappa = float(kappa)
        super().__init__(sys, Fs, Dd, **kwargs)
        self._Wm, self._Wc = batched.merwe_weights(self.nstates, self.alpha, self.beta,
                                                   self.kappa)
        # the sigma points whose plant part differs from the mean's (_sigma_transition)
        n, nb = self.nplant, self.nstates
        self._plant_points = np.r_[0:n + 1, nb + 1:nb + n + 1]

    def _check_filterpy(self):
        kalman = require("filterpy.kalman", "ekf")
        self._kalman = kalman
        batched.merwe_weights(self.nstates, self.alpha, self.beta, self.kappa)  # checks
        self._points = kalman.MerweScaledSigmaPoints(self.nstates, alpha=self.alpha,
                                                     beta=self.beta, kappa=self.kappa)
        transition = self.transition
        Cbar = self.Cbar
        self._fx = lambda x, dt, u: transition(x, u)
        self._hx = lambda x: Cbar @ x

    def __getstate__(self):
        state = dict(self.__dict__)
        for key in ("_kalman", "_points", "_fx", "_hx", "filter"):
            state.pop(key, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._check_filterpy()

    def _new_filter(self, x0):
        f = self._kalman.UnscentedKalmanFilter(self.nstates, self.noutputs, self.dt,
                                               hx=self._hx, fx=self._fx,
                                               points=self._points)
        f.x = np.array(x0, float)
        f.P = self.P0.copy()
        f.Q = self.Q
        f.R = self.R
        # the sigma points of the prior at k = 0, as predict() would leave them
        f.sigmas_f = self._points.sigma_points(f.x, f.P)
        return f

    def _update(self, f, y):
        f.update(y)
        f.P = 0.5 * (f.P + f.P.T)
        return f.x.copy()

    def _predict(self, f, u):
        f.predict(u=u)

    # batched engine: filterpy's UKF for N runs (sftc.baselines.batched)
    def _batch_sigmas(self, x, P):
        return batched.sigma_points(x, P, self.alpha, self.kappa)

    def _batch_update(self, st, rows, y, out):
        _, K, n = st.sigmas.shape  # the kernel's dimensions: specialized for large N
        kernel = _batched_kernels.get("ukf_update", len(y), n=n, p=y.shape[1], K=K)
        if kernel is not None:  # compiled: in place, run by run
            kernel(st.x, st.P, st.sigmas, self.Cbar, self._Wm, self._Wc, self.R, y,
                   batched.row_index(rows, st.x.shape[0]), out)
            return
        sig = st.sigmas[rows]
        x, P = batched.ukf_update(st.x[rows], st.P[rows], sig, sig @ self.Cbar.T,
                                  self._Wm, self._Wc, self.R, y)
        st.x[rows], st.P[rows] = x, 0.5 * (P + np.swapaxes(P, -1, -2))
        out[rows] = x

    def _batch_predict(self, st, rows, u):
        N, K, nb = st.sigmas.shape
        sigmas = _batched_kernels.get("ukf_sigmas", len(u), n=nb)
        if sigmas is not None:  # compiled: the points, then the prior in place
            idx = batched.row_index(rows, N)
            c = (self.alpha ** 2 * (nb + self.kappa) - nb) + nb  # lambda + n, as sigma_points
            sig = np.empty((idx.size, K, nb))
            if not sigmas(st.x, st.P, idx, c, sig):
                raise np.linalg.LinAlgError("Matrix is not positive definite")
            sf = np.ascontiguousarray(self._sigma_transition(sig, u))
            if not _batched_kernels.get("ukf_prior", len(u), n=nb, K=K)(
                    sf, self._Wm, self._Wc, self.Q, c, idx, st.x, st.P, st.sigmas):
                raise np.linalg.LinAlgError("Matrix is not positive definite")
            return
        sig = batched.sigma_points(st.x[rows], st.P[rows], self.alpha, self.kappa)
        st.x[rows], st.P[rows], st.sigmas[rows] = batched.ukf_predict(
            self._sigma_transition(sig, u), self._Wm, self._Wc, self.Q, self.alpha,
            self.kappa)

    def _sigma_transition(self, sig, u):
        """The transition of the sigma points sig (M, K, n+q) of M runs (internal)."""
        M, K, nb = sig.shape
        if self.model is None and self.nonlinearity is None:  # linear: B u once per run
            # (one input: one product per entry, the numbers of repeating u for each point)
            sf = (sig.reshape(M * K, nb) @ self.Abar.T).reshape(M, K, nb)
            sf += (u @ self.Bbar.T)[:, None, :]
        elif self.model is None:
            sf = self.batch_transition(sig.reshape(M * K, nb),
                                       np.repeat(u, K, axis=0)).reshape(M, K, nb)
        else:
            # U is upper triangular: the points along the q fault directions have the
            # plant part of the mean, whose transition is computed once (the same numbers
            # as computing it again: the model maps each row on its own)
            n, idx = self.nplant, self._plant_points
            sf = sig @ self.Abar.T  # the fault part, A_s s
            xp = self.model.transition(sig[:, idx, :n].reshape(-1, n),
                                       np.repeat(u, idx.size, axis=0)).reshape(M, -1, n)
            sf[:, :, :n] = xp[:, :1]
            sf[:, idx, :n] = xp
        return sf
