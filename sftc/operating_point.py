"""Operating points: a nonlinear plant linearised about a point, in deviations.

A design works on a linear model in deviations from an operating point
``(x_op, u_op, y_op)``: ``dx = x - x_op``, ``du = u - u_op``, ``dy = y - y_op``. The
observers of :func:`sftc.design_uio` and :func:`sftc.design_uio_bank` given
``operating_point=op`` take and return **absolute** signals (measurements, inputs, state
estimates) and convert at their boundary; the fault estimate and the residual are the
same in both coordinates (an additive sensor fault is a difference of measurements).

:func:`linearize` makes the pair from a python-control plant, through
:func:`control.linearize` (and :func:`control.c2d` for a continuous-time plant).
"""

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ._validate import as_vector

__all__ = ["OperatingPoint", "linearize"]


@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """The point ``(x, u, y)`` a linear model is a deviation model about.

    Parameters
    ----------
    x, u, y : array_like
        The state (n,), the input (m,) and the output (p,) at the point; finite.

    Examples
    --------
    >>> op = OperatingPoint(x=[1.0, 0.0], u=[0.5], y=[1.0, 1.0])
    >>> op.x, op.u, op.y
    (array([1., 0.]), array([0.5]), array([1., 1.]))
    """

    x: np.ndarray
    u: np.ndarray
    y: np.ndarray

    def __post_init__(self):
        for name in ("x", "u", "y"):
            arr = np.array(as_vector(f"operating_point.{name}", getattr(self, name)))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def check(self, nstates, ninputs, noutputs, what="the model"):
        """The point itself, after checking its sizes against ``what``'s."""
        for name, want in (("x", nstates), ("u", ninputs), ("y", noutputs)):
            found = getattr(self, name).shape[0]
            if found != want:
                raise ValueError(f"operating_point.{name} must have length {want} (as "
                                 f"{what}); found length {found}")
        return self

    def __repr__(self):
        return (f"OperatingPoint(x={self.x.tolist()}, u={self.u.tolist()}, "
                f"y={self.y.tolist()})")


def as_operating_point(op, nstates, ninputs, noutputs, what="the model"):
    """``op`` checked as an :class:`OperatingPoint` of these sizes (None stays None)."""
    if op is None:
        return None
    if not isinstance(op, OperatingPoint):
        raise TypeError("operating_point must be an sftc.OperatingPoint (from "
                        f"sftc.linearize); found {type(op).__name__}")
    return op.check(nstates, ninputs, noutputs, what)


def linearize(plant, x_op, u_op, *, dt=None):
    """Linearise a plant about an operating point: ``(sys, op)`` in deviations.

    Parameters
    ----------
    plant : control.NonlinearIOSystem or control.StateSpace
        Continuous- or discrete-time plant with states x, inputs u, outputs y.
    x_op, u_op : array_like
        The operating point's state and input (finite).
    dt : float, optional
        Sampling time of the discrete model of a continuous-time plant (zero-order hold,
        :func:`control.c2d`); required then. For a discrete-time plant it must be None
        or the plant's own ``dt``.

    Returns
    -------
    sys : control.StateSpace
        The discrete-time linear model in deviations ``dx, du, dy`` (python-control's
        :func:`control.linearize`; then ``c2d`` for a continuous plant), with the
        plant's signal names.
    op : OperatingPoint
        ``x_op``, ``u_op`` and ``y_op`` = the plant's output there.

    Warns
    -----
    UserWarning
        When ``(x_op, u_op)`` is not an equilibrium (``f(x, u) != 0``, or ``!= x`` in
        discrete time, beyond 1e-6 of the state's scale): a deviation model about a
        point the plant leaves has a drift that no term of the linear model carries.

    Examples
    --------
    A tank whose outflow goes with the square root of its level, at a level of 1:

    >>> import control as ct, numpy as np
    >>> tank = ct.nlsys(lambda t, x, u, p: [u[0] - np.sqrt(x[0])],
    ...                 lambda t, x, u, p: [x[0]], states=1, inputs=1, outputs=1)
    >>> sys, op = linearize(tank, [1.0], [1.0], dt=0.1)
    >>> round(float(sys.A[0, 0]), 6), sys.dt, op.y
    (0.951229, 0.1, array([1.]))
    """
    import control as ct

    if not isinstance(plant, (ct.NonlinearIOSystem, ct.StateSpace)):
        raise TypeError("plant must be a control.NonlinearIOSystem or StateSpace; found "
                        f"{type(plant).__name__}")
    n, m = plant.nstates, plant.ninputs
    x_op = as_vector("x_op", x_op, n)
    u_op = as_vector("u_op", u_op, m)
    continuous = plant.isctime(strict=True)
    if continuous:
        if dt is None:
            raise ValueError("plant is continuous-time: give dt, the sampling time of the "
                             "discrete model (zero-order hold); found dt=None")
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) \
                or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive sampling time; found {dt!r}")
    elif dt is not None and plant.dt is not True and not math.isclose(
            float(dt), float(plant.dt), rel_tol=1e-9):
        raise ValueError(f"plant is discrete-time with dt={plant.dt!r}; dt must be None or "
                         f"the same; found dt={dt!r}")
    f = np.asarray(plant.dynamics(0.0, x_op, u_op), float).reshape(-1)
    drift = f if continuous else f - x_op
    scale = max(1.0, float(np.abs(x_op).max(initial=0.0)))
    if np.abs(drift).max(initial=0.0) > 1e-6 * scale:
        warnings.warn(f"(x_op, u_op) is not an equilibrium of the plant: "
                      f"{'dx/dt' if continuous else 'x+ - x'} = {drift.tolist()} there; the "
                      "deviation model misses that drift", UserWarning, stacklevel=2)
    y_op = np.asarray(plant.output(0.0, x_op, u_op), float).reshape(-1)
    lin = ct.linearize(plant, x_op, u_op)
    sys = ct.c2d(lin, float(dt)) if continuous else lin
    sys = ct.ss(sys.A, sys.B, sys.C, sys.D, dt=sys.dt if continuous else plant.dt,
                states=list(plant.state_labels), inputs=list(plant.input_labels),
                outputs=list(plant.output_labels), name=f"{plant.name}_lin")
    return sys, OperatingPoint(x_op, u_op, y_op)
