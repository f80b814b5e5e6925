"""The fault-tolerant loop as one python-control system, blocks connected by name.

Every sftc I/O system uses one naming convention, so that ``control.interconnect``
connects plant, faulty sensors, observer, compensator and PID by name alone:

=====================  ==========================================================
signal                 produced by -> read by
=====================  ==========================================================
``u[i]``               PID (``u[0]``) and the outside (``u[1:]``) -> plant, observer
``s[j]``               the outside (the sensor fault) -> :func:`with_sensor_faults`
``y[k]``               :func:`with_sensor_faults` (measurement ``C x + D u + Fs s``)
                       -> observer, compensator
``ytrue[k]``           :func:`with_sensor_faults` (fault-free output ``C x + D u``)
``xhat[i]``,           :meth:`sftc.UnknownInputObserver.to_iosystem` (estimates (19))
``shat[j]``            -> compensator
``yhat[k]``, ``r[k]``  observer (output estimate, residual)
``yc[k]``, ``alarm``   :meth:`sftc.SensorFaultCompensator.to_iosystem` (56) -> PID
``y_r``                the outside (reference) -> :meth:`sftc.PID.to_iosystem`
=====================  ==========================================================

:func:`ftc_interconnect` assembles them into one ``control.InterconnectedSystem`` with
the reference and the sensor fault as inputs; ``control.input_output_response`` of it
gives the numbers of :func:`sftc.simulate_closed_loop` (tested to 1e-9), one run at a
time and far slower -- use it to combine the loop with other python-control blocks.
"""

import numpy as np

from ._validate import as_matrix

__all__ = ["with_sensor_faults", "ftc_interconnect"]


def _check_plant(plant, Fs, Dd):
    import control as ct

    if not isinstance(plant, ct.NonlinearIOSystem):
        raise TypeError("plant must be a discrete-time control.StateSpace or "
                        f"NonlinearIOSystem; found {type(plant).__name__}")
    if not plant.isdtime(strict=True):
        raise ValueError(f"plant must be discrete-time (dt > 0 or dt=True); found "
                         f"dt={plant.dt!r}. Discretise it first, e.g. control.c2d(sys, Ts)")
    if plant.ninputs == 0:
        raise ValueError("plant must have at least one input (u[0], driven by the PID)")
    p = plant.noutputs
    Fs = as_matrix("Fs", Fs, (p, None))
    if Dd is not None and not isinstance(plant, ct.StateSpace):
        raise TypeError("Dd applies to a control.StateSpace plant only; found "
                        f"{type(plant).__name__} (give it its own disturbance input)")
    Dd = None if Dd is None else as_matrix("Dd", Dd, (plant.nstates, None))
    return Fs, Dd


