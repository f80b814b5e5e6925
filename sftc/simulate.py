"""Closed-loop simulation: plant + sensor fault + observer + compensation (56) + PID.

Everything is vectorised across N runs from the start: every signal is an array with a
leading run axis, and one call simulates N scenarios (different seeds, faults,
disturbances, with or without compensation) in lock-step, one numpy operation per signal
and time step. Per time step k:

1. ``y_k = h(x_k) + F_s s_k + v_k`` (true output, sensor fault, measurement noise), or
   ``y_k = fault_k(h(x_k) + v_k)`` through the ``sensor_fault`` hook;
2. the observer gives ``xhat_k = z_k + H (y_k - y_op)`` (19);
3. the residual ``r_k`` and alarm ``|r_k| > k`` (55)/(56);
4. ``y_c,k = y_k - F_s shat_k`` while the alarm is on and compensation is enabled (56);
5. ``u_k = PID(y_r,k, y_c,k[feedback])``;
6. ``z_{k+1} = F z_k + Sigma B u_k + L (y_k - y_op)`` and ``x_{k+1} = f(x_k, u_k, d_k)``.

Plants
------
:func:`simulate_closed_loop` takes

- a discrete-time ``control.StateSpace`` (wrapped in :class:`LinearPlant`): the PID
  drives its input ``u[0]``; its other inputs ``u[1:]`` and the columns of an optional
  disturbance matrix ``Dd`` are the exogenous signals ``disturbance``; a feedthrough D
  is allowed from those, not from ``u[0]`` (that would be an algebraic loop through the
  PID);
- a discrete-time ``control.NonlinearIOSystem`` (wrapped in :class:`NonlinearPlant`):
  same input convention, its update function evaluated on all runs at once when it
  accepts 2-D arrays (checked against a per-run loop on the first step);
- any object implementing the batched plant protocol :class:`BatchPlant` (the physical
  actuator :class:`sftc.casestudy.MMPPlant` does).

The simulator refuses continuous-time plants and observers, sampling times that differ
between plant, observer, PID and ``timepts``, and observers whose sizes do not match the
plant (measurements, model states, inputs).

Sensor faults
-------------
An additive fault ``s`` enters as ``y + F_s s`` (arguments ``fault`` and ``Fs``). Faults
that depend on the true measurement (a sensor stuck at its last value, a gain error) go
through the ``sensor_fault`` hook, an object with

``start()``
    returns the hook's per-run state (anything; e.g. the held values of stuck sensors);
``step(k, y, state)``
    takes the healthy, noisy measurement ``y`` (N, p) of step ``k`` and returns
    ``(y_faulty (N, p), s_equivalent (N, q), state)``; ``s_equivalent`` is recorded as
    the run's fault (the ground truth a fault estimate is scored against), e.g.
    ``pinv(Fs) (y_faulty - y)``.

:class:`sftc.campaign.SensorFaultInjector` implements it for additive, gain and stuck-at
:class:`~sftc.faults.FaultSignal` objects.
"""

import math
import numbers
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from . import _kernels
from ._validate import as_matrix, check_choice, positive_scalar
from .detection import SensorFaultCompensator
from .pid import PID

__all__ = ["BatchPlant", "SensorFaultHook", "LinearPlant", "NonlinearPlant", "as_plant",
           "simulate_closed_loop", "ClosedLoopSignals"]


@runtime_checkable
class BatchPlant(Protocol):
    """The batched plant protocol of :func:`simulate_closed_loop`.

    Implement it for a plant that is neither a ``StateSpace`` nor a
    ``NonlinearIOSystem`` (e.g. a stiff physical model with its own integrator). Every
    array has a leading run axis N.

    Attributes
    ----------
    nstates : int
        State dimension n.
    noutputs : int
        Number of measurements p.
    dt : float, optional
        Sampling time; when present it must equal the spacing of ``timepts``.
    ndisturbances : int, optional
        Width of ``d`` in ``step`` (default 1: ``d`` has shape (N,)).
    y_op, u_op : optional
        For an observer designed on a model in deviation coordinates: the measurement
        (p,) and the input at the model's operating point (default zeros).

    Methods
    -------
    step(x, u, d)
        Next states (N, n) from states ``x`` (N, n), the PID's input ``u`` (N,) and the
        disturbance ``d`` ((N,) or (N, ndisturbances)).
    output(x)
        Measurements (N, p) without fault or noise.
    position(x), optional
        The controlled quantity (N,) recorded as ``position`` (default ``x[:, 0]``).
    model_state(x), optional
        States in the observer's model coordinates (N, n_model), used to start the
        observer at the true state (default ``x``).

    Examples
    --------
    A first-order lag written by hand, checked against the protocol:

    >>> import numpy as np
    >>> class Lag:
    ...     nstates, noutputs, dt = 1, 1, 0.1
    ...     def step(self, x, u, d):
    ...         return 0.9 * x + 0.1 * (u + d)[:, None]
    ...     def output(self, x):
    ...         return x
    >>> isinstance(Lag(), BatchPlant)
    True
    >>> import sftc
    >>> sig = sftc.simulate_closed_loop(Lag(), None, dict(Kp=1.0, Ki=0.5, Kd=0.0),
    ...                                 timepts=np.arange(400) * 0.1, reference=1.0)
    >>> round(float(sig.position[0, -1]), 4)             # integral action: no offset
    1.0
    """

    nstates: int
    noutputs: int

    def step(self, x, u, d):
        ...

    def output(self, x):
        ...


@runtime_checkable
class SensorFaultHook(Protocol):
    """The ``sensor_fault`` hook of :func:`simulate_closed_loop` (see the module
    docstring).

    Examples
    --------
    A sensor that reads 10 % high (a gain fault) from step 5 on:

    >>> import numpy as np
    >>> class Gain:
    ...     def start(self):
    ...         return None
    ...     def step(self, k, y, state):
    ...         yf = y * (1.1 if k >= 5 else 1.0)
    ...         return yf, yf - y, state          # Fs = I: the additive equivalent
    >>> isinstance(Gain(), SensorFaultHook)
    True
    """

    def start(self):
        ...

    def step(self, k, y, state):
        ...


def _discrete_dt(what, sys):
    if not sys.isdtime(strict=True):
        raise ValueError(
            f"{what} must be discrete-time (dt > 0 or dt=True); found dt={sys.dt!r}. "
            "Discretise it first, e.g. with control.c2d(sys, Ts) or sys.sample(Ts).")
    return sys.dt


class _StatePlant:
    """What LinearPlant and NonlinearPlant share: the position state, model coordinates."""

    def _set_position(self, position):
        n = self.nstates
        if isinstance(position, bool) or not isinstance(position, numbers.Integral) \
                or not 0 <= position < n:
            raise ValueError(f"position must be a state index in [0, {n}); found {position!r}")
        self.position_index = int(position)

    def position(self, x):
        """True position (state ``position``) of a batch of states, shape (N,).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> plant = LinearPlant(ct.ss([[0.5, 0.0], [0.0, 1.0]], [[1.0], [0.0]],
        ...                           [[2.0, 0.0]], 0, dt=1.0), position=1)
        >>> plant.position(np.array([[1.0, 3.0]]))
        array([3.])
        """
        return x[:, self.position_index]

    def model_state(self, x):
        """States in the observer's model coordinates (here the states themselves).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> plant = LinearPlant(ct.ss([[0.5, 0.0], [0.0, 1.0]], [[1.0], [0.0]],
        ...                           [[2.0, 0.0]], 0, dt=1.0), position=1)
        >>> plant.model_state(np.array([[1.0, 3.0]]))
        array([[1., 3.]])
        """
        return x


