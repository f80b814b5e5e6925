"""The compiled path of :func:`sftc.simulate_closed_loop` (internal).

Which loops the compiled kernel (``closed_loop_linear`` of :mod:`sftc._kernels`, the
``fast`` extra) covers, the checks it reports back, and the call that runs it.
"""

import math

import numpy as np

from . import _kernels
from ._loop import check_steps, step_range
from ._memo import IdentityCache
from .plants.base import LinearPlant

__all__ = ["BOOLEAN", "RECORDABLE", "check_deferred", "check_record", "dummies", "fast_supported",
           "uio_class", "Compiled", "OutputPlan"]


_DEFERRED = ("reference", "fault", "disturbance", "noise")


def check_deferred(t, arrays):
    """The checks :func:`_check_timing` and ``sftc.simulate._batch`` left to the compiled loop,
    with their messages and in their order, made on ``t`` and ``arrays`` (the four inputs,
    or None where absent): when the loop did not run compiled, or when the compiled
    kernel flagged one of them (the kernel only flags; see ``sftc._kernels``)."""
    if t.size > 1:
        check_steps(t, *step_range(t), math.isfinite(t[0]))
    for name, a in zip(_DEFERRED, arrays):
        if a is not None and not np.isfinite(a).all():
            raise ValueError(f"{name} must be finite; found non-finite values")


RECORDABLE = ("position", "measured", "compensated", "feedback", "xhat", "shat", "residual",
              "alarm", "control", "states", "compensating")
BOOLEAN = ("alarm", "compensating")
# (N, T) for one loop; the others, and feedback and control of several loops, (N, ., T)
_RUN_BY_TIME = ("position", "feedback", "alarm", "control", "compensating")


_RECORDS = {}


def check_record(record):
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


_DUMMIES = {}


def dummies():
    """Every output of the compiled loop as a dummy (a new dict of shared 1 x ... x 1
    arrays): the recorded ones are then replaced; the others are never written (the
    recorded outputs are constants of the compiled kernel)."""
    if not _DUMMIES:
        shared = {(nd, b): np.empty((1,) * nd, bool if b else float)
                  for nd in (2, 3) for b in (False, True)}
        _DUMMIES.update({name: shared[(2 if name in _RUN_BY_TIME else 3, name in BOOLEAN)]
                         for name in RECORDABLE})
    return dict(_DUMMIES)


class OutputPlan:
    """The outputs of a prepared compiled loop, from the outputs one call made: per
    recorded signal its shape between the run and time axes and its dtype, the others'
    dummies; :meth:`make` allocates a call's outputs, :meth:`signals` returns them with
    None for the signals not recorded (the per-call set-up without rebuilding either)."""

    def __init__(self, out, keep):
        self.alloc = tuple((name, out[name].shape[1:-1], out[name].dtype) for name in keep)
        self.dummy = {name: a for name, a in out.items() if name not in keep}
        self.absent = dict.fromkeys(self.dummy)

    def make(self, N, T):
        out = dict(self.dummy)
        for name, inner, dtype in self.alloc:
            out[name] = np.empty((N, *inner, T), dtype)
        return out

    def signals(self, out):
        """The keyword arguments of ``ClosedLoopSignals`` that ``out`` gives."""
        kept = {name: out[name] for name, _, _ in self.alloc}
        return {**self.absent, **kept}


def _lead(arr):
    """Drop a broadcast (zero-stride) run axis to length 1, without copying the rest."""
    if arr.shape[0] > 1 and arr.strides[0] == 0:
        arr = arr[:1]
    return np.ascontiguousarray(arr)


def fast_supported(plant, observer, ctrl):
    """Whether the compiled kernel covers this loop: a LinearPlant with at most one
    disturbance channel, a linear UnknownInputObserver (no operating point, no
    feedthrough) on the controlled inputs, one PID or a list of PIDs with the error's
    derivative and clamping anti-windup."""
    pids = getattr(ctrl, "pids", None)  # None: a python-control controller
    if pids is None or type(plant) is not LinearPlant or plant.ndisturbances > 1 \
            or type(observer) is not uio_class():
        return False
    for c in pids:
        if c.derivative != "error" or (c.output_limits is not None
                                       and c.anti_windup != "clamp"):
            return False
    nc, m = len(plant.controls), plant.ninputs
    # the observer reads the controlled inputs (in the controller's order), or all the
    # plant's inputs when those are all controlled (the kernel permutes its columns)
    return ((observer.ninputs == nc or observer.ninputs == m == nc)
            and observer.operating_point is None
            and not observer.descriptor.D.any())


_UIO = []


def uio_class():
    if not _UIO:  # imported once on first use, not on every call
        from .observer import UnknownInputObserver

        _UIO.append(UnknownInputObserver)
    return _UIO[0]


_MODELS = IdentityCache()


