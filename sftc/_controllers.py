"""The controller of the closed loop (internal): one PID, several, or any I/O system.

:func:`sftc.simulate_closed_loop` and :func:`sftc.ftc_interconnect` take as ``pid``

- one PID (gains or a :class:`sftc.PID`): it drives plant input ``control_inputs[0]``
  (default ``u[0]``) from the compensated measurement ``yc[feedback]``;
- a list of PIDs: loop ``i`` drives plant input ``control_inputs[i]`` (default
  ``u[i]``) from ``yc[feedback[i]]`` (default ``feedback[i] = i``) and reference row i;
- a discrete ``control.StateSpace`` or ``control.NonlinearIOSystem``: its inputs are
  the references, then the compensated measurements ``yc[feedback[j]]`` (default every
  measurement); its outputs are the plant inputs ``control_inputs`` (default
  ``u[0], ..., u[noutputs - 1]``), in that order. It starts at the zero state.

:func:`controller_law` checks the arguments once; :func:`start` returns the batched
controller of a simulation (N runs in lock-step).
"""

import numbers

import numpy as np

from ._loop import pid_settings
from ._validate import brief, describe
from .pid import PID
from .plants.base import batch_call

__all__ = ["Law", "controller_law", "start", "batch_reference", "reference_runs"]


class Law:
    """The checked controller of a loop.

    Attributes
    ----------
    kind : {"pid", "pids", "system"}
        One PID (the one-loop shapes of the signals), a list of PIDs, an I/O system.
    several : bool
        Whether the signals have a loop axis (``kind != "pid"``).
    settings : list of dict
        Keyword arguments of :class:`sftc.PID` per loop (``"pid"``, ``"pids"``).
    system : control.NonlinearIOSystem or None
    feedback : tuple of int
        Measurements fed back (per loop for PIDs; the controller's inputs after the
        references for a system).
    controls : tuple of int
        Plant inputs driven, in the controller's output order.
    nref : int
        Number of references (rows of ``reference``).
    """

    def __init__(self, kind, settings, system, feedback, controls, nref):
        self.kind, self.settings, self.system = kind, settings, system
        self.feedback, self.controls, self.nref = feedback, controls, nref
        self.several = kind != "pid"

    def labels(self):
        """The names of the references and the controlled inputs (python-control's
        convention: ``y_r`` for one loop, ``y_r[i]`` for several)."""
        refs = ["y_r"] if not self.several else [f"y_r[{i}]" for i in range(self.nref)]
        return refs, [f"u[{i}]" for i in self.controls]


def _is_system(pid):
    import control as ct

    return isinstance(pid, ct.NonlinearIOSystem)  # StateSpace and interconnections too


def _index(name, value, size, what):
    if (type(value) is not int and (isinstance(value, bool) or
                                    not isinstance(value, numbers.Integral))) \
            or not 0 <= value < size:
        raise ValueError(f"{name} must be {what} index in [0, {size}); found {value!r}")
    return int(value)


