"""The numpy loop of :func:`sftc.simulate_closed_loop` (internal).

The estimator of the loop (the observer's checks and inputs, the residual and the
switch (56) with its ``hold``), steps 1-6 of :mod:`sftc.simulate` one numpy operation
per signal and step, and the output arrays of both loops.
"""

import numpy as np

from ._closed_loop import BOOLEAN, RECORDABLE, dummies
from ._memo import IdentityCache
from ._validate import check_choice, describe, positive_scalar
from .detection import SensorFaultCompensator

__all__ = ["Estimator", "run_numpy", "outputs", "model_state", "position"]


class Estimator:
    """The observer of the loop, its checks, its inputs and the switch (56)."""

    def __init__(self, observer, loop, threshold, residual, compiled, hold=0):
        self.observer, self.loop = observer, loop
        # an observer with its own operating point takes absolute signals and states
        self.absolute = getattr(observer, "operating_point", None) is not None
        self.Fo, self.nm, self.qo, self.m_obs, self.D_ext = check_observer(
            observer, loop.plant, loop.X, loop.p, loop.m_plant, loop.law.controls,
            self.absolute)
        # the observer reads every plant input (in plant order), or the controlled ones
        # (in the controller's order); nothing to reorder when they are the same
        self.all_inputs = self.m_obs == loop.m_plant and \
            loop.law.controls != tuple(range(loop.m_plant))
        if threshold is None:
            raise ValueError(
                "threshold is required with an observer: the alarm level k of (56), in "
                "the units of y. Choose it above the peak fault-free residual of your loop "
                "(simulate with fault=None and your noise, then take a margin over "
                "max |signals.residual|) and below the smallest fault to compensate")
        if compiled:  # the compensator's checks (same messages); the kernel runs (56)
            self.threshold = positive_scalar("threshold", threshold, allow_zero=True)
            check_choice("residual", residual, ("fault", "paper"))
            self.comp = None
        else:
            self.threshold = threshold
            self.comp = SensorFaultCompensator(self.Fo, observer.plant_C,
                                               threshold=threshold, residual=residual,
                                               hold=hold)

    def exogenous(self, k):
        """The exogenous plant inputs of sample ``k`` (N, len(exo)), less their
        operating point for a deviation-model observer."""
        loop = self.loop
        d = np.reshape(loop.d_at(k), (loop.N, -1))[:, :len(loop.exo)]
        return d if self.absolute or not loop.u_op_exo.any() else d - loop.u_op_exo

    def u(self, u, k):
        """The observer's known input: ``u - u_op`` of the controlled inputs (and the
        exogenous plant inputs, in plant-input order, for an observer on all of them)."""
        loop = self.loop
        u_op = 0.0 if self.absolute else loop.u_op
        uc = u - u_op
        if uc.ndim == 1:
            uc = uc[:, None]
        if not self.all_inputs:
            return uc
        U = np.empty((loop.N, self.m_obs))
        U[:, list(loop.law.controls)] = uc
        U[:, list(loop.exo)] = self.exogenous(k)
        return U

    def y(self, y, k):
        """The observer's measurement: ``y - y_op`` less a known feedthrough."""
        loop = self.loop
        y_obs = y if self.absolute else y - loop.y_op
        if self.D_ext is not None:
            y_obs = y_obs - self.exogenous(k) @ self.D_ext.T
        return y_obs

    def bound(self):
        """The loop's per-sample operations with what is the same every sample looked
        up once: ``(sample, u, advance, n_model)``.

        ``sample(y, Z, k, left)`` gives ``(y_obs, xhat, r, raw_alarm, alarm, yc, left)``:
        :meth:`y`, ``batch_correct`` (19), the compensator's residual, alarm and switch
        and the compensated measurement (56), the same numpy operations as the
        compensator's methods (bitwise the same numbers) without their per-call
        look-ups; ``u(u, k)`` is :meth:`u`; ``advance`` the observer's
        ``batch_advance``, bound once.
        """
        loop, comp = self.loop, self.comp
        correct = self.observer.batch_correct
        y_op, D_ext, exogenous = (None if self.absolute else loop.y_op), self.D_ext, \
            self.exogenous
        fault = comp.residual_kind == "fault"
        n, CT, FoT, nm = comp.n, (comp.C.T if fault else comp.Cbar.T), self.Fo.T, self.nm
        thr, hold, switch, mask = comp.threshold, comp.hold, comp.switch, loop.sftc_mask
        absolute, largest, greater = np.abs, np.maximum.reduce, np.greater  # ndarray.max's
        # one fault channel: F_s s_hat has one product per entry, the same rounding as a
        # broadcast product (a matmul call costs several times more at these sizes)
        Fo_row = self.Fo[:, 0] if self.qo == 1 else None

        def sample(y, Z, k, left):
            y_obs = y if y_op is None else y - y_op
            if D_ext is not None:
                y_obs = y_obs - exogenous(k) @ D_ext.T
            xhat = correct(Z, y_obs)  # (19): xhat_k from y_k
            r = y_obs - (xhat[:, :n] @ CT if fault else xhat @ CT)  # (55) or "fault"
            raw_alarm = greater(largest(absolute(r), axis=1), thr)
            if hold:
                on, left = switch(raw_alarm, left)
                alarm = on & mask
            else:
                alarm = raw_alarm & mask
            shat = xhat[:, nm:]
            corr = shat @ FoT if Fo_row is None else shat * Fo_row
            yc = y - alarm[:, None] * corr  # (56)
            return y_obs, xhat, r, raw_alarm, alarm, yc, left

        u = self.u
        if not self.all_inputs:
            u_op = 0.0 if self.absolute else loop.u_op

            def u(u, k):
                uc = u - u_op
                return uc[:, None] if uc.ndim == 1 else uc
        return sample, u, self.observer.batch_advance, nm

    def start(self, observer_initial, y_first):
        """``batch_start`` from ``observer_initial`` (see :func:`simulate_closed_loop`)."""
        loop, obs, nm, qo = self.loop, self.observer, self.nm, self.qo
        N = loop.N
        y0 = self.y(y_first, 0)
        if isinstance(observer_initial, str):
            if observer_initial == "exact":
                xbar0 = np.zeros((N, nm + qo))
                xbar0[:, :nm] = loop.X if self.absolute else model_state(loop.plant,
                                                                          loop.X, obs)
            elif observer_initial == "zero":
                xbar0 = y0 @ np.asarray(getattr(obs, "H", np.zeros((nm + qo, loop.p)))).T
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
                    + describe(observer_initial)) from None
            if not np.isfinite(xbar0).all():
                raise ValueError("observer_initial must be finite; found non-finite values")
        return obs.batch_start(N, xbar0, y0)