class LinearPlant(_StatePlant):
    """Batched discrete LTI plant ``x+ = A x + B u + Dd d``, ``y = C x + D u``.

    The PID drives the input ``u[0]``; the other inputs ``u[1:]`` of ``sys`` and the
    columns of ``Dd`` together are the disturbance ``d`` of ``step``
    (``ndisturbances = ninputs - 1 + Dd.shape[1]``, in that order).

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time; any number of inputs (at least one); ``D[:, 0]`` must be zero
        (a feedthrough from the controlled input closes an algebraic loop through the
        PID), the other columns of D are applied to the disturbance inputs.
    Dd : array_like, optional
        Disturbance matrix n x d of further disturbances.
    position : int
        Index of the state reported as the true position (default 0).

    Raises
    ------
    TypeError
        If ``sys`` is not a ``control.StateSpace``.
    ValueError
        If ``sys`` is continuous-time, has no input, a feedthrough from ``u[0]``, or
        ``Dd`` or ``position`` do not fit it.

    See Also
    --------
    simulate_closed_loop : Where a plant is simulated.
    ftc_interconnect : The loop as one python-control system.

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> plant = LinearPlant(ct.ss([[0.5]], [[1.0]], [[2.0]], 0, dt=1.0))
    >>> plant.step(np.ones((2, 1)), np.array([0.0, 1.0]), np.zeros(2))
    array([[0.5],
           [1.5]])

    A second input is a disturbance input:

    >>> plant = LinearPlant(ct.ss([[0.5]], [[1.0, 2.0]], [[1.0]], [[0.0, 3.0]], dt=1.0))
    >>> plant.ndisturbances
    1
    >>> plant.output(np.ones((1, 1)), np.array([[1.0]]))   # C x + D[:, 1] d
    array([[4.]])
    """

    def __init__(self, sys, Dd=None, position=0):
        import control as ct

        if not isinstance(sys, ct.StateSpace):
            raise TypeError("sys must be a discrete-time control.StateSpace; "
                            f"found {type(sys).__name__}")
        self.dt = _discrete_dt("sys", sys)
        self.A = np.asarray(sys.A, float)
        self.B = np.asarray(sys.B, float)
        self.C = np.asarray(sys.C, float)
        self.D = np.asarray(sys.D, float)
        n, m, p = self.A.shape[0], self.B.shape[1], self.C.shape[0]
        if n == 0:
            raise ValueError("sys must have at least one state; found nstates=0")
        if m == 0:
            raise ValueError("sys must have at least one input (u[0], driven by the PID); "
                             "found 0 inputs")
        if np.any(self.D[:, 0] != 0):
            rows = [int(i) for i in np.flatnonzero(self.D[:, 0])]
            raise ValueError(
                "sys must have D = 0 from its controlled input u[0] (no algebraic loop "
                f"through the PID); found D[:, 0] nonzero in output(s) {rows}")
        self.Dd = np.zeros((n, 0)) if Dd is None else as_matrix("Dd", Dd, (n, None))
        self.nstates, self.noutputs, self.ninputs = n, p, m
        self.ndisturbances = (m - 1) + self.Dd.shape[1]
        self._W = np.hstack([self.B[:, 1:], self.Dd])           # n x ndisturbances
        self._Dy = np.hstack([self.D[:, 1:], np.zeros((p, self.Dd.shape[1]))])
        self.feedthrough = bool(np.any(self._Dy != 0))
        self._set_position(position)
        self.y_op = np.zeros(p)
        self.u_op = 0.0

    def _d(self, d, N):
        nd = self.ndisturbances
        if d is None or nd == 0:
            return None
        d = np.asarray(d, float)
        return d.reshape(N, 1) if d.ndim == 1 else d.reshape(N, nd)

    def step(self, x, u, d):
        """Next states of a batch: ``x @ A.T + u B[:, 0] + d W.T`` (``W = [B[:, 1:], Dd]``).

        ``x``: (N, n); ``u``: (N,); ``d``: (N,) or (N, ndisturbances) (ignored when the
        plant has no disturbance input).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> plant = LinearPlant(ct.ss([[0.5, 0.0], [0.0, 1.0]], [[1.0], [0.0]],
        ...                           [[2.0, 0.0]], 0, dt=1.0), position=1)
        >>> plant.step(np.ones((1, 2)), np.array([1.0]), np.zeros(1))
        array([[1.5, 1. ]])
        """
        out = x @ self.A.T + u[:, None] * self.B[:, 0]
        d = self._d(d, x.shape[0])
        if d is None:
            return out
        if d.shape[1] == 1:
            return out + d[:, 0][:, None] * self._W[:, 0]
        return out + d @ self._W.T

    def output(self, x, d=None):
        """Measured outputs ``x @ C.T (+ d @ D[:, 1:].T)`` of a batch, shape (N, p).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> plant = LinearPlant(ct.ss([[0.5, 0.0], [0.0, 1.0]], [[1.0], [0.0]],
        ...                           [[2.0, 0.0]], 0, dt=1.0), position=1)
        >>> plant.output(np.array([[1.0, 3.0]]))
        array([[2.]])
        """
        y = x @ self.C.T
        d = self._d(d, x.shape[0]) if self.feedthrough else None
        return y if d is None else y + d @ self._Dy.T


