r"""Discrete PID controller, scalar or vectorised across N runs.

The paper closes the position loop with a PID tuned in Simulink (section 4.3.3,
``K_P = 1.536``, ``K_I = 1.32``, ``K_D = 0.0015``, ``T_s = 1 ms``) acting on the
compensated measurement ``y_ck`` of (56), i.e. on the error (59) ``e_k = y_r - y_ck``.
It does not say which discretisation was used. Here, with ``dt = T_s``:

.. math::

    u_k &= K_p e_k + I_k + D_k \\
    I_k &= I_{k-1} + K_i\,dt\,e_k \qquad \text{(backward Euler, } I_{-1} = 0) \\
    D_k &= K_d (e_k - e_{k-1}) / dt \qquad \text{(backward difference, } e_{-1} = e_0)

so the first step has no derivative kick. With ``derivative="measurement"`` the D term
is ``-K_d (y_k - y_{k-1}) / dt`` (no kick on reference steps either), ``y_{-1} = y_0``.

Departures from Simulink's discrete PID block (the paper's tool): that block defaults to a
forward-Euler integrator and a first-order derivative filter (N = 100); this one uses
backward Euler and an unfiltered difference, the textbook form. The paper gives neither
choice, so neither can be matched exactly.

Output limits and anti-windup: ``u_k`` is saturated to ``output_limits``. With
``anti_windup="clamp"`` (conditional integration) the integral is frozen at a step
where the unsaturated output exceeds a limit and the integral increment pushes further
into it. With ``"backcalc"`` the integral is corrected by ``Kaw dt (u_k - v_k)``, where
``v_k`` is the unsaturated output (back-calculation, Astrom and Hagglund). With
``None`` the integral winds up freely.
"""

import math
import numbers

import numpy as np

from ._validate import check_name, real

__all__ = ["PID", "pid_sequence", "PAPER_GAINS"]

#: the paper's PID gains, section 4.3.3 (Simulink PID tuner, T_s = 1 ms)
PAPER_GAINS = dict(Kp=1.536, Ki=1.32, Kd=0.0015)

_ANTI_WINDUP = ("clamp", "backcalc", None)
_F64 = np.dtype(float)
_ISFINITE = np.isfinite
_DERIVATIVE = ("error", "measurement")


def _limits(output_limits):
    if output_limits is None:
        return None
    try:
        lo, hi = output_limits
    except (TypeError, ValueError):
        raise TypeError(
            "output_limits must be None or a pair (low, high); "
            f"found {output_limits!r}"
        ) from None
    lo = -math.inf if lo is None else real("output_limits[0]", lo)
    hi = math.inf if hi is None else real("output_limits[1]", hi)
    if not lo < hi:
        raise ValueError(f"output_limits must have low < high; found ({lo}, {hi})")
    return (lo, hi)


