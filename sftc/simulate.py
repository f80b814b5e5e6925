"""Closed-loop simulation: plant + sensor fault + observer + compensation (56) + control.

Everything is vectorised across N runs from the start: every signal is an array with a
leading run axis, and one call simulates N scenarios (different seeds, faults,
disturbances, with or without compensation) in lock-step, one numpy operation per signal
and time step. Per time step k:

1. ``y_k = h(x_k) + F_s s_k + v_k`` (true output, sensor fault, measurement noise), or
   ``y_k = fault_k(h(x_k) + F_s s_k + v_k)`` through the ``sensor_fault`` hook;
2. the observer gives ``xhat_k = z_k + H (y_k - y_op)`` (19);
3. the residual ``r_k`` and alarm ``|r_k| > k`` (55)/(56);
4. ``y_c,k = y_k - F_s shat_k`` while the alarm is on (or was, less than ``hold``
   samples ago) and compensation is enabled (56);
5. ``u_k = K(y_r,k, y_c,k[feedback])``, the controller;
6. ``z_{k+1} = F z_k + Sigma B u_k + L (y_k - y_op)`` and ``x_{k+1} = f(x_k, u_k, d_k)``.

Controllers
-----------
``pid`` is one PID (gains or a :class:`sftc.PID`), a list of PIDs, or a discrete
python-control ``StateSpace`` / ``NonlinearIOSystem`` (MIMO LQG, a decoupler, MPC as
an I/O system):

=====================  ================================  ===========================
``pid``                reads                             drives
=====================  ================================  ===========================
one PID                ``reference`` (T,) or (N, T),     ``u[control_inputs]``
                       ``yc[feedback]``                  (default ``u[0]``)
list of L PIDs         loop i: row i of ``reference``    loop i: ``u[control_inputs
                       (L, T) or (N, L, T),              [i]]`` (default ``u[i]``)
                       ``yc[feedback[i]]`` (default i)
controller system      inputs: the references (rows of   its outputs, in order:
                       ``reference``), then              ``u[control_inputs]``
                       ``yc[feedback]`` (default all)    (default ``u[0:noutputs]``)
=====================  ================================  ===========================

With several loops (a list or a system) a 2-D ``reference`` is always (loops, T), never
(runs, T), and ``reference``, ``feedback`` and ``control`` of the result have a loop
axis. A controller system starts at the zero state and is stepped for all runs at once
(its update and output functions batched where they accept 2-D arrays, as for a
:class:`NonlinearPlant`). The compiled loop covers one PID and the list of PIDs; a
controller system runs in the numpy loop.

Plants
------
:func:`simulate_closed_loop` takes a discrete-time ``control.StateSpace``, a
discrete-time ``control.NonlinearIOSystem`` or any object implementing the batched plant
protocol :class:`BatchPlant` (:mod:`sftc.plants.base`; a ``BatchPlant`` has one
controlled input, the ``u`` of its ``step``). Every plant input is either driven by the
controller or given: the inputs not in ``control_inputs`` are exogenous, and
``disturbance`` gives them (in plant-input order, then the columns of ``Dd``, which are
zero when not given). An exogenous input that is not given is refused, naming it: pass
zeros to mean zero.

The simulator refuses continuous-time plants, observers and controllers, sampling times
that differ between them and ``timepts``, and observers whose sizes do not match the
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

With both ``fault`` and ``sensor_fault`` the two compose: the hook gets
``h(x_k) + F_s s_k + v_k`` and the recorded fault is ``s_k`` plus the hook's
``s_equivalent`` (an additive fault on some runs, a stuck sensor on others, in one
batch: the additive runs are computed exactly as without the hook).

:class:`sftc.campaign.SensorFaultInjector` implements it for additive, gain and stuck-at
:class:`~sftc.faults.FaultSignal` objects.

For example, a sensor stuck at its last value from 0.1 s (the hook gets the healthy measurement of each step and returns the faulty one and the
equivalent additive fault):

>>> class Stuck:
...     def start(self):
...         return None                              # the held value
...     def step(self, k, y, held):
...         if k < 100:
...             return y, np.zeros((len(y), 1)), None
...         held = y.copy() if held is None else held
...         return held, held - y, held
>>> import numpy as np
>>> from sftc.casestudy import build_configuration, THRESHOLD
>>> from sftc.pid import PAPER_GAINS
>>> cfg = build_configuration("paper")
>>> t = np.arange(300) * 1e-3
>>> sig = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, timepts=t,
...                            reference=1.0 + t, sensor_fault=Stuck(),
...                            threshold=THRESHOLD, initial_state=cfg.plant.initial)
>>> bool(np.all(sig.measured[0, 0, 100:] == sig.measured[0, 0, 100]))
True
>>> bool(sig.fault[0, 0, -1] < 0)                  # the sensor reads too low
True
"""

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from . import _kernels
from ._closed_loop import (RECORDABLE, check_deferred, check_record,  # noqa: F401
                           fast_supported, uio_class, Compiled, OutputPlan)