class NonlinearPlant(_StatePlant):
    """A discrete-time ``control.NonlinearIOSystem`` as a batched plant.

    The PID drives the input ``u[0]``; the other inputs ``u[1:]`` are the disturbance
    ``d`` of ``step``. The output function must not depend on ``u[0]`` (checked by
    :func:`simulate_closed_loop` at the initial state).

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        Discrete-time (``dt > 0`` or ``True``), with an update function.
    position : int
        Index of the state reported as the true position (default 0).
    vectorized : bool, optional
        True: the update and output functions accept states (n, N) and inputs (m, N)
        and return (n, N) / (p, N), one call for all runs; False: one call per run;
        None (default): try the batched call on the first step and use it if it gives
        the per-run results (to 1e-12 relative), else loop.
    params : dict, optional
        Parameters passed to the system's functions (default ``sys.params``).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> sys = ct.nlsys(lambda t, x, u, p: 0.9 * x + 0.1 * np.tanh(u[0]),
    ...                lambda t, x, u, p: x, states=1, inputs=1, outputs=1, dt=0.1)
    >>> plant = NonlinearPlant(sys)
    >>> plant.step(np.ones((2, 1)), np.zeros(2), None).round(6)
    array([[0.9],
           [0.9]])
    >>> plant.vectorized                     # found on the first call
    True
    """

    def __init__(self, sys, position=0, vectorized=None, params=None):
        import control as ct

        if not isinstance(sys, ct.NonlinearIOSystem) or isinstance(sys, ct.StateSpace):
            raise TypeError("sys must be a control.NonlinearIOSystem; "
                            f"found {type(sys).__name__}")
        self.dt = _discrete_dt("sys", sys)
        if sys.updfcn is None or sys.nstates == 0:
            raise ValueError("sys must have states and an update function; found a static "
                             "system")
        if sys.ninputs == 0:
            raise ValueError("sys must have at least one input (u[0], driven by the PID); "
                             "found 0 inputs")
        self.sys = sys
        self.nstates, self.noutputs, self.ninputs = sys.nstates, sys.noutputs, sys.ninputs
        self.ndisturbances = sys.ninputs - 1
        self.params = dict(sys.params if params is None else params)
        if vectorized not in (None, True, False):
            raise ValueError(f"vectorized must be None, True or False; found {vectorized!r}")
        self._vec = {"update": vectorized, "output": vectorized}
        self._set_position(position)
        self.y_op = np.zeros(self.noutputs)
        self.u_op = 0.0

    def _inputs(self, u, d, N):
        U = np.empty((self.ninputs, N))
        U[0] = u
        if self.ndisturbances:
            U[1:] = np.zeros((self.ndisturbances, N)) if d is None else \
                np.asarray(d, float).reshape(N, self.ndisturbances).T
        return U

    @property
    def vectorized(self):
        """Whether the update function is called once for all runs (None: not known yet).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> sys = ct.nlsys(lambda t, x, u, p: x, None, states=1, inputs=1, outputs=1,
        ...                dt=1.0)
        >>> NonlinearPlant(sys, vectorized=False).vectorized
        False
        """
        return self._vec["update"]

    def _call(self, role, fcn, width, t, x, U):
        N = x.shape[0]
        vec = self._vec[role]
        loop = None
        if vec is not True:
            loop = np.empty((N, width))
            for i in range(N):
                loop[i] = np.reshape(fcn(t, x[i], U[:, i], self.params), width)
            if vec is False or N == 1:
                return loop
        try:
            with np.errstate(all="ignore"):
                out = np.asarray(fcn(t, x.T, U, self.params), float)
            batch = np.reshape(out, (width, N)).T if out.size == width * N else None
        except Exception:
            if vec:
                raise
            batch = None
        if vec is None:
            ok = batch is not None and np.allclose(batch, loop, rtol=1e-12, atol=0)
            self._vec[role] = bool(ok)
            return batch if ok else loop
        if batch is None:
            raise ValueError(f"vectorized=True: {fcn.__name__} returned shape {out.shape} "
                             f"for {N} runs; expected ({width}, {N})")
        return batch

    def step(self, x, u, d, t=0.0):
        """Next states (N, n): the update function at time ``t`` for every run.

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> sys = ct.nlsys(lambda t, x, u, p: x + u[0] * u[1], None, states=1, inputs=2,
        ...                outputs=1, dt=1.0)
        >>> NonlinearPlant(sys).step(np.zeros((1, 1)), np.array([2.0]), np.array([3.0]))
        array([[6.]])
        """
        N = x.shape[0]
        return self._call("update", self.sys.updfcn, self.nstates, t, x, self._inputs(u, d, N))

    def output(self, x, d=None, t=0.0, u=None):
        """Measurements (N, p) at time ``t`` (``u[0]`` taken as 0 unless given).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> sys = ct.nlsys(lambda t, x, u, p: x, lambda t, x, u, p: x ** 2, states=1,
        ...                inputs=1, outputs=1, dt=1.0)
        >>> NonlinearPlant(sys).output(np.array([[3.0]]))
        array([[9.]])
        """
        N = x.shape[0]
        U = self._inputs(np.zeros(N) if u is None else u, d, N)
        if self.sys.outfcn is None:
            return np.array(x, float)
        return self._call("output", self.sys.outfcn, self.noutputs, t, x, U)


def as_plant(plant, Dd=None):
    """The batched plant :func:`simulate_closed_loop` runs for ``plant``.

    A ``control.StateSpace`` becomes a :class:`LinearPlant` (with ``Dd``), a
    ``control.NonlinearIOSystem`` a :class:`NonlinearPlant`; an object implementing
    :class:`BatchPlant` is returned as it is.

    Raises
    ------
    TypeError
        If ``plant`` is none of these (the message names the missing members).

    Examples
    --------
    >>> import control as ct
    >>> as_plant(ct.ss([[0.5]], [[1.0]], [[1.0]], 0, dt=0.1))   # doctest: +ELLIPSIS
    <sftc.simulate.LinearPlant object at ...>
    """
    if Dd is None and type(plant) in (LinearPlant, NonlinearPlant):
        return plant  # checked when it was made
    try:
        import control as ct
    except ImportError:  # pragma: no cover - python-control is a hard dependency
        ct = None
    if ct is not None and isinstance(plant, ct.NonlinearIOSystem):
        _discrete_dt("plant", plant)
    if ct is not None and isinstance(plant, ct.StateSpace):
        return LinearPlant(plant, Dd=Dd)
    if Dd is not None:
        raise TypeError("Dd applies to a control.StateSpace plant only; found "
                        f"{type(plant).__name__} (give it its own disturbance input)")
    if ct is not None and isinstance(plant, ct.NonlinearIOSystem):
        return NonlinearPlant(plant)
    missing = [name for name in ("nstates", "noutputs", "step", "output")
               if not hasattr(plant, name)]
    if missing:
        raise TypeError(
            "plant must be a discrete-time control.StateSpace, a control.NonlinearIOSystem "
            f"or implement sftc.BatchPlant; found {type(plant).__name__} without "
            + ", ".join(missing))
    return plant


def _batch(name, value, N, T, inner=None, finite=True):
    """Broadcast ``value`` to shape (N, T) or (N, inner, T); ``finite=False`` leaves the
    finiteness check to the compiled loop (:func:`_check_deferred`)."""
    want = (N, T) if inner is None else (N, inner, T)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers broadcasting to shape {want} "
                         f"([run, (channel,) time]); found {_found(value)}") from None
    try:
        if inner is None:
            if arr.ndim == 1:
                arr = arr[None, :]
        else:
            if arr.ndim == 1:
                arr = arr[None, None, :]
            elif arr.ndim == 2:
                arr = arr[None, :, :] if arr.shape[0] == inner and arr.shape[1] == T \
                    else arr[:, None, :]
        out = arr if arr.shape == want else np.broadcast_to(arr, want)
    except ValueError:
        raise ValueError(f"{name} must broadcast to shape {want} ([run, (channel,) time]); "
                         f"found shape {arr.shape}") from None
    if finite and not np.isfinite(arr).all():  # arr, not its broadcast: each value once
        raise ValueError(f"{name} must be finite; found non-finite values")
    return out


_DEFERRED = ("reference", "fault", "disturbance", "noise")  # columns 3-6 of chk