def _indices(name, value, size, what, count, count_what, unique=False):
    """``value`` as a tuple of ``count`` indices in [0, size) (any number for None;
    distinct if ``unique``)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") \
            or np.ndim(value) != 1:
        many = f"{count} " if count is not None else ""
        raise ValueError(f"{name} must be a list of {many}{what.split(' ', 1)[1]} "
                         f"indices; found {brief(value)}")
    out = tuple(_index(f"{name}[{i}]", v, size, what) for i, v in enumerate(value))
    if count is not None and len(out) != count:
        raise ValueError(f"{name} must have one entry per {count_what} ({count}); found "
                         f"{len(out)}")
    if unique:
        seen = set()
        for i in out:
            if i in seen:
                raise ValueError(f"{name} must name each plant input once; found u[{i}] "
                                 "twice")
            seen.add(i)
    return out


def controller_law(pid, feedback, control_inputs, m, p):
    """Check the controller ``pid`` with ``feedback`` and ``control_inputs`` against a
    plant of ``m`` inputs and ``p`` measurements; returns a :class:`Law`."""
    if isinstance(pid, (dict, PID)):
        settings = [pid_settings(pid)]
        if feedback is None and control_inputs is None:
            return Law("pid", settings, None, (0,), (0,), 1)
        fb = 0 if feedback is None else feedback
        if type(fb) is not int and hasattr(fb, "__len__"):
            fb = _indices("feedback", fb, p, "a measurement", 1, "loop")[0]
        fb = _index("feedback", fb, p, "a measurement")
        ci = 0 if control_inputs is None else control_inputs
        if type(ci) is not int and hasattr(ci, "__len__"):
            ci = _indices("control_inputs", ci, m, "a plant input", 1, "loop")[0]
        ci = _index("control_inputs", ci, m, "a plant input")
        return Law("pid", settings, None, (fb,), (ci,), 1)
    if _is_system(pid):
        return _system_law(pid, feedback, control_inputs, m, p)
    if not isinstance(pid, (list, tuple)):
        pid_settings(pid)  # the TypeError naming the forms
    if len(pid) == 0:
        raise ValueError("pid must list at least one PID; found an empty list")
    if len(pid) > m:
        raise ValueError(f"pid lists {len(pid)} PIDs, but the plant has {m} input"
                         f"{'s' if m != 1 else ''}: each PID drives one plant input")
    settings = [pid_settings(c, f"pid[{i}]") for i, c in enumerate(pid)]
    n = len(settings)
    fb = _indices("feedback", tuple(range(n)) if feedback is None else feedback, p,
                  "a measurement", n, "loop")
    ci = _indices("control_inputs", tuple(range(n)) if control_inputs is None
                  else control_inputs, m, "a plant input", n, "loop", unique=True)
    return Law("pids", settings, None, fb, ci, n)


def _system_law(sys, feedback, control_inputs, m, p):
    if not sys.isdtime(strict=True):
        raise ValueError(f"pid (a controller system) must be discrete-time (dt > 0 or "
                         f"dt=True); found dt={sys.dt!r}: discretise it, e.g. "
                         "control.c2d(K, Ts)")
    nu = sys.noutputs
    if not 1 <= nu <= m:
        raise ValueError(f"the controller has {nu} outputs; expected 1 to {m} (the plant "
                         f"inputs it drives)")
    ci = _indices("control_inputs", tuple(range(nu)) if control_inputs is None
                  else control_inputs, m, "a plant input", nu, "controller output",
                  unique=True)
    fb = tuple(range(p)) if feedback is None else \
        _indices("feedback", feedback, p, "a measurement", None, "")
    if len(fb) >= sys.ninputs:
        given = f"all {p} measurements (the default)" if feedback is None else \
            f"{len(fb)} measurements"
        raise ValueError(
            f"the controller has {sys.ninputs} inputs, the references then the "
            f"compensated measurements; feedback gives {given}, which leaves no input for "
            "a reference: give feedback= the measurements it reads")
    return Law("system", None, sys, fb, ci, sys.ninputs - len(fb))


def start(law, dt, N, timepts):
    """The batched controller of one simulation: ``step(k, r, yc)`` maps the references
    ``r`` ((N,) for one PID, else (N, nref)) and the compensated measurements ``yc``
    (N, p) of sample ``k`` to the controls ((N,) for one PID, else (N, len(controls)))."""
    if law.kind == "system":
        return _SystemController(law, N, timepts)
    return _PIDs(law, dt, N)


class _PIDs:
    def __init__(self, law, dt, N):
        self.pids = [PID(dt=dt, n_runs=N, **s) for s in law.settings]
        self.feedback, self.one = law.feedback, not law.several

    def step(self, k, r, yc):
        if self.one:
            return self.pids[0].step(r, yc[:, self.feedback[0]])
        u = np.empty((len(r), len(self.pids)))
        for i, (pid, fb) in enumerate(zip(self.pids, self.feedback)):
            u[:, i] = pid.step(r[:, i], yc[:, fb])
        return u


class _SystemController:
    """A discrete python-control system stepped for N runs: a StateSpace by its matrices,
    a NonlinearIOSystem by its functions, batched where they accept 2-D arrays
    (:func:`sftc.plants.base.batch_call`)."""

    def __init__(self, law, N, timepts):
        import control as ct

        sys = self.sys = law.system
        self.feedback, self.timepts = list(law.feedback), timepts
        self.linear = isinstance(sys, ct.StateSpace)
        if self.linear:
            self.A, self.B, self.C, self.D = (np.asarray(M, float)
                                              for M in (sys.A, sys.B, sys.C, sys.D))
        self.X = np.zeros((N, sys.nstates))
        self.vec = {"update": None, "output": None}

    def step(self, k, r, yc):
        w = np.hstack([r, yc[:, self.feedback]])  # (N, ninputs): references, then yc
        X = self.X
        if self.linear:
            u = X @ self.C.T + w @ self.D.T
            self.X = X @ self.A.T + w @ self.B.T
            return u
        sys, t = self.sys, self.timepts[k]
        u = X.copy() if sys.outfcn is None else batch_call(
            self.vec, "output", sys.outfcn, sys.noutputs, t, X, w.T, sys.params)
        if sys.nstates:
            self.X = batch_call(self.vec, "update", sys.updfcn, sys.nstates, t, X, w.T,
                                sys.params)
        if not np.isfinite(u).all():
            raise ValueError(f"the controller's output is not finite at sample {k}")
        return u


def reference_runs(law, reference):
    """The run count ``reference`` implies (1 without a run axis)."""
    try:
        nd = np.ndim(reference)
    except ValueError:  # ragged: batch_reference refuses it, naming the argument
        return 1
    if nd == 3 or (nd == 2 and not law.several):
        return int(np.shape(reference)[0])
    return 1


def batch_reference(law, reference, N, T, batch):
    """``reference`` as (N, T) for one PID (``batch``: the simulator's broadcast of a
    signal), else (N, nref, T) from a scalar, (nref, T) or (N, nref, T)."""
    if not law.several:
        return batch("reference", reference, N, T)
    L = law.nref
    try:
        nd = np.ndim(reference)
    except ValueError:  # ragged
        nd = -1
    if nd not in (0, 3) and not (nd == 2 and np.shape(reference)[0] == L):
        raise ValueError(
            f"reference must have one row per loop: shape ({L}, T) or (N, {L}, T) for "
            f"{L} loop{'s' if L != 1 else ''} (several loops read a 2-D reference as "
            f"(loops, T), never as (runs, T)); found {describe(reference)}")
    return batch("reference", reference, N, T, inner=L)
