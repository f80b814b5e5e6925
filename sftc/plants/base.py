"""The batched plant of the closed loop: its protocol and python-control wrappers.

:func:`sftc.simulate_closed_loop` steps every plant through one interface,
:class:`BatchPlant` (arrays with a leading run axis N). :func:`as_plant` wraps

- a discrete-time ``control.StateSpace`` in :class:`LinearPlant`: the controller drives
  its input ``u[0]``, or the inputs of ``controlled(inputs)``; its other inputs and the
  columns of an optional disturbance matrix ``Dd`` are the exogenous signals
  ``disturbance``; a feedthrough D is allowed from those, not from the controlled
  inputs (that would be an algebraic loop through the controller);
- a discrete-time ``control.NonlinearIOSystem`` in :class:`NonlinearPlant`: same input
  convention, its update function evaluated on all runs at once when it accepts 2-D
  arrays (checked against a per-run loop on the first step);

and passes through any object implementing :class:`BatchPlant` (the physical actuator
:class:`sftc.plants.mmp.MMPPlant` does).
"""

import numbers
import copy
from typing import Protocol, runtime_checkable

import numpy as np

from .._validate import as_matrix

__all__ = ["BatchPlant", "LinearPlant", "NonlinearPlant", "as_plant"]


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

    The controller drives the input ``u[0]`` (or the inputs of :meth:`controlled`); the
    other inputs of ``sys`` and the columns of ``Dd`` together are the disturbance ``d``
    of ``step`` (``ndisturbances = ninputs - 1 + Dd.shape[1]``, in that order).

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
        self._set_position(position)
        self.y_op = np.zeros(p)
        self._split((0,))

    def _split(self, controls):
        """Inputs ``controls`` driven by the controller, the others (then Dd) exogenous."""
        m, p = self.ninputs, self.noutputs
        self.controls = controls
        self.exogenous = exo = tuple(i for i in range(m) if i not in controls)
        self.ndisturbances = len(exo) + self.Dd.shape[1]
        self._Bu = self.B[:, list(controls)]                      # n x len(controls)
        self._W = np.hstack([self.B[:, list(exo)], self.Dd])      # n x ndisturbances
        self._Dy = np.hstack([self.D[:, list(exo)], np.zeros((p, self.Dd.shape[1]))])
        self.feedthrough = bool(np.any(self._Dy != 0))
        self.u_op = 0.0 if len(controls) == 1 else np.zeros(len(controls))
        self.u_op_exogenous = np.zeros(len(exo))

    def controlled(self, inputs):
        """This plant with the inputs ``inputs`` driven by the controller (in that
        order: the columns of ``u`` in :meth:`step`) and the others exogenous.

        The exogenous signal ``d`` of :meth:`step` is then the remaining inputs in
        input order, then the columns of ``Dd``. Returns ``self`` for ``inputs = (0,)``
        (the default), else a new plant sharing the matrices.

        Raises
        ------
        ValueError
            If an input in ``inputs`` has a feedthrough D (an algebraic loop through
            the controller).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> plant = LinearPlant(ct.ss([[0.5]], [[1.0, 2.0]], [[1.0]], 0, dt=1.0))
        >>> two = plant.controlled((1, 0))
        >>> two.ndisturbances, two.step(np.zeros((1, 1)), np.array([[1.0, 0.0]]), None)
        (0, array([[2.]]))
        """
        inputs = tuple(int(i) for i in inputs)
        if inputs == self.controls:
            return self
        bad = [i for i in inputs if np.any(self.D[:, i] != 0)]
        if bad:
            raise ValueError(
                "the plant must have D = 0 from its controlled inputs (no algebraic loop "
                f"through the controller); found D[:, {bad[0]}] nonzero")
        view = copy.copy(self)
        view._split(inputs)
        return view

    def _d(self, d, N):
        nd = self.ndisturbances
        if d is None or nd == 0:
            return None
        d = np.asarray(d, float)
        return d.reshape(N, 1) if d.ndim == 1 else d.reshape(N, nd)

    def step(self, x, u, d):
        """Next states of a batch: ``x @ A.T + u B_u.T + d W.T`` (``B_u``: the columns
        of B of the controlled inputs, ``B[:, 0]`` by default; ``W``: the other columns,
        then ``Dd``).

        ``x``: (N, n); ``u``: (N,) for one controlled input, or (N, len(controls));
        ``d``: (N,) or (N, ndisturbances) (ignored when the plant has no disturbance
        input).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> plant = LinearPlant(ct.ss([[0.5, 0.0], [0.0, 1.0]], [[1.0], [0.0]],
        ...                           [[2.0, 0.0]], 0, dt=1.0), position=1)
        >>> plant.step(np.ones((1, 2)), np.array([1.0]), np.zeros(1))
        array([[1.5, 1. ]])
        """
        out = x @ self.A.T + (u[:, None] * self._Bu[:, 0] if u.ndim == 1 else u @ self._Bu.T)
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

    The controller drives the input ``u[0]`` (or the inputs of :meth:`controlled`);
    the other inputs are the disturbance ``d`` of ``step``. The output function must not depend on ``u[0]`` (checked by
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
    operating_point : OperatingPoint, optional
        For an observer designed on the deviation model without one (``design_uio``
        without ``operating_point``): the simulator then feeds it ``y - y_op`` and
        ``u[0] - u_op[0]`` and starts it from ``x - x_op``. An observer that carries the
        operating point itself takes the absolute signals, and this is not needed.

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

    def __init__(self, sys, position=0, vectorized=None, params=None, operating_point=None):
        import control as ct

        from ..operating_point import as_operating_point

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
        self.params = dict(sys.params if params is None else params)
        if vectorized not in (None, True, False):
            raise ValueError(f"vectorized must be None, True or False; found {vectorized!r}")
        self._vec = {"update": vectorized, "output": vectorized}
        self._set_position(position)
        self.operating_point = op = as_operating_point(
            operating_point, self.nstates, self.ninputs, self.noutputs, "sys")
        self.y_op = np.zeros(self.noutputs) if op is None else op.y
        self._split((0,))

    def _split(self, controls):
        """Inputs ``controls`` driven by the controller, the others exogenous."""
        op = self.operating_point
        self.controls = controls
        self.exogenous = exo = tuple(i for i in range(self.ninputs) if i not in controls)
        self.ndisturbances = len(exo)
        u_op = np.zeros(self.ninputs) if op is None else np.asarray(op.u, float)
        self.u_op = float(u_op[controls[0]]) if len(controls) == 1 else u_op[list(controls)]
        self.u_op_exogenous = u_op[list(exo)]

    def controlled(self, inputs):
        """This plant with the inputs ``inputs`` driven by the controller (in that
        order: the columns of ``u`` in :meth:`step`) and the others, in input order,
        the exogenous ``d``. Returns ``self`` for ``inputs = (0,)`` (the default), else
        a new plant on the same system.

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> sys = ct.nlsys(lambda t, x, u, p: x + u[0] - u[1], None, states=1, inputs=2,
        ...                outputs=1, dt=1.0)
        >>> NonlinearPlant(sys).controlled((1,)).step(np.zeros((1, 1)), np.array([2.0]),
        ...                                           np.array([5.0]))
        array([[3.]])
        """
        inputs = tuple(int(i) for i in inputs)
        if inputs == self.controls:
            return self
        view = copy.copy(self)
        view._split(inputs)
        return view

    def model_state(self, x):
        """States in the observer's model coordinates: ``x - x_op`` (``x`` without an
        operating point).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> from sftc.operating_point import OperatingPoint
        >>> sys = ct.nlsys(lambda t, x, u, p: x, lambda t, x, u, p: x, states=1,
        ...                inputs=1, outputs=1, dt=0.1)
        >>> op = OperatingPoint(x=[2.0], u=[0.0], y=[2.0])
        >>> NonlinearPlant(sys, operating_point=op).model_state(np.array([[2.5]]))
        array([[0.5]])
        """
        op = self.operating_point
        return x if op is None else x - op.x

    def _inputs(self, u, d, N):
        U = np.empty((self.ninputs, N))
        u = np.asarray(u, float)
        if u.ndim <= 1:
            U[self.controls[0]] = u
        else:
            U[list(self.controls)] = u.T
        nd = self.ndisturbances
        if nd:
            U[list(self.exogenous)] = np.zeros((nd, N)) if d is None else \
                np.asarray(d, float).reshape(N, nd).T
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
        return batch_call(self._vec, role, fcn, width, t, x, U, self.params)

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
        """Measurements (N, p) at time ``t`` (the controlled inputs taken as 0 unless
        given).

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> sys = ct.nlsys(lambda t, x, u, p: x, lambda t, x, u, p: x ** 2, states=1,
        ...                inputs=1, outputs=1, dt=1.0)
        >>> NonlinearPlant(sys).output(np.array([[3.0]]))
        array([[9.]])
        """
        N = x.shape[0]
        U = self._inputs(np.zeros((N, len(self.controls))) if u is None else u, d, N)
        if self.sys.outfcn is None:
            return np.array(x, float)
        return self._call("output", self.sys.outfcn, self.noutputs, t, x, U)


def batch_call(vec, role, fcn, width, t, x, U, params):
    """``fcn(t, x, u, params)`` of a python-control system for N runs, shape (N, width).

    ``vec[role]``: True calls ``fcn`` once on states (n, N) and inputs (m, N); False once
    per run; None (not known yet) tries the batched call and keeps it (sets
    ``vec[role]``) where it gives the per-run results to 1e-12 relative.
    """
    N = x.shape[0]
    v = vec[role]
    loop = None
    if v is not True:
        loop = np.empty((N, width))
        for i in range(N):
            loop[i] = np.reshape(fcn(t, x[i], U[:, i], params), width)
        if v is False or N == 1:
            return loop
    try:
        with np.errstate(all="ignore"):
            out = np.asarray(fcn(t, x.T, U, params), float)
        batch = np.reshape(out, (width, N)).T if out.size == width * N else None
    except Exception:
        if v:
            raise
        batch = None
    if v is None:
        ok = batch is not None and np.allclose(batch, loop, rtol=1e-12, atol=0)
        vec[role] = bool(ok)
        return batch if ok else loop
    if batch is None:
        raise ValueError(f"vectorized=True: {fcn.__name__} returned shape {out.shape} "
                         f"for {N} runs; expected ({width}, {N})")
    return batch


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
    <sftc.plants.base.LinearPlant object at ...>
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