def _check_deferred(t, chk=None, arrays=None):
    """The checks :func:`_check_timing` and :func:`_batch` left to the compiled loop,
    with their messages and in their order: from the kernel's ``chk`` (one row per run:
    smallest and largest step of ``t``, then sums that are NaN exactly when ``t``, the
    reference, the fault, the disturbance or the noise has a non-finite value; see
    ``sftc._kernels``), or, when the loop did not run compiled, from ``arrays`` (the
    four inputs, or None where absent) directly."""
    if chk is not None:
        # every run reads the same t, so row 0 has its steps; a column sum is NaN exactly
        # when an entry is (the entries are 0 or NaN)
        row = (chk[0] if chk.shape[0] == 1 else
               np.concatenate([chk[0, :3], chk[:, 3:].sum(axis=0)])).tolist()
        if t.size > 1:
            _check_steps(t, row[0], row[1], row[2] == row[2])
        if row[3] + row[4] + row[5] + row[6] == 0.0:  # the common case: all finite
            return
        bad = [v != v for v in row[3:]]
    else:
        if t.size > 1:
            _check_steps(t, *_step_range(t), math.isfinite(t[0]))
        bad = [a is not None and not np.isfinite(a).all() for a in arrays]
    for name, b in zip(_DEFERRED, bad):
        if b:
            raise ValueError(f"{name} must be finite; found non-finite values")


@dataclass
class ClosedLoopSignals:
    """Arrays of one batch simulation, each with a leading run axis (N, ..., T).

    Examples
    --------
    >>> import control as ct, numpy as np
    >>> from sftc.casestudy import build_configuration, THRESHOLD
    >>> from sftc.pid import PAPER_GAINS
    >>> cfg = build_configuration("paper")
    >>> t = np.arange(100) * 1e-3
    >>> sig = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, timepts=t,
    ...                            reference=np.ones((2, 100)), fault=0.0, Fs=cfg.Fs,
    ...                            threshold=THRESHOLD, initial_state=cfg.plant.initial)
    >>> sig.position.shape, sig.alarm.dtype
    ((2, 100), dtype('bool'))
    """

    timepts: np.ndarray
    reference: np.ndarray
    position: np.ndarray
    measured: np.ndarray
    compensated: np.ndarray
    feedback: np.ndarray
    xhat: np.ndarray
    shat: np.ndarray
    residual: np.ndarray
    alarm: np.ndarray
    control: np.ndarray
    fault: np.ndarray
    states: np.ndarray

    def to_response(self, run=0):
        """One run as a ``control.TimeResponseData`` with labelled outputs (all signals
        must have been recorded).

        Examples
        --------
        >>> import numpy as np
        >>> from sftc.casestudy import build_configuration, THRESHOLD
        >>> from sftc.pid import PAPER_GAINS
        >>> cfg = build_configuration("paper")
        >>> t = np.arange(300) * 1e-3
        >>> sig = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, timepts=t,
        ...                            reference=np.ones(300), fault=0.1 * (t >= 0.1),
        ...                            Fs=cfg.Fs, threshold=THRESHOLD,
        ...                            initial_state=cfg.plant.initial)
        >>> resp = sig.to_response(0)
        >>> resp.outputs.shape, resp.output_labels[:4]
        ((11, 300), ['y_r', 'x_true', 'y[0]', 'yc[0]'])
        """
        import control as ct

        missing = [f for f in ("position", "measured", "compensated", "xhat", "shat",
                               "residual", "alarm", "control", "states")
                   if getattr(self, f) is None]
        if missing:
            raise ValueError("to_response needs every signal; not recorded: "
                             + ", ".join(missing))

        p = self.measured.shape[1]
        nx, q = self.xhat.shape[1], self.shat.shape[1]
        outputs = np.vstack([
            self.reference[run][None], self.position[run][None], self.measured[run],
            self.compensated[run], self.xhat[run], self.shat[run], self.residual[run],
            self.alarm[run][None].astype(float), self.control[run][None],
        ])
        labels = (["y_r", "x_true"] + [f"y[{k}]" for k in range(p)]
                  + [f"yc[{k}]" for k in range(p)] + [f"xhat[{i}]" for i in range(nx)]
                  + [f"shat[{j}]" for j in range(q)] + [f"r[{k}]" for k in range(p)]
                  + ["alarm", "u[0]"])
        return ct.TimeResponseData(
            self.timepts, outputs, self.states[run], self.fault[run], output_labels=labels,
            state_labels=[f"x[{i}]" for i in range(self.states.shape[1])],
            input_labels=[f"s[{j}]" for j in range(self.fault.shape[1])],
            sysname="closed_loop")