def run_numpy(loop, est, ctrl, Z, y_next, out, keep=frozenset(RECORDABLE)):
    """Steps 1-6 of the module docstring, one numpy operation per signal and step; only
    the signals in ``keep`` are stored (each store of a batch is a strided write of N
    values: a campaign that reads five signals need not pay for eleven)."""
    plant, X, law = loop.plant, loop.X, loop.law
    fb = law.feedback[0] if not law.several else list(law.feedback)
    left = None  # the switch's hold left per run (SensorFaultCompensator.switch)
    (o_x, o_pos, o_meas, o_on, o_xh, o_sh, o_res, o_al, o_comp, o_fb, o_u) = (
        out[name] if name in keep else None
        for name in ("states", "position", "measured", "compensating", "xhat", "shat",
                     "residual", "alarm", "compensated", "feedback", "control"))
    if est is not None:
        sample, obs_u, advance, nm = est.bound()
    for k in range(loop.T):
        y = y_next
        if o_x is not None:
            o_x[:, :, k] = X
        if o_pos is not None:
            o_pos[:, k] = position(plant, X)
        if o_meas is not None:
            o_meas[:, :, k] = y
        if est is not None:
            y_obs, xhat, r, raw_alarm, alarm, yc, left = sample(y, Z, k, left)
            if o_on is not None:
                o_on[:, k] = alarm
            if o_xh is not None:
                o_xh[:, :, k] = xhat[:, :nm]
            if o_sh is not None:
                o_sh[:, :, k] = xhat[:, nm:]
            if o_res is not None:
                o_res[:, :, k] = r
            if o_al is not None:
                o_al[:, k] = raw_alarm
        else:
            yc = y
        if o_comp is not None:
            o_comp[:, :, k] = yc
        if o_fb is not None:
            o_fb[..., k] = yc[:, fb]
        u = ctrl.step(k, loop.R[..., k], yc)
        if o_u is not None:
            o_u[..., k] = u
        if est is not None:
            # the observer's model works in deviations from the operating point u_op
            Z = advance(Z, xhat, y_obs, obs_u(u, k))
        X = loop.step(X, u, k)
        if k + 1 < loop.T:
            y_next = loop.measure(X, k + 1)