def with_sensor_faults(plant, Fs, *, Dd=None, name="plant"):
    """The plant with faulty sensors: inputs ``u[i]``, ``d[i]``, ``s[j]``; outputs
    ``y[k]`` (measured, ``+ Fs s``) then ``ytrue[k]``.

    Parameters
    ----------
    plant : control.StateSpace or control.NonlinearIOSystem
        Discrete-time plant; its own signal names are replaced by the convention of
        :mod:`sftc.interconnect` (its states keep theirs).
    Fs : array_like, shape (p, q)
        How the sensor fault ``s`` enters the measurement.
    Dd : array_like, optional
        Disturbance matrix n x nd of a ``StateSpace`` (inputs ``d[i]``).
    name : str

    Returns
    -------
    control.StateSpace or control.NonlinearIOSystem

    Examples
    --------
    >>> import control as ct
    >>> P = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> Pf = with_sensor_faults(P, [[1.0], [0.0]])
    >>> Pf.input_labels, Pf.output_labels
    (['u[0]', 's[0]'], ['y[0]', 'y[1]', 'ytrue[0]', 'ytrue[1]'])
    >>> Pf.D.tolist()                         # y[0] carries the fault
    [[0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    """
    import control as ct

    Fs, Dd = _check_plant(plant, Fs, Dd)
    n, m, p, q = plant.nstates, plant.ninputs, plant.noutputs, Fs.shape[1]
    nd = 0 if Dd is None else Dd.shape[1]
    inputs = ([f"u[{i}]" for i in range(m)] + [f"d[{i}]" for i in range(nd)]
              + [f"s[{j}]" for j in range(q)])
    outputs = [f"y[{k}]" for k in range(p)] + [f"ytrue[{k}]" for k in range(p)]
    if isinstance(plant, ct.StateSpace):
        A, B, C, D = (np.asarray(M, float) for M in (plant.A, plant.B, plant.C, plant.D))
        Bd = np.zeros((n, 0)) if Dd is None else Dd
        return ct.ss(A, np.hstack([B, Bd, np.zeros((n, q))]), np.vstack([C, C]),
                     np.block([[D, np.zeros((p, nd)), Fs], [D, np.zeros((p, nd + q))]]),
                     dt=plant.dt, inputs=inputs, outputs=outputs,
                     states=plant.state_labels, name=name)

    def updfcn(t, x, uin, params):
        return plant.updfcn(t, x, np.asarray(uin, float)[:m], params)

    def outfcn(t, x, uin, params):
        uin = np.asarray(uin, float)
        y = np.reshape(plant.outfcn(t, x, uin[:m], params) if plant.outfcn is not None
                       else x, p)
        return np.concatenate([y + Fs @ uin[m:], y])

    return ct.nlsys(updfcn, outfcn, dt=plant.dt, inputs=inputs, outputs=outputs,
                    states=plant.state_labels, params=plant.params, name=name)