from ._controllers import batch_reference, controller_law, reference_runs
from ._controllers import start as start_controller
from ._loop import check_timing, pid_settings
from ._memo import IdentityCache
from ._numpy_loop import Estimator, outputs, run_numpy
from ._validate import as_int, as_matrix, brief, describe
from .pid import PID
from .plants.base import BatchPlant, LinearPlant, NonlinearPlant, as_plant

__all__ = ["BatchPlant", "SensorFaultHook", "LinearPlant", "NonlinearPlant", "as_plant",
           "simulate_closed_loop", "ClosedLoopSignals"]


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


def _batch(name, value, N, T, inner=None, finite=True):
    """Broadcast ``value`` to shape (N, T) or (N, inner, T); ``finite=False`` leaves the
    finiteness check to the compiled loop (:func:`check_deferred`)."""
    want = (N, T) if inner is None else (N, inner, T)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers broadcasting to shape {want} "
                         f"([run, (channel,) time]); found {describe(value)}") from None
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


@dataclass
class ClosedLoopSignals:
    """Arrays of one batch simulation, each with a leading run axis (N, ..., T).

    ``reference``, ``feedback`` and ``control`` are (N, T) for one PID and (N, loops,
    T) for a list of PIDs or a controller (the rows: the references, the fed-back
    compensated measurements, the plant inputs ``control_inputs`` in their order);
    ``states`` holds the plant's own states (N, n, T); ``alarm`` the raw alarm of (56);
    ``compensating`` (N, T) where compensation was applied (the alarm, held ``hold``
    samples, and compensation enabled for the run).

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
    compensating: np.ndarray = None
    control_inputs: tuple = (0,)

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
        ref, u = self.reference[run], self.control[run]
        several = u.ndim == 2  # a loop axis: several loops or a controller
        outputs = np.vstack([
            ref if several else ref[None], self.position[run][None], self.measured[run],
            self.compensated[run], self.xhat[run], self.shat[run], self.residual[run],
            self.alarm[run][None].astype(float), u if several else u[None],
        ])
        refs = [f"y_r[{i}]" for i in range(ref.shape[0])] if several else ["y_r"]
        labels = (refs + ["x_true"] + [f"y[{k}]" for k in range(p)]
                  + [f"yc[{k}]" for k in range(p)] + [f"xhat[{i}]" for i in range(nx)]
                  + [f"shat[{j}]" for j in range(q)] + [f"r[{k}]" for k in range(p)]
                  + ["alarm"] + [f"u[{i}]" for i in self.control_inputs])
        return ct.TimeResponseData(
            self.timepts, outputs, self.states[run], self.fault[run], output_labels=labels,
            state_labels=[f"x[{i}]" for i in range(self.states.shape[1])],
            input_labels=[f"s[{j}]" for j in range(self.fault.shape[1])],
            sysname="closed_loop")


def simulate_closed_loop(plant, observer, pid, *, timepts, reference, fault=None, Fs=None,
                         disturbance=None, noise=None, sensor_fault=None, sftc=True,
                         threshold=None, residual="fault", feedback=None, initial_state=None,
                         observer_initial="exact", Dd=None, backend="auto", record=None,
                         control_inputs=None, hold=0):
    """Simulate N closed loops with sensor fault compensation, vectorised across runs.

    Parameters
    ----------
    plant : control.StateSpace, control.NonlinearIOSystem or BatchPlant
        Discrete-time plant (see the module docstring): the controller drives its
        inputs ``control_inputs``; its other inputs are given in ``disturbance``.
    observer : UnknownInputObserver, LipschitzUIO, object or None
        :class:`sftc.UnknownInputObserver`, :class:`sftc.LipschitzUIO` or any object
        with ``Fs``, ``plant_C`` and the batch interface ``batch_start``,
        ``batch_correct``, ``batch_advance`` (the EKF/UKF baselines); None runs the
        loop without estimator (no compensation). An observer designed on the
        controlled inputs gets ``u - u_op`` of those (in ``control_inputs`` order); one
        designed on all the plant's inputs also gets the exogenous ones.
    pid : dict, PID, list of dict or PID, control.StateSpace or NonlinearIOSystem
        One PID: gains ``dict(Kp=, Ki=, Kd=, output_limits=None, ...)`` (any keyword
        of :class:`sftc.PID` but ``dt`` and ``n_runs``) or a :class:`~sftc.PID` whose
        settings (not its state) are used; a list of them, one per loop; or a discrete
        controller, inputs the references then the compensated measurements, outputs
        the controlled inputs (module docstring, "Controllers"). Every ``dt`` must
        match.
    timepts : array_like, shape (T,)
        Uniform sample times; their spacing must equal the ``dt`` of the plant, the
        observer and the PID (where they have one).
    reference : array_like
        One PID: (T,) or (N, T); several loops or a controller: (loops, T) or
        (N, loops, T), a 2-D array always read as (loops, T).
    fault : array_like, optional
        Additive sensor fault s entering as ``Fs s``: shape (T,), (q, T), (N, T) or
        (N, q, T) (default zero).
    Fs : array_like, shape (p, q), optional
        How the fault enters the measurement (the true one; default the observer's).
    disturbance : array_like, optional
        Disturbance d of the plant: (T,) or (N, T) for one channel, (nd, T) or
        (N, nd, T) for nd channels (the plant inputs not in ``control_inputs``, in
        input order, then the columns of ``Dd``); required when such inputs exist.
    noise : array_like, optional
        Measurement noise, shape (N, p, T) or broadcastable.
    sensor_fault : SensorFaultHook, optional
        Fault injection for faults that depend on the true measurement (stuck-at,
        gain, ...; see the module docstring). The hook gets the noisy measurement of
        each step (with the additive ``fault``, if given) and returns the faulty one
        and the equivalent additive fault, which is recorded in ``signals.fault``
        (added to ``fault``, if given).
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
    feedback : int or list of int, optional
        The measurement fed to one PID (default 0); one per PID of a list (default
        ``range(len(pid))``); the measurements a controller reads after its references
        (default all).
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
        ``shat``, ``residual``, ``alarm``, ``control``, ``states``, ``compensating``;
        the others are None. Large campaigns record only what their metrics need.
    backend : {"auto", "numba", "numpy"}
        ``"auto"`` uses the compiled loop (``sftc._kernels``, the ``fast`` extra)
        when numba is installed and the case is supported (a :class:`LinearPlant`
        with at most one disturbance channel, a linear
        :class:`~sftc.UnknownInputObserver` on the controlled inputs, one PID or a
        list of PIDs with clamping anti-windup, no ``sensor_fault`` hook), and the
        numpy loop otherwise; both give the same numbers to rounding.
    control_inputs : int or list of int, optional
        The plant inputs the controller drives, in its output order (default ``[0]``
        for one PID, ``range(len(pid))`` for a list, ``range(noutputs)`` for a
        controller); distinct.
    hold : int
        Samples that compensation stays on after the last alarm
        (:meth:`SensorFaultCompensator.switch`; default 0, the switch of (56)).

    Returns
    -------
    ClosedLoopSignals
        Use ``.to_response(run)`` for a ``control.TimeResponseData``.

    Raises
    ------
    ValueError
        For a continuous-time plant, observer or controller, sampling times that
        differ, an observer or controller whose sizes do not fit the plant, more PIDs
        than plant inputs, ``feedback`` or ``control_inputs`` out of range (or the
        latter repeated), ``hold < 0``, a plant input that nothing drives nor gives, a
        missing threshold, or signals of the wrong shape.
    TypeError
        For a plant that is neither a python-control system nor a :class:`BatchPlant`.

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
    """
    return _simulate(plant, observer, pid, timepts, reference, fault, Fs, disturbance,
                     noise, sensor_fault, sftc, threshold, residual, feedback, initial_state,
                     observer_initial, Dd, backend, record, control_inputs, hold)


def _simulate(plant, observer, pid, timepts, reference, fault, Fs, disturbance, noise,
              sensor_fault, sftc, threshold, residual, feedback, initial_state,
              observer_initial, Dd, backend, record, control_inputs, hold):
    """:func:`simulate_closed_loop` (its docstring is the documentation)."""
    key = _prepared_key(plant, observer, pid, Fs, threshold, residual, feedback,
                        control_inputs, hold, backend, record, observer_initial, Dd,
                        sensor_fault, fault, disturbance, noise)
    prep = None if key is None else _PREPARED.get(key, plant, observer,
                                                  getattr(observer, "Fs", None))
    if prep is not None:
        sig = prep.run(timepts, reference, fault, disturbance, noise, sftc, initial_state)
        if sig is not None:
            return sig
    plant_in = plant
    plant = as_plant(plant, Dd)
    law = controller_law(pid, feedback, control_inputs, int(getattr(plant, "ninputs", 1)),
                         int(plant.noutputs))
    if law.controls != getattr(plant, "controls", (0,)):  # which inputs are driven
        if not isinstance(plant, (LinearPlant, NonlinearPlant)):
            raise ValueError(f"control_inputs {list(law.controls)} needs a StateSpace or "
                             "NonlinearIOSystem plant; a BatchPlant has one controlled "
                             "input, u[0] (the u of its step)")
        plant = plant.controlled(law.controls)
    if type(hold) is not int or hold < 0:
        hold = as_int("hold", hold, minimum=0)
    deferred = _may_compile(backend, sensor_fault, plant, observer)
    timepts, dt = check_timing(timepts, plant, observer, pid, deferred)
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend must be one of 'auto', 'numba', 'numpy'; found {backend!r}")
    loop = _Loop.build(plant, observer, timepts, reference, fault, Fs, disturbance, noise,
                       sensor_fault, sftc, law, initial_state, not deferred)
    ctrl = start_controller(law, dt, loop.N, timepts)
    fast = backend != "numpy" and sensor_fault is None and fast_supported(plant, observer,
                                                                           ctrl)
    compiled = fast and _kernels.numba_available()
    # the compiled loop measures y_0 itself, and from it sets z_0 for observer_initial=
    # "exact" (the default); the numpy loop and the other initial states need it here
    z_exact = compiled and isinstance(observer_initial, str) and observer_initial == "exact"
    y0 = None if z_exact else loop.measure(loop.X, 0)
    if deferred and not compiled:
        check_deferred(timepts, loop.given())
    est = None if observer is None else Estimator(observer, loop, threshold, residual,
                                                     compiled, hold)
    Z = None if est is None or z_exact else est.start(observer_initial, y0)
    keep, rec = check_record(record)
    out = outputs(loop, est, keep, compiled)
    if backend == "numba" and not fast:
        raise ValueError("backend='numba' needs a LinearPlant with at most one disturbance "
                         "channel, a linear UnknownInputObserver on the controlled inputs, "
                         "one PID or a list of PIDs with anti_windup='clamp' and no "
                         "sensor_fault hook")
    if compiled:
        cl = Compiled(plant, observer, est.Fo, residual, ctrl.pids, law, loop.Fs, loop.u_op,
                      hold, rec, noise is not None)
        flagged = cl.run(est.threshold, loop.R, loop.S,
                         loop.Dist if loop.nd == 1 else np.zeros((1, loop.T)), loop.V,
                         loop.X, Z, loop.sftc_mask, out, timepts)
        if flagged:
            check_deferred(timepts, loop.given())
        if key is not None and z_exact and loop.nd == 1:
            _PREPARED.put(key, (plant_in, observer, observer.Fs),
                          _Prepared(loop, est, cl, OutputPlan(out, keep), law, dt))
    else:
        if backend == "numba":
            _kernels.get("closed_loop_linear")  # raises the ImportError naming the extra
        run_numpy(loop, est, ctrl, Z, y0, out, keep)
    return _signals(timepts, loop.R, loop.S, out, keep, law.controls)


_PREPARED = IdentityCache()  # a few configurations per process


def _pid_key(pid):
    """The settings of ``pid`` as a hashable key (with each value's type: ``1`` and
    ``True`` are equal keys but not equal arguments), or None."""
    if type(pid) is dict:
        return tuple((k, type(v), v) for k, v in pid.items())
    if isinstance(pid, PID):
        return (PID, pid.dt) + tuple((k, type(v), v) for k, v in pid_settings(pid).items())
    if type(pid) in (list, tuple):
        keys = tuple(_pid_key(c) for c in pid)
        return None if None in keys else (type(pid), keys)
    return None


def _prepared_key(plant, observer, pid, Fs, threshold, residual, feedback, control_inputs,
                  hold, backend, record, observer_initial, Dd, sensor_fault, fault,
                  disturbance, noise):
    """The key of a prepared loop (:class:`_Prepared`) for these arguments, or None when
    they are not of the kinds a prepared loop takes: a compiled loop of a LinearPlant and
    an observer object (kept by identity, both immutable after construction), the
    other arguments by value (``Fs`` by its bytes)."""
    if sensor_fault is not None or Dd is not None or type(plant) is not LinearPlant \
            or type(hold) is not int or type(observer_initial) is not str \
            or observer_initial != "exact" or backend == "numpy" \
            or not _kernels.numba_available():
        return None
    if Fs is not None:
        if type(Fs) is not np.ndarray:
            return None
        Fs = (Fs.shape, Fs.dtype.str, Fs.tobytes())
    key = (id(plant), id(observer), _pid_key(pid), Fs, type(threshold), threshold, residual,
           feedback, control_inputs, hold, backend, record, fault is None,
           disturbance is None, noise is None)
    try:
        hash(key)
    except TypeError:  # a list, an array: not kept
        return None
    return None if key[2] is None else key


class _Prepared:
    """What a compiled call computed from its objects and settings (the checked
    controller, plant, observer and their sampling time, the kernel, its model and
    settings, the outputs' shapes): a later call with the same ones (:func:`_prepared_key`)
    only checks and broadcasts its signals (:meth:`_Loop.take`), with the same errors in
    the same order, and runs the kernel. Keeps no signal of the call that made it; the
    objects it belongs to are kept by its entry in ``_PREPARED``."""

    def __init__(self, loop, est, compiled, plan, law, dt):
        signals = ("R", "S", "Dist", "V", "X", "sftc_mask", "N", "_given", "timepts", "T")
        self.loop = {k: v for k, v in loop.__dict__.items() if k not in signals}
        self.threshold, self.compiled, self.plan, self.law = est.threshold, compiled, plan, law
        self.spacing = dt

    def run(self, timepts, reference, fault, disturbance, noise, sftc, initial_state):
        """The simulation, or None when ``timepts`` is not a float array of at least two
        samples spaced exactly as the prepared loop's (then the full path checks it)."""
        t = timepts
        if type(t) is not np.ndarray or t.dtype != np.float64 or t.ndim != 1 \
                or t.shape[0] < 2 or float(t[1] - t[0]) != self.spacing:
            return None
        loop = _Loop()
        loop.__dict__.update(self.loop)
        loop.timepts, loop.T = t, t.shape[0]
        loop.take(reference, fault, disturbance, noise, sftc, initial_state, False)
        out = self.plan.make(loop.N, loop.T)
        if self.compiled.run(self.threshold, loop.R, loop.S, loop.Dist, loop.V, loop.X, None,
                             loop.sftc_mask, out, t):
            check_deferred(t, loop.given())
        return ClosedLoopSignals(timepts=t, reference=loop.R, fault=loop.S,
                                 control_inputs=self.law.controls, **self.plan.signals(out))


def _may_compile(backend, sensor_fault, plant, observer):
    """Whether the compiled loop may run: then the checks that cost a pass over every
    sample (spacing of timepts, finite inputs) are made inside it (check_deferred)."""
    return (backend != "numpy" and sensor_fault is None and type(plant) is LinearPlant
            and observer is not None and type(observer) is uio_class()
            and observer.operating_point is None and _kernels.numba_available())


class _Loop:
    """The checked signals of one batch simulation and the plant's measurement.

    Every array has its run axis N first; ``measure(X, k)`` is step 1 of the module
    docstring (true output, additive fault ``Fs s_k`` or the ``sensor_fault`` hook,
    noise)."""

    @classmethod
    def build(cls, plant, observer, timepts, reference, fault, Fs, disturbance, noise,
              sensor_fault, sftc, law, initial_state, finite):
        self = cls()
        self.plant, self.timepts, self.sensor_fault = plant, timepts, sensor_fault
        self.T, p = timepts.shape[0], int(plant.noutputs)
        self.p = p
        _check_hook(sensor_fault)
        self.Fs = Fs = _fault_matrix(Fs, observer, fault, p)
        q = Fs.shape[1]
        self.nd = nd = int(getattr(plant, "ndisturbances", 1))
        if nd == 0 and disturbance is not None:
            raise ValueError("disturbance given, but the plant has no disturbance input "
                             "(give Dd, or a plant with inputs that no loop drives)")
        exo = getattr(plant, "exogenous", ())
        if disturbance is None and exo:
            names = ", ".join(f"u[{i}]" for i in exo)
            raise ValueError(
                f"plant input{'s' if len(exo) > 1 else ''} {names} "
                f"{'are' if len(exo) > 1 else 'is'} driven by no loop and not given: pass "
                f"{'them' if len(exo) > 1 else 'it'} in disturbance= (zeros to mean zero)")
        self.law = law
        self.take(reference, fault, disturbance, noise, sftc, initial_state, finite)
        N = self.N
        self.timed = isinstance(plant, NonlinearPlant)
        self.feed = self.timed or (isinstance(plant, LinearPlant) and plant.feedthrough)
        if self.timed:
            _check_no_algebraic_loop(plant, self.X, self.d_at(0), timepts[0], N)
        self.hook_state = sensor_fault.start() if sensor_fault is not None else None
        self.y_op = np.asarray(getattr(plant, "y_op", np.zeros(p)), float)
        # the controlled inputs' operating point: a float for one, else (len(controls),)
        u_op = getattr(plant, "u_op", 0.0)
        self.u_op = u_op if type(u_op) is float else float(u_op) if np.ndim(u_op) == 0 \
            else np.asarray(u_op, float)
        exo_op = getattr(plant, "u_op_exogenous", None)
        self.u_op_exo = np.zeros(len(exo)) if exo_op is None else np.asarray(exo_op, float)
        self.m_plant = int(getattr(plant, "ninputs", 1))
        self.exo = exo
        return self

    def take(self, reference, fault, disturbance, noise, sftc, initial_state, finite):
        """The signals of one call, checked and broadcast to the run count (the part of
        :meth:`build` a prepared loop makes again per call)."""
        law = self.law
        T, p, q, nd = self.T, self.p, self.Fs.shape[1], self.nd
        N = max(reference_runs(law, reference), _runs(fault, q), _runs(noise, p),
                _runs(disturbance, None if nd == 1 else nd),
                int(getattr(self.sensor_fault, "N", 1)))
        mask = _compensation_mask(sftc)
        self.N = N = max(N, mask.shape[0])
        if mask.shape[0] != N:
            if mask.shape[0] != 1:
                raise ValueError(f"sftc must have one entry per run ({N}); found "
                                 f"{mask.shape[0]}")
            mask = np.broadcast_to(mask, (N,))
        self.sftc_mask = mask
        self.R = batch_reference(law, reference, N, T,
                                 lambda *a, **k: _batch(*a, finite=finite, **k))
        self.S = np.zeros((N, q, T)) if fault is None else \
            _batch("fault", fault, N, T, inner=q, finite=finite)
        if fault is not None and self.sensor_fault is not None:
            self.S = np.array(self.S)  # the hook's equivalent is added: not the caller's
        if disturbance is None:
            self.Dist = np.zeros((N, T) if nd == 1 else (N, nd, T))
        else:
            self.Dist = _batch("disturbance", disturbance, N, T,
                               inner=None if nd == 1 else nd, finite=finite)
        # no noise: the numpy loop adds a zero row (the compiled one skips it)
        self.V = np.zeros((1, p, 1)) if noise is None else \
            _batch("noise", noise, N, T, inner=p, finite=finite)
        self._given = (fault is not None, disturbance is not None, noise is not None)
        self.X = _initial_states(initial_state, N, self.plant.nstates)

    def given(self):
        """The input arrays for :func:`check_deferred` (None where not given)."""
        has_fault, has_dist, has_noise = self._given
        return (self.R, self.S if has_fault else None, self.Dist if has_dist else None,
                self.V if has_noise else None)

    def d_at(self, k):
        return self.Dist[:, k] if self.nd == 1 else self.Dist[:, :, k]

    def output(self, X, k):
        if self.timed:
            return self.plant.output(X, self.d_at(k), self.timepts[k])
        return self.plant.output(X, self.d_at(k)) if self.feed else self.plant.output(X)

    def step(self, X, u, k):
        if self.timed:
            return self.plant.step(X, u, self.d_at(k), self.timepts[k])
        return self.plant.step(X, u, self.d_at(k))

    def measure(self, X, k):
        v = self.V[:, :, k if self._given[2] else 0]
        hook = self.sensor_fault
        # the hook alone gets h(x) + v; with an additive fault, the sum without a hook
        y = self.output(X, k) + v if hook is not None and not self._given[0] else \
            self.output(X, k) + self.S[:, :, k] @ self.Fs.T + v
        if hook is None:
            return y
        N, p, q = self.N, self.p, self.Fs.shape[1]
        y, s, self.hook_state = hook.step(k, y, self.hook_state)
        y = np.asarray(y, float)
        if y.shape != (N, p):
            raise ValueError(f"sensor_fault.step must return y of shape {(N, p)}; found "
                             f"{y.shape} at step {k}")
        s = np.asarray(s, float)
        if s.shape != (N, q):
            raise ValueError(f"sensor_fault.step must return s of shape {(N, q)} (the "
                             f"equivalent additive fault); found {s.shape} at step {k}")
        if self._given[0]:
            self.S[:, :, k] += s
        else:
            self.S[:, :, k] = s
        return y


def _check_hook(sensor_fault):
    if sensor_fault is None:
        return
    if not isinstance(sensor_fault, SensorFaultHook):
        raise TypeError("sensor_fault must have methods start() and step(k, y, state) "
                        f"(sftc.simulate.SensorFaultHook); found "
                        f"{type(sensor_fault).__name__}")


def _fault_matrix(Fs, observer, fault, p):
    """``Fs`` checked, or the observer's; zeros (p x 1) without fault and observer."""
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
    return Fs


def _compensation_mask(sftc):
    """``sftc`` as a 1-D bool array (compensation on or off per run)."""
    if sftc is True or sftc is False:  # the common case, without numpy's checks
        return np.ones(1, bool) if sftc else np.zeros(1, bool)
    mask = np.asarray(sftc)
    if mask.dtype != bool:  # a string is truthy: "off" must not switch it on
        if mask.dtype.kind not in "iu" or not np.isin(mask, (0, 1)).all():
            raise ValueError("sftc must be a bool or an array of bool (compensation on or "
                             f"off per run); found {brief(sftc)}")
        mask = mask.astype(bool)
    if mask.ndim == 0:
        mask = mask.reshape(1)
    if mask.ndim != 1:
        raise ValueError(f"sftc must be a bool or a 1-D array of bool; found shape "
                         f"{mask.shape}")
    return mask


def _initial_states(initial_state, N, n):
    """The plant's initial states (N, n): zeros, or ``initial_state`` broadcast."""
    if initial_state is None:
        return np.zeros((N, n))
    try:
        X = np.empty((N, n))
        X[...] = np.asarray(initial_state, float)  # broadcasts as np.broadcast_to
    except (TypeError, ValueError):
        raise ValueError(f"initial_state must be an array of numbers of shape ({n},) or "
                         f"({N}, {n}); found {describe(initial_state)}") from None
    # a few values (one run's state): checked in Python, a numpy reduction costs more
    # than the values (the per-call set-up of a short compiled loop)
    if not (all(map(math.isfinite, X.ravel().tolist())) if X.size <= 64
            else np.isfinite(X).all()):
        raise ValueError("initial_state must be finite; found non-finite values")
    return X


def _check_no_algebraic_loop(plant, X, d0, t0, N):
    controls = getattr(plant, "controls", (0,))
    shape = (N,) if len(controls) == 1 else (N, len(controls))
    y_a = plant.output(X, d0, t0, u=np.zeros(shape))
    y_b = plant.output(X, d0, t0, u=np.ones(shape))
    if not np.allclose(y_a, y_b, rtol=1e-12, atol=0):
        names = ", ".join(f"u[{i}]" for i in controls)
        raise ValueError(f"the plant's output function depends on {names}, the "
                         "controller's input (an algebraic loop); found different outputs "
                         f"for {names} = 0 and 1")


def _runs(value, inner):
    """The run count a signal implies (1 when it has no run axis)."""
    if value is None:
        return 1
    if type(value) is np.ndarray:  # np.ndim's dispatch costs more than the attribute
        nd = value.ndim
        return int(value.shape[0]) if nd == 3 or (nd == 2 and (
            inner is None or value.shape[0] != inner)) else 1
    try:
        nd = np.ndim(value)
    except ValueError:  # a ragged sequence: _batch refuses it, naming the argument
        return 1
    if nd == 3:
        return int(np.shape(value)[0])
    if nd == 2 and (inner is None or np.shape(value)[0] != inner):
        return int(np.shape(value)[0])
    return 1


def _signals(timepts, R, S, out, keep, controls):
    return ClosedLoopSignals(timepts=timepts, reference=R, fault=S, control_inputs=controls,
                             **{k: (v if k in keep else None) for k, v in out.items()})