def simulate_closed_loop(plant, observer, pid, *, timepts, reference, fault=None, Fs=None,
                         disturbance=None, noise=None, sensor_fault=None, sftc=True,
                         threshold=None, residual="fault", feedback=0, initial_state=None,
                         observer_initial="exact", Dd=None, backend="auto", record=None):
    """Simulate N closed loops with sensor fault compensation, vectorised across runs.

    Parameters
    ----------
    plant : control.StateSpace, control.NonlinearIOSystem or BatchPlant
        Discrete-time plant (see the module docstring): the PID drives its input
        ``u[0]``; its other inputs are the ``disturbance``.
    observer : UnknownInputObserver, LipschitzUIO, object or None
        :class:`sftc.UnknownInputObserver`, :class:`sftc.LipschitzUIO` or any object
        with ``Fs``, ``plant_C`` and the batch interface ``batch_start``,
        ``batch_correct``, ``batch_advance`` (the EKF/UKF baselines); None runs the
        loop without estimator (no compensation). An observer designed with one input
        gets ``u[0] - u_op``; one designed on all the plant's inputs also gets the
        disturbance inputs.
    pid : dict or PID
        Gains ``dict(Kp=, Ki=, Kd=, output_limits=None, ...)`` (any keyword of
        :class:`sftc.PID` but ``dt`` and ``n_runs``), or a :class:`~sftc.PID` whose
        settings (not its state) are used; its ``dt`` must match.
    timepts : array_like, shape (T,)
        Uniform sample times; their spacing must equal the ``dt`` of the plant, the
        observer and the PID (where they have one).
    reference : array_like, shape (T,) or (N, T)
    fault : array_like, optional
        Additive sensor fault s entering as ``Fs s``: shape (T,), (q, T), (N, T) or
        (N, q, T) (default zero).
    Fs : array_like, shape (p, q), optional
        How the fault enters the measurement (the true one; default the observer's).
    disturbance : array_like, optional
        Disturbance d of the plant: (T,) or (N, T) for one channel, (nd, T) or
        (N, nd, T) for nd channels (a ``StateSpace``'s inputs ``u[1:]`` then the
        columns of ``Dd``).
    noise : array_like, optional
        Measurement noise, shape (N, p, T) or broadcastable.
    sensor_fault : SensorFaultHook, optional
        Fault injection for faults that depend on the true measurement (stuck-at,
        gain, ...; see the module docstring); exclusive with ``fault``. The hook gets
        the healthy noisy measurement of each step and returns the faulty one and the
        equivalent additive fault, which is recorded in ``signals.fault``.
    sftc : bool or array_like of bool, shape (N,)
        Compensation on (True) or off, per run.
    threshold : float
        Threshold k of (56) in the units of y; required with an observer. There is no
        default: a level right for one plant never fires (or always fires) on
        another. Choose it above the peak fault-free residual of your loop (run it with
        ``fault=None`` and your noise, take a margin over ``max |signals.residual|``)
        and below the smallest fault that must be compensated.
    residual : {"fault", "paper"}
        Residual driving the switch (:mod:`sftc.detection`).
    feedback : int
        Index of the measurement fed to the PID.
    initial_state : array_like, optional
        Plant initial state, (n,) or (N, n).
    observer_initial : {"exact", "zero"} or array_like
        ``"exact"``: the observer starts at the true (model) state and zero fault, as in
        the paper's simulation (the model state is ``observer.model_state(x_0)`` when
        the estimator has such a map, ``plant.model_state(x_0)`` otherwise);
        ``"zero"``: ``z_0 = 0``; or the first estimate ``[xhat_0; shat_0]`` itself,
        shape (n + q,) or (N, n + q) (then ``z_0 = xbar_0 - H y_0``, as in
        ``batch_start``).
    Dd : array_like, optional
        Disturbance matrix n x nd of a ``StateSpace`` plant (as in
        :func:`sftc.design_uio`).
    record : sequence of str, optional
        Signals to keep (default all): names of the :class:`ClosedLoopSignals`
        arrays ``position``, ``measured``, ``compensated``, ``feedback``, ``xhat``,
        ``shat``, ``residual``, ``alarm``, ``control``, ``states``; the others are None.
        Large campaigns record only what their metrics need.
    backend : {"auto", "numba", "numpy"}
        ``"auto"`` uses the compiled loop (``sftc._kernels``, the ``fast`` extra)
        when numba is installed and the case is supported (a single-input
        :class:`LinearPlant` with at most one disturbance channel, a linear
        :class:`~sftc.UnknownInputObserver`, PID with clamping anti-windup, no
        ``sensor_fault`` hook), and the numpy loop otherwise; both give the same
        numbers to rounding.

    Returns
    -------
    ClosedLoopSignals
        Use ``.to_response(run)`` for a ``control.TimeResponseData``.

    Raises
    ------
    ValueError
        For a continuous-time plant or observer, sampling times that differ, an
        observer whose sizes do not fit the plant, a missing threshold, or signals of
        the wrong shape.
    TypeError
        For a plant that is neither a python-control system nor a :class:`BatchPlant`.

    See Also
    --------
    UnknownInputObserver : The observer of the loop.
    SensorFaultCompensator : The compensation switch (56).
    PID : The controller.
    LinearPlant : A discrete-time StateSpace as a batched plant.

    Examples
    --------
    Two runs of the paper's configuration, 0.3 s, a 0.1 mm bias fault from 0.1 s,
    without and with compensation:

    >>> import numpy as np
    >>> from sftc.casestudy import build_configuration, THRESHOLD
    >>> from sftc.pid import PAPER_GAINS
    >>> cfg = build_configuration("paper")
    >>> t = np.arange(300) * 1e-3
    >>> sig = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, timepts=t,
    ...                            reference=np.ones(300), fault=0.1 * (t >= 0.1),
    ...                            Fs=cfg.Fs, sftc=[False, True], threshold=THRESHOLD,
    ...                            initial_state=cfg.plant.initial)
    >>> sig.position.shape, sig.shat.shape
    ((2, 300), (2, 1, 300))
    >>> round(float(sig.shat[1, 0, -1]), 2)     # the fault estimate
    0.1

    A sensor stuck at its last value from 0.1 s, through the ``sensor_fault`` hook (the
    hook gets the healthy measurement of each step and returns the faulty one and the
    equivalent additive fault):

    >>> class Stuck:
    ...     def start(self):
    ...         return None                              # the held value
    ...     def step(self, k, y, held):
    ...         if k < 100:
    ...             return y, np.zeros((len(y), 1)), None
    ...         held = y.copy() if held is None else held
    ...         return held, held - y, held
    >>> sig = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, timepts=t,
    ...                            reference=1.0 + t, sensor_fault=Stuck(),
    ...                            threshold=THRESHOLD, initial_state=cfg.plant.initial)
    >>> bool(np.all(sig.measured[0, 0, 100:] == sig.measured[0, 0, 100]))
    True
    >>> bool(sig.fault[0, 0, -1] < 0)                  # the sensor reads too low
    True
    """
    plant = as_plant(plant, Dd)
    # where the compiled loop may run, the checks that cost a pass over every sample
    # (spacing of timepts, finite inputs) are made inside it (_check_deferred)
    deferred = (backend != "numpy" and sensor_fault is None and type(plant) is LinearPlant
                and observer is not None and type(observer) is _uio_class()
                and _kernels.numba_available())
    timepts, dt = _check_timing(timepts, plant, observer, pid, deferred)
    T = timepts.shape[0]
    p = int(plant.noutputs)
    if sensor_fault is not None:
        if not isinstance(sensor_fault, SensorFaultHook):
            raise TypeError("sensor_fault must have methods start() and step(k, y, state) "
                            f"(sftc.simulate.SensorFaultHook); found "
                            f"{type(sensor_fault).__name__}")
        if fault is not None:
            raise ValueError("give either fault (additive, through Fs) or sensor_fault; "
                             "found both")
    if Fs is None:
        if observer is not None:
            Fs = observer.Fs
            if np.shape(Fs)[0] != p:
                raise ValueError(f"observer has {np.shape(Fs)[0]} measurements (rows of "
                                 f"observer.Fs); the plant has {p} outputs")
        elif fault is None:
            Fs = np.zeros((p, 1))
        else:
            raise ValueError("Fs is required with a fault and no observer: the p x q matrix "
                             "through which the fault enters the measurement")
    Fs = as_matrix("Fs", Fs)
    if Fs.shape[0] != p:
        raise ValueError(f"Fs must have {p} rows (plant outputs); found {Fs.shape[0]}")
    q = Fs.shape[1]
    nd = int(getattr(plant, "ndisturbances", 1))
    if nd == 0 and disturbance is not None:
        raise ValueError("disturbance given, but the plant has no disturbance input (give "
                         "Dd, or a StateSpace with inputs beyond u[0])")

    N = max(_runs(reference, None), _runs(fault, q), _runs(noise, p),
            _runs(disturbance, None if nd == 1 else nd), int(getattr(sensor_fault, "N", 1)))
    sftc_mask = np.asarray(sftc)
    if sftc_mask.dtype != bool:  # a string is truthy: "off" must not switch it on
        if sftc_mask.dtype.kind not in "iu" or not np.isin(sftc_mask, (0, 1)).all():
            raise ValueError("sftc must be a bool or an array of bool (compensation on or "
                             f"off per run); found {_brief(sftc)}")
        sftc_mask = sftc_mask.astype(bool)
    if sftc_mask.ndim == 0:
        sftc_mask = sftc_mask.reshape(1)
    if sftc_mask.ndim != 1:
        raise ValueError(f"sftc must be a bool or a 1-D array of bool; found shape "
                         f"{sftc_mask.shape}")
    N = max(N, sftc_mask.shape[0])
    try:
        if sftc_mask.shape[0] != N:
            sftc_mask = np.broadcast_to(sftc_mask, (N,))
    except ValueError:
        raise ValueError(f"sftc must have one entry per run ({N}); found "
                         f"{sftc_mask.shape[0]}") from None
    fin = not deferred
    R = _batch("reference", reference, N, T, finite=fin)
    S = np.zeros((N, q, T)) if fault is None else _batch("fault", fault, N, T, inner=q,
                                                          finite=fin)
    if nd == 1:
        Dist = np.zeros((N, T)) if disturbance is None else \
            _batch("disturbance", disturbance, N, T, finite=fin)
    else:
        Dist = np.zeros((N, nd, T)) if disturbance is None else \
            _batch("disturbance", disturbance, N, T, inner=nd, finite=fin)
    # no noise: the numpy loop adds a zero row (the compiled one skips it), no (N, p, T)
    V = np.zeros((1, p, 1)) if noise is None else _batch("noise", noise, N, T, inner=p,
                                                         finite=fin)
    k_noise = (lambda k: 0) if noise is None else (lambda k: k)
    if (type(feedback) is not int and (isinstance(feedback, bool) or
                                       not isinstance(feedback, numbers.Integral))) \
            or not 0 <= feedback < p:
        raise ValueError(f"feedback must be a measurement index in [0, {p}); "
                         f"found {feedback!r}")

    ctrl = PID(dt=dt, n_runs=N, **_pid_settings(pid))

    n = plant.nstates
    if initial_state is None:
        X = np.zeros((N, n))
    else:
        try:
            X = np.empty((N, n))
            X[...] = np.asarray(initial_state, float)  # broadcasts as np.broadcast_to
        except (TypeError, ValueError):
            raise ValueError(f"initial_state must be an array of numbers of shape ({n},) or "
                             f"({N}, {n}); found {_found(initial_state)}") from None
        if not np.isfinite(X).all():
            raise ValueError("initial_state must be finite; found non-finite values")
    timed = isinstance(plant, NonlinearPlant)
    feed = timed or (isinstance(plant, LinearPlant) and plant.feedthrough)

    def d_at(k):
        return Dist[:, k] if nd == 1 else Dist[:, :, k]

    def output(X, k):
        if timed:
            return plant.output(X, d_at(k), timepts[k])
        return plant.output(X, d_at(k)) if feed else plant.output(X)

    if timed:
        y_a = plant.output(X, d_at(0), timepts[0], u=np.zeros(N))
        y_b = plant.output(X, d_at(0), timepts[0], u=np.ones(N))
        if not np.allclose(y_a, y_b, rtol=1e-12, atol=0):
            raise ValueError("the plant's output function depends on u[0], the PID's input "
                             "(an algebraic loop); found different outputs for u[0] = 0 and 1")

    hook_state = sensor_fault.start() if sensor_fault is not None else None

    def measure(X, k):
        nonlocal hook_state
        if sensor_fault is None:
            return output(X, k) + S[:, :, k] @ Fs.T + V[:, :, k_noise(k)]
        y, s, hook_state = sensor_fault.step(k, output(X, k) + V[:, :, k_noise(k)],
                                             hook_state)
        y = np.asarray(y, float)
        if y.shape != (N, p):
            raise ValueError(f"sensor_fault.step must return y of shape {(N, p)}; found "
                             f"{y.shape} at step {k}")
        s = np.asarray(s, float)
        if s.shape != (N, q):
            raise ValueError(f"sensor_fault.step must return s of shape {(N, q)} (the "
                             f"equivalent additive fault); found {s.shape} at step {k}")
        S[:, :, k] = s
        return y

    y_op = np.asarray(getattr(plant, "y_op", np.zeros(p)), float)
    u_op = float(getattr(plant, "u_op", 0.0))
    m_plant = int(getattr(plant, "ninputs", 1))
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend must be one of 'auto', 'numba', 'numpy'; found {backend!r}")
    fast = backend != "numpy" and sensor_fault is None and _fast_supported(plant, observer,
                                                                           ctrl)
    compiled = fast and _kernels.numba_available()
    # the compiled loop measures y_0 itself, and from it sets z_0 for observer_initial=
    # "exact" (the default); the numpy loop and the other initial states need it here
    z_exact = compiled and isinstance(observer_initial, str) and observer_initial == "exact"
    y_next = None if z_exact else measure(X, 0)
    if deferred and not compiled:
        _check_deferred(timepts, arrays=(R, None if fault is None else S,
                                         None if disturbance is None else Dist,
                                         None if noise is None else V))
    if observer is not None:
        Fo, nm, qo, m_obs, D_ext = _check_observer(observer, plant, X, p, m_plant)
        if threshold is None:
            raise ValueError(
                "threshold is required with an observer: the alarm level k of (56), in "
                "the units of y. Choose it above the peak fault-free residual of your loop "
                "(simulate with fault=None and your noise, then take a margin over "
                "max |signals.residual|) and below the smallest fault to compensate")
        if compiled:  # the compensator's checks (same messages); the kernel runs (56)
            thr = positive_scalar("threshold", threshold, allow_zero=True)
            check_choice("residual", residual, ("fault", "paper"))
            comp = None
        else:
            comp = SensorFaultCompensator(Fo, observer.plant_C, threshold=threshold,
                                          residual=residual)

        def obs_input(u, k):
            if m_obs == 1:
                return (u - u_op)[:, None]
            return np.hstack([(u - u_op)[:, None], np.reshape(d_at(k), (N, -1))[:, :m_obs - 1]])

        def obs_y(y, k):
            y_obs = y - y_op
            if D_ext is not None:
                y_obs = y_obs - np.reshape(d_at(k), (N, -1))[:, :m_obs - 1] @ D_ext.T
            return y_obs

        if z_exact:
            Z = None  # z_0 is set by the compiled loop (_run_compiled)
        else:
            y0 = obs_y(y_next, 0)
            if isinstance(observer_initial, str):
                if observer_initial == "exact":
                    xbar0 = np.zeros((N, nm + qo))
                    xbar0[:, :nm] = _model_state(plant, X, observer)
                elif observer_initial == "zero":
                    xbar0 = y0 @ np.asarray(getattr(observer, "H", np.zeros((nm + qo, p)))).T
                else:
                    raise ValueError("observer_initial must be 'exact', 'zero' or an array; "
                                     f"found {observer_initial!r}")
            else:
                want = nm + qo
                try:
                    xbar0 = np.array(np.broadcast_to(np.asarray(observer_initial, float),
                                                     (N, want)))
                except (TypeError, ValueError):
                    raise ValueError(
                        "observer_initial must be 'exact', 'zero' or the first estimate "
                        f"[x; s] of shape ({want},) or ({N}, {want}); found "
                        + _found(observer_initial)) from None
                if not np.isfinite(xbar0).all():
                    raise ValueError("observer_initial must be finite; found non-finite "
                                     "values")
            Z = observer.batch_start(N, xbar0, y0)
    else:
        nm, qo = 0, 0

    keep, rec = _check_record(record)
    shapes = dict(position=(N, T), measured=(N, p, T), compensated=(N, p, T),
                  feedback=(N, T), xhat=(N, nm, T), shat=(N, qo, T), residual=(N, p, T),
                  alarm=(N, T), control=(N, T), states=(N, n, T))
    if compiled:  # the kernel writes every entry of a recorded output, none of a dummy
        out = _dummies()
        for name in keep:
            out[name] = np.empty(shapes[name], bool if name == "alarm" else float)
    else:
        out = {}
        for name, shape in shapes.items():
            if name == "alarm":
                out[name] = np.zeros(shape, bool)
            elif name in ("xhat", "shat", "residual"):
                out[name] = np.full(shape, np.nan)  # NaN without an observer
            else:
                out[name] = np.empty(shape)
    if backend == "numba" and not fast:
        raise ValueError("backend='numba' needs a single-input LinearPlant with at most one "
                         "disturbance channel, a linear UnknownInputObserver, a PID with "
                         "anti_windup='clamp' and no sensor_fault hook")
    if compiled:
        Dist_k = Dist if nd == 1 else np.zeros((1, T))
        chk = _run_compiled(plant, observer, Fo, thr, residual, ctrl, R, S, Dist_k, V, X,
                            Z, sftc_mask, feedback, Fs, u_op, out, rec, noise is None,
                            timepts)
        _check_deferred(timepts, chk)
        return _signals(timepts, R, S, out, keep)
    if backend == "numba":
        _kernels.get("closed_loop_linear")  # raises the ImportError naming the extra
    for k in range(T):
        y = y_next
        out["states"][:, :, k] = X
        out["position"][:, k] = _position(plant, X)
        out["measured"][:, :, k] = y
        if observer is not None:
            y_obs = obs_y(y, k)
            xhat = observer.batch_correct(Z, y_obs)  # (19): xhat_k from y_k
            r = comp.residual(y_obs, xhat)  # (55) or the fault-sensitive form
            raw_alarm = comp.alarm(r)
            alarm = raw_alarm & sftc_mask
            yc = y - alarm[:, None] * (xhat[:, nm:] @ Fo.T)  # (56)
            out["xhat"][:, :, k] = xhat[:, :nm]
            out["shat"][:, :, k] = xhat[:, nm:]
            out["residual"][:, :, k] = r
            out["alarm"][:, k] = raw_alarm
        else:
            yc = y
        out["compensated"][:, :, k] = yc
        out["feedback"][:, k] = yc[:, feedback]
        u = ctrl.step(R[:, k], yc[:, feedback])
        out["control"][:, k] = u
        if observer is not None:
            # the observer's model works in deviations from the operating point u_op
            Z = observer.batch_advance(Z, xhat, y_obs, obs_input(u, k))
        X = plant.step(X, u, d_at(k), timepts[k]) if timed else plant.step(X, u, d_at(k))
        if k + 1 < T:
            y_next = measure(X, k + 1)
    return _signals(timepts, R, S, out, keep)