class PID:
    """Discrete PID with saturation and anti-windup, for 1 or N runs.

    Parameters
    ----------
    Kp, Ki, Kd : float
        Proportional, integral (1/s) and derivative (s) gains, e.g. ``**PAPER_GAINS``.
    dt : float
        Sampling time (s), > 0.
    output_limits : (float or None, float or None), optional
        Saturation ``(low, high)`` of ``u``; ``None`` on a side for no limit.
    anti_windup : {"clamp", "backcalc", None}
        Anti-windup scheme, used only with ``output_limits``: conditional integration
        (default), back-calculation, or none.
    Kaw : float, optional
        Back-calculation gain (1/s), only with ``anti_windup="backcalc"``; default
        ``Ki / Kp`` (tracking time constant equal to the integral time). It must satisfy
        ``0 < Kaw dt < 2`` for the correction to converge.
    derivative : {"error", "measurement"}
        Differentiate the error (default, as the paper's loop) or minus the measurement.
    n_runs : int, optional
        If given, the controller steps N independent runs at once: its state is an
        array of shape (N,) and :meth:`step` returns shape (N,).

    Attributes
    ----------
    integral : float or numpy.ndarray
        Integral state ``I_k`` after the last step.
    output : float or numpy.ndarray or None
        Last output ``u_k`` (``None`` before the first step).
    n_steps : int
        Steps taken since construction or :meth:`reset`.

    See Also
    --------
    simulate_closed_loop : The PID in the fault-tolerant loop.

    Notes
    -----
    See the module docstring for the difference equations. Without saturation
    ``u_k = Kp e_k + I_k + D_k``; with ``"clamp"`` or no anti-windup,
    ``u_k = sat(Kp e_k + I_k + D_k)``; with ``"backcalc"``, ``u_k = sat(v_k)`` where
    ``v_k = Kp e_k + I_{k-1} + Ki dt e_k + D_k``, then
    ``I_k = I_{k-1} + Ki dt e_k + Kaw dt (u_k - v_k)``. While saturated with a constant
    error the back-calculated integral converges geometrically (ratio ``1 - Kaw dt``) to
    the value where ``v - u = Ki e / Kaw``.

    The paper's loop applies the PID to ``e_k = y_r - y_ck``, eq (59), with ``y_ck``
    from (56).

    Examples
    --------
    >>> pid = PID(2.0, 10.0, 0.1, dt=0.1)
    >>> [round(pid.step(r, 0.0), 6) for r in (1.0, 0.5, -0.5, 0.0)]
    [3.0, 2.0, -1.0, 1.5]
    >>> batch = PID(**PAPER_GAINS, dt=1e-3, n_runs=3)
    >>> batch.step(1.5, [1.0, 1.5, 2.0]).round(4).tolist()
    [0.7687, 0.0, -0.7687]
    """

    def __init__(
        self,
        Kp,
        Ki,
        Kd,
        dt,
        *,
        output_limits=None,
        anti_windup="clamp",
        Kaw=None,
        derivative="error",
        n_runs=None,
    ):
        self.Kp = real("Kp", Kp)
        self.Ki = real("Ki", Ki)
        self.Kd = real("Kd", Kd)
        self.dt = real("dt", dt, positive=True)
        self.output_limits = _limits(output_limits)
        if anti_windup not in _ANTI_WINDUP:
            raise ValueError(
                f"anti_windup must be one of {', '.join(map(repr, _ANTI_WINDUP))}; "
                f"found {anti_windup!r}"
            )
        self.anti_windup = anti_windup
        if anti_windup == "backcalc":
            if Kaw is None:
                if self.Kp == 0 or self.Ki == 0:
                    raise ValueError(
                        "Kaw must be given for anti_windup='backcalc' when Kp or Ki is 0 "
                        f"(default Ki/Kp undefined); found Kp={self.Kp}, Ki={self.Ki}"
                    )
                Kaw = abs(self.Ki / self.Kp)
            Kaw = real("Kaw", Kaw, positive=True)
            if not Kaw * self.dt < 2:
                raise ValueError(
                    f"Kaw * dt must be in (0, 2) for back-calculation to converge; "
                    f"found Kaw * dt = {Kaw * self.dt}"
                )
        elif Kaw is not None:
            raise ValueError(
                f"Kaw is used only with anti_windup='backcalc'; found Kaw={Kaw!r} with "
                f"anti_windup={anti_windup!r}"
            )
        self.Kaw = Kaw
        if derivative not in _DERIVATIVE:
            raise ValueError(
                f"derivative must be one of {', '.join(map(repr, _DERIVATIVE))}; "
                f"found {derivative!r}"
            )
        self.derivative = derivative
        if n_runs is not None:
            if type(n_runs) is not int and (isinstance(n_runs, bool) or
                                            not isinstance(n_runs, numbers.Integral)):
                raise TypeError(
                    f"n_runs must be a positive int or None; found {type(n_runs).__name__}"
                )
            if n_runs < 1:
                raise ValueError(f"n_runs must be a positive int; found {n_runs}")
            n_runs = int(n_runs)
        self.n_runs = n_runs
        self.reset()

    def __repr__(self):
        return (
            f"PID(Kp={self.Kp}, Ki={self.Ki}, Kd={self.Kd}, dt={self.dt}, "
            f"output_limits={self.output_limits}, anti_windup={self.anti_windup!r}, "
            f"Kaw={self.Kaw}, derivative={self.derivative!r}, n_runs={self.n_runs})"
        )

    @property
    def _shape(self):
        return () if self.n_runs is None else (self.n_runs,)

    def _out(self, arr):
        return float(arr) if self.n_runs is None else arr.copy()

    def reset(self):
        """Clear the state: zero integral, no previous error.

        Examples
        --------
        >>> pid = PID(1.0, 1.0, 0.0, dt=1.0)
        >>> pid.step(1.0, 0.0), pid.step(1.0, 0.0)
        (2.0, 3.0)
        >>> pid.reset(); pid.step(1.0, 0.0)
        2.0
        """
        self._I = np.zeros(self._shape)
        self._e_prev = None
        self._y_prev = None
        self._u = None
        self.n_steps = 0

    @property
    def integral(self):
        """Integral state ``I_k`` (float, or array of shape (N,)).

        Examples
        --------
        >>> pid = PID(0.0, 2.0, 0.0, dt=0.5)
        >>> pid.step(1.0, 0.0), pid.integral
        (1.0, 1.0)
        """
        return self._out(self._I)

    @property
    def output(self):
        """Last output ``u_k``, or ``None`` before the first step.

        Examples
        --------
        >>> pid = PID(1.0, 0.0, 0.0, dt=1.0)
        >>> pid.output is None, pid.step(2.0, 0.5), pid.output
        (True, 1.5, 1.5)
        """
        return None if self._u is None else self._out(self._u)

    def _signal(self, name, value):
        # the per-step path of a batch loop: a finite float64 array of one value per
        # run, returned as a copy as below; anything else takes the checks (a finite-sum
        # test would be cheaper but warns on overflow and infinities)
        n = self.n_runs
        if (n is not None and type(value) is np.ndarray and value.dtype == _F64
                and value.shape == (n,) and _ISFINITE(value).all()):
            return value.copy()
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(
                f"{name} must be a real number or array; found {type(value).__name__}"
            ) from None
        if self.n_runs is None:
            if arr.ndim != 0:
                raise ValueError(
                    f"{name} must be a scalar for a single-run PID (n_runs=None); "
                    f"found shape {arr.shape}"
                )
        else:
            if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] not in (1, self.n_runs)):
                raise ValueError(
                    f"{name} must be a scalar or have shape ({self.n_runs},); "
                    f"found shape {arr.shape}"
                )
            arr = np.broadcast_to(arr, self._shape).astype(float)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite; found {arr}")
        return arr

    def _law(self, e, y, I, e_prev, y_prev):
        """The control law: ``(u_k, I_k)`` from the error, measurement and past state."""
        p_term = self.Kp * e
        if self.derivative == "error":
            d_term = self.Kd * (e - e_prev) / self.dt
        else:
            d_term = -self.Kd * (y - y_prev) / self.dt
        increment = self.Ki * self.dt * e  # backward Euler: I_k includes e_k
        i_cand = I + increment
        v = p_term + i_cand + d_term
        if self.output_limits is None:
            return v, i_cand
        lo, hi = self.output_limits
        if self.anti_windup is None:
            return np.clip(v, lo, hi), i_cand
        if self.anti_windup == "clamp":
            # conditional integration: freeze I when it would push u further out
            freeze = ((v > hi) & (increment > 0)) | ((v < lo) & (increment < 0))
            i_new = np.where(freeze, I, i_cand)
            return np.clip(p_term + i_new + d_term, lo, hi), i_new
        u = np.clip(v, lo, hi)  # "backcalc"
        return u, i_cand + self.Kaw * self.dt * (u - v)

    def to_iosystem(self, name="pid", feedback=0, inputs=None, outputs=None):
        """The controller as a discrete ``control.NonlinearIOSystem``.

        Inputs ``y_r`` (reference) and ``yc[feedback]`` (the compensated measurement
        of :meth:`sftc.SensorFaultCompensator.to_iosystem`), output ``u[0]`` (the plant's
        first input): the names of every sftc block, so that ``control.interconnect``
        connects them. States ``I`` (integral), ``e_prev``, ``y_prev`` and ``started``
        (0 before the first sample, which implements ``e_{-1} = e_0``). Same law as
        :meth:`step`.

        Parameters
        ----------
        name : str
        feedback : int
            Which compensated measurement ``yc[k]`` is fed back.
        inputs : tuple of str, optional
            Other names for (reference, measurement), e.g. ``("r", "y")``.
        outputs : str, optional
            Another name for the output.

        Examples
        --------
        >>> import numpy as np, control as ct
        >>> pid = PID(1.0, 1.0, 0.0, dt=1.0)
        >>> io = pid.to_iosystem()
        >>> io.input_labels, io.output_labels
        (['y_r', 'yc[0]'], ['u[0]'])
        >>> resp = ct.input_output_response(io, np.arange(3.0), np.vstack([np.ones(3), np.zeros(3)]))
        >>> np.ravel(resp.outputs).round(6).tolist()
        [2.0, 3.0, 4.0]
        """
        import control as ct

        check_name(name, allow_none=False)

        def parts(x, uin):
            r, y = float(uin[0]), float(uin[1])
            e = r - y
            started = x[3] > 0.5
            e_prev = x[1] if started else e
            y_prev = x[2] if started else y
            u, i_new = self._law(e, y, x[0], e_prev, y_prev)
            return float(u), float(i_new), e, y

        def updfcn(t, x, uin, params):
            u, i_new, e, y = parts(x, uin)
            return np.array([i_new, e, y, 1.0])

        def outfcn(t, x, uin, params):
            return np.array([parts(x, uin)[0]])

        if inputs is None:
            if isinstance(feedback, bool) or not isinstance(feedback, numbers.Integral) \
                    or feedback < 0:
                raise ValueError(f"feedback must be a non-negative int; found {feedback!r}")
            inputs = ["y_r", f"yc[{int(feedback)}]"]
        elif len(inputs) != 2 or not all(isinstance(s, str) for s in inputs):
            raise ValueError(f"inputs must be two names (reference, measurement); found "
                             f"{inputs!r}")
        outputs = "u[0]" if outputs is None else outputs
        if not isinstance(outputs, str):
            raise ValueError(f"outputs must be a name; found {outputs!r}")
        return ct.nlsys(updfcn, outfcn, dt=self.dt, name=name, inputs=list(inputs),
                        outputs=[outputs], states=["I", "e_prev", "y_prev", "started"])

    def step(self, reference, measurement):
        """Advance one sample and return the control ``u_k``.

        Parameters
        ----------
        reference : float or array_like, shape (N,)
            Reference ``y_r`` at this step (a scalar is broadcast across runs).
        measurement : float or array_like, shape (N,)
            Measurement fed back, e.g. ``y_ck`` of (56).

        Returns
        -------
        float or numpy.ndarray
            ``u_k``; shape (N,) when ``n_runs`` is set.

        Raises
        ------
        ValueError
            If an input has the wrong shape or is not finite.

        Examples
        --------
        >>> pid = PID(1.0, 0.0, 0.0, dt=1.0, output_limits=(-1.0, 1.0))
        >>> pid.step(5.0, 0.0)
        1.0
        """
        r = self._signal("reference", reference)
        y = self._signal("measurement", measurement)
        e = r - y  # (59) when y is y_ck
        if self._e_prev is None:  # e_{-1} = e_0, y_{-1} = y_0: no derivative kick
            self._e_prev, self._y_prev = e, y
        u, i_new = self._law(e, y, self._I, self._e_prev, self._y_prev)
        if self.n_runs is not None and type(u) is np.ndarray and type(i_new) is np.ndarray:
            # a batch: the law returned float arrays of shape (N,) already
            self._I, self._u = i_new, u
        else:
            self._I = np.asarray(i_new, dtype=float).reshape(self._shape)
            self._u = np.asarray(u, dtype=float).reshape(self._shape)
        self._e_prev, self._y_prev = e, y
        self.n_steps += 1
        return self._out(self._u)