def ftc_interconnect(plant, observer, pid, *, Fs=None, threshold, residual="fault",
                     feedback=0, Dd=None, sftc=True, name="ftc"):
    """The whole fault-tolerant loop as one ``control.InterconnectedSystem``.

    Plant with faulty sensors (:func:`with_sensor_faults`), observer (19), residual and
    compensation (56), PID on ``yc[feedback]``: the loop of
    :func:`sftc.simulate_closed_loop`, connected by signal name.

    Parameters
    ----------
    plant : control.StateSpace or control.NonlinearIOSystem
        Discrete-time plant; the PID drives ``u[0]``, further inputs ``u[1:]`` are
        inputs of the loop.
    observer : UnknownInputObserver or LipschitzUIO
        Designed for this plant (same dt, measurements and states; no feedthrough D).
    pid : dict or PID
        Gains (a :class:`~sftc.PID` is built at the plant's dt) or a PID.
    Fs : array_like, optional
        How the (true) fault enters the measurement (default the observer's).
    threshold : float
        Threshold of (56), in the units of y (required; see
        :func:`sftc.simulate_closed_loop`).
    residual : {"fault", "paper"}
        Residual driving the switch, also the loop's output ``r[k]``.
    feedback : int
        Measurement fed back to the PID.
    Dd : array_like, optional
        Disturbance matrix of a ``StateSpace`` plant (loop inputs ``d[i]``).
    sftc : bool
        Compensation on (True) or off (alarm and residual still computed).
    name : str

    Returns
    -------
    control.InterconnectedSystem
        Inputs ``y_r``, ``s[j]``, then ``u[1:]`` and ``d[i]`` where the plant has
        them; outputs ``y[k]``, ``ytrue[k]``, ``yc[k]``, ``xhat[i]``, ``shat[j]``,
        ``r[k]``, ``alarm``, ``u[0]``; states: the plant's, the observer's ``z[i]``, the
        PID's. The observer starts at ``z_0 = xbar_0 - H y_0``; all zero for a loop at
        rest without fault.

    Raises
    ------
    ValueError
        For a continuous-time plant, sampling times or sizes that differ between
        plant, observer and PID, a feedthrough D in the observer's model, or a missing
        threshold.

    See Also
    --------
    simulate_closed_loop : The same loop, vectorised over runs.
    UnknownInputObserver.to_iosystem : The observer as an I/O system.

    Examples
    --------
    The DC motor with two encoders, a 0.2 rad bias on encoder 0 from 0.1 s:

    >>> import control as ct, numpy as np, sftc
    >>> P = ct.c2d(ct.ss([[0, 1], [0, -10]], [[0], [20]], [[1, 0], [1, 0]], 0), 1e-3)
    >>> obs = sftc.design_uio(P, Fs=[[1], [0]], region=sftc.Disk(0.5, 0.45))
    >>> loop = sftc.ftc_interconnect(P, obs, dict(Kp=20.0, Ki=5.0, Kd=0.5),
    ...                              threshold=0.02)
    >>> loop.input_labels
    ['y_r', 's[0]']
    >>> t = np.arange(300) * 1e-3
    >>> resp = ct.input_output_response(loop, t, [np.ones(300), 0.2 * (t >= 0.1)])
    >>> round(float(resp.outputs[loop.output_labels.index("shat[0]"), -1]), 6)
    0.2
    """
    import control as ct

    from .detection import SensorFaultCompensator
    from .observer import UnknownInputObserver
    from .pid import PID
    from ._loop import check_timing, pid_settings

    if not isinstance(observer, UnknownInputObserver):
        raise TypeError("observer must be an sftc.UnknownInputObserver or sftc.LipschitzUIO; "
                        f"found {type(observer).__name__}")
    if Fs is None:
        Fs = observer.Fs
    Fs, Dd = _check_plant(plant, Fs, Dd)
    n, m, p, q = plant.nstates, plant.ninputs, plant.noutputs, Fs.shape[1]
    dt = plant.dt
    check_timing(np.zeros(1), plant, observer, pid)  # dt of plant = observer = pid
    if threshold is None:
        raise ValueError("threshold is required: the alarm level k of (56), in the units "
                         "of y (see sftc.simulate_closed_loop)")
    if observer.nmeasurements != p:
        raise ValueError(f"observer has {observer.nmeasurements} measurements; the plant "
                         f"has {p} outputs")
    if observer.nplant != n:
        raise ValueError(f"observer was designed for a model with {observer.nplant} states; "
                         f"the plant has {n}")
    if observer.ncontrols not in (1, m):
        raise ValueError(f"observer has {observer.ncontrols} known inputs; expected 1 (u[0], "
                         f"the PID's) or {m} (all the plant's inputs)")
    if np.any(observer.descriptor.D != 0):
        raise ValueError("observer's model has a feedthrough D; ftc_interconnect needs D = 0 "
                         "(use sftc.simulate_closed_loop, which handles D from u[1:])")
    if isinstance(feedback, bool) or not isinstance(feedback, (int, np.integer)) \
            or not 0 <= feedback < p:
        raise ValueError(f"feedback must be a measurement index in [0, {p}); found "
                         f"{feedback!r}")
    ctrl = pid if isinstance(pid, PID) else PID(dt=1.0 if dt is True else float(dt),
                                                **pid_settings(pid))
    blocks = [
        with_sensor_faults(plant, Fs, Dd=Dd, name="plant"),
        observer.to_iosystem(name="uio", residual=residual),
        SensorFaultCompensator(observer.Fs, observer.plant_C, threshold=threshold,
                               residual=residual, enabled=sftc).to_iosystem(
                                   "compensator", dt=dt),
        ctrl.to_iosystem("pid", feedback=int(feedback)),
    ]
    nd = 0 if Dd is None else Dd.shape[1]
    inputs = (["y_r"] + [f"s[{j}]" for j in range(q)] + [f"u[{i}]" for i in range(1, m)]
              + [f"d[{i}]" for i in range(nd)])
    nx = observer.nplant
    outputs = ([f"y[{k}]" for k in range(p)] + [f"ytrue[{k}]" for k in range(p)]
               + [f"yc[{k}]" for k in range(p)] + [f"xhat[{i}]" for i in range(nx)]
               + [f"shat[{j}]" for j in range(observer.nfaults)]
               + [f"r[{k}]" for k in range(p)] + ["alarm", "u[0]"])
    ignore = [f"uio.yhat[{k}]" for k in range(p)]
    return ct.interconnect(blocks, inputs=inputs, outputs=outputs, name=name,
                           ignore_outputs=ignore)