def _model(plant, observer, Fo, residual, nl):
    """The kernel's model matrices (contiguous) and row selectors, made once per plant,
    observer, ``Fo``, residual and loop count (both objects are immutable after
    construction; the entry keeps them, so their ids are not reused while it lives)."""
    key = (id(plant), id(observer), id(Fo), residual, nl)
    model = _MODELS.get(key, plant, observer, Fo)
    if model is not None:
        return model
    nb, nm = observer.nstates, observer.nplant
    # the residual's prediction matrix on [xhat; shat]: C_bar = [C, Fs] for (55), [C, 0]
    # for the fault residual (SensorFaultCompensator.residual)
    Cres = np.zeros((Fo.shape[0], nb))
    Cres[:, :nm] = observer.plant_C
    if residual == "paper":
        Cres[:, nm:] = Fo
    # an observer on all the plant's inputs (all controlled): its columns in loop order
    SB = observer.SB if observer.ninputs == nl else observer.SB[:, list(plant.controls)]
    W = plant._W if plant.ndisturbances else np.zeros((plant.nstates, 1))
    c = np.ascontiguousarray
    first = (c(plant.A), c(plant._Bu), c(plant.C), c(W))
    second = (c(observer.SA), c(observer.L1), c(observer.descriptor.C), c(observer.H),
              c(observer.L), c(SB), c(Fo), c(Cres))
    model = first, second, _kernels.selectors(plant.C, Cres, Fo)
    _MODELS.put(key, (plant, observer, Fo), model)
    return model


class Compiled:
    """The compiled loop of one configuration: its kernel (per serial/parallel), model
    matrices, loop settings and recorded outputs, made once and run per call.

    ``pids``: the batched PIDs' :class:`sftc.PID` objects (their settings and ``dt``);
    ``rec``: the recorded outputs' flags (tuple, array) of :func:`check_record`;
    ``noise``: whether a noise signal is given (a constant of the kernel)."""

    def __init__(self, plant, observer, Fo, residual, pids, law, Fs, u_op, hold, rec, noise):
        _kernels.get("closed_loop_linear")  # raises the ImportError naming the extra
        rec, self.rec_flags = rec
        nl = len(pids)
        self.first, self.second, sel = _model(plant, observer, Fo, residual, nl)
        u_op = (u_op,) if type(u_op) is float else u_op  # a float for one loop
        # loop 0's feedback index, limits flag and (a zero) operating point as constants
        zero = {"uop0": float(u_op[0])} if u_op[0] == 0.0 else {}
        self.dims = dict(n=plant.nstates, p=plant.noutputs, q=Fs.shape[1],
                         nb=observer.nstates, qo=observer.nfaults, nl=nl, held=hold > 0,
                         rec=rec, sel=sel, noise=noise, fb0=law.feedback[0],
                         lim0=pids[0].output_limits is not None, **zero)
        self.loops = np.array([[c.Kp, c.Ki, c.Kd, c.output_limits is not None,
                                *(c.output_limits or (0.0, 0.0)), law.feedback[i], u_op[i]]
                               for i, c in enumerate(pids)])
        self.dt, self.Fs = pids[0].dt, np.ascontiguousarray(Fs)
        self.hold, self.pidx = int(hold), int(plant.position_index)
        self.kernels = {}
        # the arguments that are the same at every call, as one tuple each side of the
        # signals (one tuple concatenation per call instead of a 40-item argument list)
        self.model_args = (*self.first, self.Fs, *self.second)
        self.loop_args = (self.loops, self.dt)
        self.flag_args = (self.hold, self.pidx, self.rec_flags)
        self.no_z0 = np.empty((1, 1))  # never read (z_exact) nor written by the kernel

    def run(self, thr, R, S, Dist, V, X, Z, mask, out, t):
        """Run the loop; returns the number of input checks the kernel flagged (then
        :func:`check_deferred` makes them again, for their messages). ``Z``: the
        observer's initial states, or None for the kernel's own ``z_0`` of
        ``observer_initial="exact"``."""
        N, T = len(X), t.shape[0]
        parallel = N >= 8  # threads pay off only with several runs per thread
        kernel = self.kernels.get(parallel)
        if kernel is None:
            kernel = self.kernels[parallel] = _kernels.specialized(
                "closed_loop_linear", parallel=parallel, **self.dims)
        c = np.ascontiguousarray
        R = _lead(R)
        if R.ndim == 2:  # one loop: (N, T) as (N, 1, T)
            R = R.reshape(R.shape[0], 1, T)
        fbk, u = out["feedback"], out["control"]
        if fbk.ndim == 2:  # one loop: (N, T) as (N, 1, T)
            fbk = fbk[:, None, :]
        if u.ndim == 2:
            u = u[:, None, :]
        z_exact = Z is None
        return kernel(*self.model_args, thr, *self.loop_args,
                      R, _lead(S), _lead(Dist), _lead(V) if self.dims["noise"] else V,
                      c(X), self.no_z0 if z_exact else c(Z), z_exact, c(mask),
                      *self.flag_args,
                      out["position"], out["measured"], out["compensated"], fbk,
                      out["xhat"], out["shat"], out["residual"], out["alarm"], u,
                      out["states"], out["compensating"], t, np.empty((N, 5)))