def pid_sequence(
    Kp, Ki, Kd, dt, error, *, output_limits=None, anti_windup="clamp", Kaw=None
):
    """Return the PID output for a whole error record.

    Parameters
    ----------
    Kp, Ki, Kd, dt : float
        Gains and sampling time, as in :class:`PID`.
    error : array_like, shape (T,) or (N, T)
        Error record ``e_k``, time last (a batch of N runs is allowed).
    output_limits, anti_windup, Kaw
        As in :class:`PID`. Without ``output_limits`` the result is computed in closed
        form (cumulative sum and difference); with them, by stepping a vectorised
        :class:`PID`.

    Returns
    -------
    numpy.ndarray
        ``u``, same shape as ``error``.

    Examples
    --------
    >>> pid_sequence(2.0, 10.0, 0.1, 0.1, [1.0, 0.5, -0.5, 0.0]).round(6).tolist()
    [3.0, 2.0, -1.0, 1.5]
    """
    try:
        e = np.asarray(error, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"error must be an array of numbers; found {type(error).__name__}"
        ) from None
    if e.ndim not in (1, 2) or e.shape[-1] == 0:
        raise ValueError(f"error must have shape (T,) or (N, T) with T > 0; found {e.shape}")
    if not np.all(np.isfinite(e)):
        raise ValueError("error must be finite; found non-finite entries")
    # the constructor validates the gains and options
    pid = PID(
        Kp,
        Ki,
        Kd,
        dt,
        output_limits=output_limits,
        anti_windup=anti_windup,
        Kaw=Kaw,
        n_runs=None if e.ndim == 1 else e.shape[0],
    )
    if pid.output_limits is None:
        integral = pid.Ki * pid.dt * np.cumsum(e, axis=-1)
        derivative = pid.Kd * np.diff(e, axis=-1, prepend=e[..., :1]) / pid.dt
        return pid.Kp * e + integral + derivative
    out = np.empty_like(e)
    for k in range(e.shape[-1]):
        out[..., k] = pid.step(e[..., k], 0.0)
    return out
