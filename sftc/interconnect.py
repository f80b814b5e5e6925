"""The fault-tolerant loop as one python-control system, blocks connected by name.

Every sftc I/O system uses one naming convention, so that ``control.interconnect``
connects plant, faulty sensors, observer, compensator and PID by name alone:

=====================  ==========================================================
signal                 produced by -> read by
=====================  ==========================================================
``u[i]``               controller (``u[0]`` for one PID; ``control_inputs``) and
                       the outside (the others) -> plant, observer
``s[j]``               the outside (the sensor fault) -> :func:`with_sensor_faults`
``y[k]``               :func:`with_sensor_faults` (measurement ``C x + D u + Fs s``)
                       -> observer, compensator
``ytrue[k]``           :func:`with_sensor_faults` (fault-free output ``C x + D u``)
``xhat[i]``,           :meth:`sftc.UnknownInputObserver.to_iosystem` (estimates (19))
``shat[j]``            -> compensator
``yhat[k]``, ``r[k]``  observer (output estimate, residual)
``yc[k]``, ``alarm``   :meth:`sftc.SensorFaultCompensator.to_iosystem` (56) -> PID
``y_r``, ``y_r[i]``    the outside (reference; one per loop for several) -> the
                       controller (:meth:`sftc.PID.to_iosystem`)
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
                     feedback=None, Dd=None, sftc=True, name="ftc", control_inputs=None,
                     hold=0):
    """The whole fault-tolerant loop as one ``control.InterconnectedSystem``.

    Plant with faulty sensors (:func:`with_sensor_faults`), observer (19), residual and
    compensation (56), the controller on ``yc[feedback]``: the loop of
    :func:`sftc.simulate_closed_loop`, connected by signal name.

    Parameters
    ----------
    plant : control.StateSpace or control.NonlinearIOSystem
        Discrete-time plant; the controller drives the inputs ``control_inputs``
        (default ``u[0]`` for one PID); the other inputs are inputs of the loop.
    observer : UnknownInputObserver or LipschitzUIO
        Designed for this plant (same dt, measurements and states; no feedthrough D),
        on the controlled inputs (in ``control_inputs`` order) or on all the plant's.
    pid : dict, PID, list of dict or PID, control.StateSpace or NonlinearIOSystem
        One PID (gains, built at the plant's dt, or a :class:`~sftc.PID`), a list of
        PIDs (loop i: reference ``y_r[i]``, measurement ``yc[feedback[i]]``, output
        ``u[control_inputs[i]]``), or a discrete controller whose inputs are the
        references then ``yc[feedback[j]]`` and whose outputs are the controlled inputs
        (see :func:`sftc.simulate_closed_loop`).
    Fs : array_like, optional
        How the (true) fault enters the measurement (default the observer's).
    threshold : float
        Threshold of (56), in the units of y (required; see
        :func:`sftc.simulate_closed_loop`).
    residual : {"fault", "paper"}
        Residual driving the switch, also the loop's output ``r[k]``.
    feedback : int or list of int, optional
        Measurement fed back to the PID (default 0), one per PID of a list (default
        ``range(len(pid))``), or the measurements a controller reads (default all).
    Dd : array_like, optional
        Disturbance matrix of a ``StateSpace`` plant (loop inputs ``d[i]``).
    sftc : bool
        Compensation on (True) or off (alarm and residual still computed).
    name : str
    control_inputs : int or list of int, optional
        The plant inputs the controller drives (as in
        :func:`sftc.simulate_closed_loop`).
    hold : int
        Samples that compensation stays on after the last alarm (default 0).

    Returns
    -------
    control.InterconnectedSystem
        Inputs ``y_r`` (one PID) or ``y_r[i]`` (several loops, a controller), ``s[j]``,
        then the plant inputs no loop drives ``u[i]`` and ``d[i]`` where the plant has
        them; outputs ``y[k]``, ``ytrue[k]``, ``yc[k]``, ``xhat[i]``, ``shat[j]``,
        ``r[k]``, ``alarm``, then the controlled inputs ``u[i]``; states: the plant's,
        the observer's ``z[i]``, the compensator's ``hold_left`` (with ``hold > 0``),
        the controller's. The observer starts at ``z_0 = xbar_0 - H y_0``; all zero for
        a loop at rest without fault.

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

    from ._controllers import controller_law
    from ._loop import check_timing
    from .detection import SensorFaultCompensator
    from .observer import UnknownInputObserver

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
    law = controller_law(pid, feedback, control_inputs, m, p)
    nc = len(law.controls)
    if observer.ncontrols not in (nc, m):
        raise ValueError(f"observer has {observer.ncontrols} known inputs; expected {nc} "
                         f"({', '.join(law.labels()[1])}, the controller's) or {m} (all the "
                         "plant's inputs)")
    if np.any(observer.descriptor.D != 0):
        raise ValueError("observer's model has a feedthrough D; ftc_interconnect needs D = 0 "
                         "(use sftc.simulate_closed_loop, which handles D from the inputs no "
                         "loop drives)")
    uio = observer.to_iosystem(name="uio", residual=residual)
    if observer.ncontrols != m:  # designed on the controlled inputs, in the loop's order
        uio.set_inputs([f"y[{k}]" for k in range(p)] + law.labels()[1])
    blocks = [
        with_sensor_faults(plant, Fs, Dd=Dd, name="plant"), uio,
        SensorFaultCompensator(observer.Fs, observer.plant_C, threshold=threshold,
                               residual=residual, enabled=sftc, hold=hold).to_iosystem(
                                   "compensator", dt=dt),
    ] + _controller_blocks(law, pid, 1.0 if dt is True else float(dt))
    nd = 0 if Dd is None else Dd.shape[1]
    refs, controlled = law.labels()
    inputs = (refs + [f"s[{j}]" for j in range(q)]
              + [f"u[{i}]" for i in range(m) if i not in law.controls]
              + [f"d[{i}]" for i in range(nd)])
    nx = observer.nplant
    outputs = ([f"y[{k}]" for k in range(p)] + [f"ytrue[{k}]" for k in range(p)]
               + [f"yc[{k}]" for k in range(p)] + [f"xhat[{i}]" for i in range(nx)]
               + [f"shat[{j}]" for j in range(observer.nfaults)]
               + [f"r[{k}]" for k in range(p)] + ["alarm"] + controlled)
    ignore = [f"uio.yhat[{k}]" for k in range(p)]
    return ct.interconnect(blocks, inputs=inputs, outputs=outputs, name=name,
                           ignore_outputs=ignore)


def _controller_blocks(law, pid, dt):
    """The controller of ``law`` as I/O systems named by the sftc convention: one per
    PID (``pid`` for one, ``pid0``, ``pid1``, ... for a list), or the system relabelled
    (``controller``)."""
    from .pid import PID

    refs, controlled = law.labels()
    if law.kind == "system":
        K = law.system.copy(name="controller")
        K.set_inputs(refs + [f"yc[{k}]" for k in law.feedback])
        K.set_outputs(controlled)
        return [K]
    given = [pid] if law.kind == "pid" else list(pid)
    blocks = []
    for i, (c, settings) in enumerate(zip(given, law.settings)):
        ctrl = c if isinstance(c, PID) else PID(dt=dt, **settings)
        blocks.append(ctrl.to_iosystem("pid" if law.kind == "pid" else f"pid{i}",
                                       inputs=(refs[i], f"yc[{law.feedback[i]}]"),
                                       outputs=controlled[i]))
    return blocks