def _found(value):
    """What a bad array argument was, for an error message: its shape when it holds
    numbers, else the value itself (shortened)."""
    try:
        if np.asarray(value).dtype.kind in "biuf":
            return f"shape {np.shape(value)}"
    except (TypeError, ValueError):  # ragged nested sequences
        pass
    return _brief(value)


def _brief(value):
    """``repr(value)``, shortened to 60 characters for an error message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _runs(value, inner):
    """The run count a signal implies (1 when it has no run axis)."""
    if value is None:
        return 1
    try:
        nd = np.ndim(value)
    except ValueError:  # a ragged sequence: _batch refuses it, naming the argument
        return 1
    if nd == 3:
        return int(np.shape(value)[0])
    if nd == 2 and (inner is None or np.shape(value)[0] != inner):
        return int(np.shape(value)[0])
    return 1


def _step_range(t):
    """Smallest and largest step of ``t`` (NaN when a step is): two reductions instead of
    an elementwise comparison (the simulator's own cost is per sample; this check must
    not cost as much). Every step must be within 1e-6 dt of the first, and all of t is
    finite exactly when t[0] and every step are."""
    step = np.subtract(t[1:], t[:-1])
    return float(np.minimum.reduce(step)), float(np.maximum.reduce(step))


def _check_steps(t, lo, hi, finite):
    """The spacing check of ``timepts`` from its smallest and largest step ``lo``, ``hi``
    (``finite``: t[0] and every step are finite, hence all of t)."""
    dt = float(t[1] - t[0])
    if not (finite and math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError("timepts must be finite; found non-finite values")
    if dt <= 0 or hi - dt > 1e-6 * dt or dt - lo > 1e-6 * dt:
        raise ValueError("timepts must be uniformly spaced and increasing; found steps "
                         f"from {lo!r} to {hi!r}")


def _check_timing(timepts, plant, observer, pid, deferred=False):
    """Uniform ``timepts`` whose spacing equals every component's dt; returns (t, dt).

    ``deferred``: the pass over every step is left to the compiled loop, which reports
    the smallest and largest step (:func:`_check_deferred`); only the first step is
    checked here."""
    t = np.asarray(timepts, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"timepts must be a non-empty 1-D array; found shape {t.shape}")
    dt = None
    if t.size > 1:
        dt = float(t[1] - t[0])
        if deferred:
            lo = hi = dt
        else:
            lo, hi = _step_range(t)
        _check_steps(t, lo, hi, math.isfinite(t[0]))
    elif not math.isfinite(t[0]):
        raise ValueError("timepts must be finite; found non-finite values")
    source = "timepts"
    items = [("plant", getattr(plant, "dt", None)),
             ("observer", None if observer is None else getattr(observer, "dt", None))]
    if isinstance(pid, PID):
        items.append(("pid", pid.dt))
    elif isinstance(pid, dict) and "dt" in pid:
        items.append(("pid", pid["dt"]))
    for name, value in items:
        if value is None or value is True:
            continue
        value = float(value)
        if value == 0:
            raise ValueError(f"{name} is continuous-time (dt=0); simulate_closed_loop runs "
                             "discrete-time loops: discretise it first, e.g. "
                             "control.c2d(sys, Ts)")
        if dt is None:
            dt, source = value, name
        elif not abs(value - dt) <= 1e-6 * abs(dt):  # np.isclose(rtol=1e-6, atol=0)
            raise ValueError(f"{name} has dt={value!r}, but {source} has "
                             f"{'spacing ' if source == 'timepts' else 'dt='}{dt!r}: every "
                             "part of the loop must run at the same sampling time")
    return t, 1.0 if dt is None else dt


def _pid_settings(pid):
    if isinstance(pid, PID):
        return dict(Kp=pid.Kp, Ki=pid.Ki, Kd=pid.Kd, output_limits=pid.output_limits,
                    anti_windup=pid.anti_windup, Kaw=pid.Kaw, derivative=pid.derivative)
    if isinstance(pid, dict):
        settings = {k: v for k, v in pid.items() if k != "dt"}
        if "n_runs" in settings:
            raise TypeError("pid must not set n_runs (the simulator sets it); found n_runs")
        missing = [k for k in ("Kp", "Ki", "Kd") if k not in settings]
        if missing:
            raise ValueError(f"pid must give Kp, Ki and Kd; missing {', '.join(missing)}")
        return settings
    raise TypeError(f"pid must be a dict of gains or a sftc.PID; found {type(pid).__name__}")


def _model_state(plant, X, observer=None):
    # an estimator on a plant model of its own (the nonlinear-plant Kalman filters)
    # maps the plant's states into its coordinates itself
    f = getattr(observer, "model_state", None) or getattr(plant, "model_state", None)
    return X if f is None else f(X)


def _position(plant, X):
    f = getattr(plant, "position", None)
    return X[:, 0] if f is None else f(X)


def _check_observer(observer, plant, X, p, m_plant):
    """Sizes of the observer against the plant; returns (Fs, n_model, q, m, D_ext)."""
    Fo = np.asarray(observer.Fs, float)
    if Fo.shape[0] != p:
        raise ValueError(f"observer has {Fo.shape[0]} measurements (rows of observer.Fs); "
                         f"the plant has {p} outputs")
    nm, qo = np.shape(observer.plant_C)[1], Fo.shape[1]
    n_model = np.shape(_model_state(plant, X, observer))[1]
    if nm != n_model:
        raise ValueError(f"observer was designed for a model with {nm} states; the plant "
                         f"has {n_model} (model) states")
    m_obs = int(getattr(observer, "ninputs", 1))
    if m_obs not in (1, m_plant):
        raise ValueError(f"observer has {m_obs} known inputs; expected 1 (u[0], the PID's) "
                         f"or {m_plant} (all the plant's inputs)")
    D = getattr(getattr(observer, "descriptor", None), "D", None)
    D_ext = None
    if D is not None and np.asarray(D).any():
        D = np.asarray(D, float)
        if np.any(D[:, 0] != 0):
            raise ValueError("observer's model has a feedthrough D from u[0], the PID's "
                             "input (an algebraic loop through the controller)")
        D_ext = D[:, 1:]
    return Fo, nm, qo, m_obs, D_ext


RECORDABLE = ("position", "measured", "compensated", "feedback", "xhat", "shat", "residual",
              "alarm", "control", "states")
_RUN_BY_TIME = ("position", "feedback", "alarm", "control")  # (N, T); the others (N, ., T)


_RECORDS = {}


def _check_record(record):
    """The recorded signals: their names (a frozenset) and, for the compiled loop, one
    flag per name of ``RECORDABLE`` (a tuple and its array). Cached per ``record``: the
    check runs once per distinct value, not once per call."""
    try:
        return _RECORDS[record]
    except (KeyError, TypeError):  # TypeError: a list, not hashable
        pass
    names = RECORDABLE if record is None else (record,) if isinstance(record, str) \
        else tuple(record)
    bad = [r for r in names if r not in RECORDABLE]
    if bad:
        raise ValueError(f"record must name signals among {', '.join(RECORDABLE)}; "
                         f"found {', '.join(map(repr, bad))}")
    keep = frozenset(names)
    flags = tuple(name in keep for name in RECORDABLE)
    arr = np.array(flags)
    arr.setflags(write=False)  # shared by every call with this record
    out = keep, (flags, arr)
    if isinstance(record, (tuple, str, type(None))) and len(_RECORDS) < 64:
        _RECORDS[record] = out
    return out


def _signals(timepts, R, S, out, keep):
    return ClosedLoopSignals(timepts=timepts, reference=R, fault=S,
                             **{k: (v if k in keep else None) for k, v in out.items()})


_DUMMIES = {}


def _dummies():
    """Every output of the compiled loop as a dummy (a new dict of shared 1 x ... x 1
    arrays): the recorded ones are then replaced; the others are never written (the
    recorded outputs are constants of the compiled kernel)."""
    if not _DUMMIES:
        shared = {(nd, b): np.empty((1,) * nd, bool if b else float)
                  for nd in (2, 3) for b in (False, True)}
        _DUMMIES.update({name: shared[(2 if name in _RUN_BY_TIME else 3, name == "alarm")]
                         for name in RECORDABLE})
    return dict(_DUMMIES)


def _lead(arr):
    """Drop a broadcast (zero-stride) run axis to length 1, without copying the rest."""
    if arr.shape[0] > 1 and arr.strides[0] == 0:
        arr = arr[:1]
    return np.ascontiguousarray(arr)


def _fast_supported(plant, observer, ctrl):
    return (type(plant) is LinearPlant and plant.ninputs == 1 and plant.ndisturbances <= 1
            and type(observer) is _uio_class() and observer.ninputs == 1
            and not np.asarray(observer.descriptor.D).any()
            and ctrl.derivative == "error"
            and (ctrl.output_limits is None or ctrl.anti_windup == "clamp"))


_UIO = []


def _uio_class():
    if not _UIO:  # imported once, not on every call (sftc.observer imports this module)
        from .observer import UnknownInputObserver

        _UIO.append(UnknownInputObserver)
    return _UIO[0]


def _run_compiled(plant, observer, Fo, thr, residual, ctrl, R, S, Dist, V, X, Z, mask,
                  feedback, Fs, u_op, out, rec, no_noise, t):
    """Run the compiled loop; returns its input checks (``chk`` of the kernel).

    ``rec``: the recorded outputs' flags (tuple, array) of :func:`_check_record`; ``Z``:
    the observer's initial states, or None for the kernel's own ``z_0`` of
    ``observer_initial="exact"``."""
    rec, rec_flags = rec
    _kernels.get("closed_loop_linear")  # raises the ImportError naming the extra
    # threads pay off only with several runs per thread
    kernel = _kernels.specialized(
        "closed_loop_linear", parallel=len(X) >= 8, n=plant.nstates, p=plant.noutputs,
        q=Fs.shape[1], nb=observer.nstates, qo=observer.nfaults, rec=rec)
    nb, nm = observer.nstates, observer.nplant
    # the residual's prediction matrix on [xhat; shat]: C_bar = [C, Fs] for (55), [C, 0]
    # for the fault residual (SensorFaultCompensator.residual)
    Cres = np.zeros((Fo.shape[0], nb))
    Cres[:, :nm] = observer.plant_C
    if residual == "paper":
        Cres[:, nm:] = Fo
    lo, hi = ctrl.output_limits if ctrl.output_limits is not None else (0.0, 0.0)
    c = np.ascontiguousarray
    W = plant._W if plant.ndisturbances else np.zeros((plant.nstates, 1))
    chk = np.empty((len(X), 7))
    kernel(c(plant.A), c(plant.B), c(plant.C), c(W), c(Fs), c(observer.SA),
           c(observer.L1), c(observer.descriptor.C), c(observer.H), c(observer.L),
           c(observer.SB), c(Fo), c(Cres),
           thr, ctrl.Kp, ctrl.Ki, ctrl.Kd, ctrl.dt,
           ctrl.output_limits is not None, float(lo), float(hi),
           _lead(R), _lead(S), _lead(Dist),
           V if no_noise else _lead(V),
           c(X), np.empty((1, 1)) if Z is None else c(Z), Z is None, c(mask), int(feedback),
           float(u_op), int(plant.position_index), rec_flags,
           out["position"], out["measured"], out["compensated"], out["feedback"],
           out["xhat"], out["shat"], out["residual"], out["alarm"], out["control"],
           out["states"], t, chk)
    return chk