def outputs(loop, est, keep, compiled):
    """The output arrays: the recorded ones (both loops write every entry of those) and,
    for the others, dummies that neither loop writes."""
    N, T, p, n, law = loop.N, loop.T, loop.p, loop.plant.nstates, loop.law
    nm, qo = (0, 0) if est is None else (est.nm, est.qo)
    nf, nu = ((), ()) if not law.several else ((len(law.feedback),), (len(law.controls),))
    shapes = dict(position=(N, T), measured=(N, p, T), compensated=(N, p, T),
                  feedback=(N, *nf, T), xhat=(N, nm, T), shat=(N, qo, T),
                  residual=(N, p, T), alarm=(N, T), control=(N, *nu, T),
                  states=(N, n, T), compensating=(N, T))
    out = dummies()
    for name in keep:
        if compiled:
            out[name] = np.empty(shapes[name], bool if name in BOOLEAN else float)
        elif name in BOOLEAN:
            out[name] = np.zeros(shapes[name], bool)
        elif name in ("xhat", "shat", "residual"):
            out[name] = np.full(shapes[name], np.nan)  # NaN without an observer
        else:
            out[name] = np.empty(shapes[name])
    return out


def model_state(plant, X, observer=None):
    # an estimator on a plant model of its own (the nonlinear-plant Kalman filters)
    # maps the plant's states into its coordinates itself
    f = getattr(observer, "model_state", None) or getattr(plant, "model_state", None)
    return X if f is None else f(X)


def position(plant, X):
    f = getattr(plant, "position", None)
    return X[:, 0] if f is None else f(X)


_CHECKED = IdentityCache()


def check_observer(observer, plant, X, p, m_plant, controls=(0,), absolute=False):
    """Sizes of the observer against the plant; returns (Fs, n_model, q, m, D_ext).

    The result depends on the objects and sizes only: it is kept per observer and plant
    (both immutable after construction; the entry keeps them, so their ids are not
    reused while it lives) and the sizes, and a check that raised is made again."""
    Fs = observer.Fs  # an attribute that may be rebound: part of the key
    key = (id(observer), id(plant), id(Fs), X.shape[1], p, m_plant, controls, absolute)
    out = _CHECKED.get(key, observer, plant, Fs)
    if out is None:
        out = _check_observer(observer, plant, X, p, m_plant, controls, absolute)
        _CHECKED.put(key, (observer, plant, Fs), out)
    return out


def _check_observer(observer, plant, X, p, m_plant, controls, absolute):
    Fo = np.asarray(observer.Fs, float)
    if Fo.shape[0] != p:
        raise ValueError(f"observer has {Fo.shape[0]} measurements (rows of observer.Fs); "
                         f"the plant has {p} outputs")
    nm, qo = np.shape(observer.plant_C)[1], Fo.shape[1]
    n_model = X.shape[1] if absolute else np.shape(model_state(plant, X, observer))[1]
    if nm != n_model:
        raise ValueError(f"observer was designed for a model with {nm} states; the plant "
                         f"has {n_model} (model) states")
    m_obs, nc = int(getattr(observer, "ninputs", 1)), len(controls)
    if m_obs not in (nc, m_plant):
        driven = ", ".join(f"u[{i}]" for i in controls)
        raise ValueError(f"observer has {m_obs} known inputs; expected {nc} ({driven}, the "
                         f"controller's) or {m_plant} (all the plant's inputs)")
    D = getattr(getattr(observer, "descriptor", None), "D", None)
    D_ext = None
    if D is not None and np.asarray(D).any():
        D = np.asarray(D, float)
        # the observer's input j: plant input j (all inputs) or controls[j]
        cols = list(controls) if m_obs == m_plant else list(range(nc))
        exo = [i for i in range(m_plant) if i not in controls] if m_obs == m_plant else []
        driven = ", ".join(f"u[{i}]" for i in controls)
        if np.any(D[:, cols] != 0):
            raise ValueError(f"observer's model has a feedthrough D from the controlled "
                             f"input(s) {driven} (an algebraic loop through the controller)")
        D_ext = D[:, exo] if exo else None
    return Fo, nm, qo, m_obs, D_ext
