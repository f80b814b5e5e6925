"""The physical MMP model, eqs (1)-(11): right-hand side, valve flows, Jacobian.

Part of :mod:`sftc.plants.mmp` (see its docstring for the conventions and the
departures from the paper), which re-exports the public names.
"""

import math

import numpy as np

from ..._validate import check_name
from ._numerics import _FD_FLOOR, _SQRT_2E
from ._parameters import INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES, _check_params


# ---------------------------------------------------------------------------------------
# Physical model, eqs (1)-(11)
# ---------------------------------------------------------------------------------------


def _valve_flows_stacked(P, p):
    """Valve flows for both lines at once; P = (P_h, P_r) stacked on axis 0.

    Returns ``Q_cv = (Q_1v, Q_2v)`` (into the lines) and ``Q_rv = (Q_3v, Q_4v)``
    (out of the lines), each stacked the same way.
    """
    # (10), check valves v1 (reservoir -> head line, pilot from the rod line) and v2
    # (reservoir -> rod line, pilot from the head line):
    #   p_1 = P_res - P_h,  p_1e = p_1 + k_pv max(P_r - P_res, 0)   (paper: k_pv P_r - P_h)
    # The pilot piston can only push the valve open: below the reservoir pressure the
    # pilot line exerts no force (without the clamp a sub-reservoir pilot would hold a
    # sucking valve shut and let both chambers fall towards the cavitation floor).
    p_in = p.P_res - P
    p_e = p_in + p.k_pv * np.maximum(P[::-1] - p.P_res, 0.0)
    # opening area: A_leak below p_crack, A_max above p_max, linear in between
    s = np.minimum(np.maximum((p_e - p.p_crack) * (1.0 / (p.p_max - p.p_crack)), 0.0), 1.0)
    A_cv = p.A_leak_cv + (p.A_max_cv - p.A_leak_cv) * s
    # Q = C_d A sqrt(2/rho) p / (p^2 + p_crack^2)^(1/4): smooth and odd in p
    Q_cv = (p.C_d_cv * math.sqrt(2.0 / p.rho)) * A_cv * p_in / np.sqrt(
        np.sqrt(p_in * p_in + p.p_crack * p.p_crack)
    )
    # (11), relief valves v3 (head line -> reservoir) and v4 (rod line -> reservoir):
    #   p_3 = P_h - P_res, opening at p_set, fully open at p_set + p_reg.
    # Departure: (11) puts p_3 / (...)^(1/4) under the square root (negative for
    # p_3 < 0); (10)'s form is used instead.
    p_out = -p_in
    s = np.minimum(np.maximum((p_out - p.p_set) * (1.0 / p.p_reg), 0.0), 1.0)
    A_rv = p.A_leak_rv + (p.A_max_rv - p.A_leak_rv) * s
    # p_3cr = (p_avg + P_atm)(1 - B_lam), p_avg the mean gauge pressure of the two
    # ports (Simscape's reading of the paper's "P_3/2"); floored smoothly at about
    # 0.1 P_atm (1 - B_lam) so that it never vanishes
    a = 0.5 * (P + p.P_res) + p.P_atm
    floor = 0.1 * p.P_atm
    p_cr = (0.5 * (1.0 - p.B_lam)) * (a + np.sqrt(a * a + floor * floor))
    Q_rv = (p.C_d_rv * math.sqrt(2.0 / p.rho)) * A_rv * p_out / np.sqrt(
        np.sqrt(p_out * p_out + p_cr * p_cr)
    )
    return Q_cv, Q_rv


def _valve_flows(P_h, P_r, p):
    P_h, P_r = np.broadcast_arrays(np.asarray(P_h, dtype=float),
                                   np.asarray(P_r, dtype=float))
    Q_cv, Q_rv = _valve_flows_stacked(np.stack([P_h, P_r]), p)
    return Q_cv[0], Q_cv[1], Q_rv[0], Q_rv[1]


def _floored(P, p):
    """The pressures acting on the piston and the valves (gauge): the chamber pressure
    states floored smoothly (C1) at the vapour pressure.

    With ``z = P + P_atm - P_vap`` (the state's margin above the vapour pressure) and
    ``w = p_cav``: ``P_vap - P_atm + m(z)``, ``m(z) = z`` for ``z >= w``,
    ``(z + w)^2 / (4 w)`` for ``|z| < w``, 0 for ``z <= -w``; exactly ``P`` for
    ``z >= w`` (see the package docstring).
    """
    w = p.p_cav
    z = P + (p.P_atm - p.P_vap)
    q = np.maximum(z + w, 0.0)
    return np.where(z >= w, P, (p.P_vap - p.P_atm) + q * q * (0.25 / w))


def _unfloored(P, p):
    """A pressure state whose floored pressure is ``P`` (the inverse of :func:`_floored`
    above the floor; ``P`` itself above the transition)."""
    w = p.p_cav
    f = np.maximum(P - (p.P_vap - p.P_atm), 0.0)  # m(z)
    return np.where(f >= w, P, 2.0 * np.sqrt(w * f) - w - (p.P_atm - p.P_vap))


def _stop_force(x_p, v_p, p):
    """Force of the end stops on the piston [N] (positive: extending).

    ``F = K_stop (r(x_min - x_p) - r(x_p - x_max)) - B_stop v_p (r'(x_p - x_max) +
    r'(x_min - x_p))``, ``r(e) = e^2 / (2 delta)`` on ``[0, delta]``, ``e - delta/2``
    beyond, 0 for ``e <= 0`` (``delta = delta_stop``): C1 in the position, exactly 0
    between the stops.
    """
    e = p.delta_stop
    inv = 1.0 / e
    a = np.minimum(np.maximum((p.x_min - x_p) * inv, 0.0), 1.0)  # r' at the retraction stop
    b = np.minimum(np.maximum((x_p - p.x_max) * inv, 0.0), 1.0)  # r' at the extension stop
    ra = np.where(a < 1.0, (0.5 * e) * a * a, (p.x_min - x_p) - 0.5 * e)
    rb = np.where(b < 1.0, (0.5 * e) * b * b, (x_p - p.x_max) - 0.5 * e)
    return p.K_stop * (ra - rb) - p.B_stop * v_p * (a + b)


def _rhs(x, omega, d, p):
    """Right-hand side without argument checks; x (..., 4), omega and d broadcast."""
    x_p = x[..., 0]
    v_p = x[..., 1]
    # the pressures acting, (P_h, P_r) stacked on axis 0 (x is (4,) or (N, 4)): the
    # states floored at the vapour pressure (departure: cavitation, not in the paper)
    P = _floored(x[..., 2:].T, p)
    P_h = P[0]
    P_r = P[1]
    # (2) spring, (3) Stribeck friction
    s = v_p * (1.0 / p.v_st)
    F_frc = (_SQRT_2E * (p.F_brk - p.F_C)) * np.exp(-s * s) * s + p.F_C * np.tanh(s)
    out = np.empty(x.shape)  # callers pass omega, d of shape () or x.shape[:-1]
    out[..., 0] = v_p
    # (1): m_p a + B_v v + K_sp x + F_frc + d = A_h P_h - A_r P_r, plus the force of
    # the end stops (departure: the paper has none)
    out[..., 1] = (p.A_h * P_h - p.A_r * P_r - p.B_v * v_p - p.K_sp * x_p - F_frc - d
                   + _stop_force(x_p, v_p, p)) * (1.0 / p.m_p)
    # (9) pump flow at the saturated speed; (6) internal leakage, head -> rod
    Q_pump = p.D_p * np.minimum(np.maximum(omega, -p.omega_max), p.omega_max)
    Q_i = p.C_leak * (P_h - P_r)
    Q_cv, Q_rv = _valve_flows_stacked(P, p)
    Q_valves = Q_cv - Q_rv
    # Delta_1 = beta_e / V_h, Delta_2 = beta_e / V_r of (4)-(5); the volumes are
    # floored smoothly at V_min (departure: keeps Delta finite outside the stroke)
    u_h = p.V_ch - p.V_min + p.A_h * x_p
    u_r = p.V_cr - p.V_min - p.A_r * x_p
    vm2 = p.V_min * p.V_min
    V_h = p.V_min + 0.5 * (u_h + np.sqrt(u_h * u_h + vm2))
    V_r = p.V_min + 0.5 * (u_r + np.sqrt(u_r * u_r + vm2))
    # (4) with (7): Q_h = Q_pump + Q_1v - Q_3v;  (5) with (8): Q_r = -Q_pump + Q_2v - Q_4v
    out[..., 2] = p.beta_e * (Q_pump + Q_valves[0] - Q_i - p.A_h * v_p) / V_h
    out[..., 3] = p.beta_e * (Q_valves[1] - Q_pump + Q_i + p.A_r * v_p) / V_r
    return out


def _as_states(x, name="x"):
    """Return x as a finite float array of shape (4,) or (N, 4)."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be an array of numbers; found {type(x).__name__}"
        ) from None
    if arr.ndim not in (1, 2) or arr.shape[-1] != 4 or arr.shape[0] == 0:
        raise ValueError(
            f"{name} must have shape (4,) or (N, 4) (states x_p, v_p, P_h, P_r); "
            f"found shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; found non-finite entries")
    return arr


def _numbers(value, name, unit=""):
    """Return ``value`` as a float array; TypeError naming ``name`` if it is not numbers."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a number or an array of numbers{unit}; "
            f"found {type(value).__name__}"
        ) from None


def _as_pressure(value, name):
    """Return a pressure [Pa] (a number or an array) as a finite float array."""
    arr = _numbers(value, name, " [Pa]")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; found non-finite entries")
    return arr


def _as_inputs(value, name, x):
    """Return an input as a float array of shape () (1-D x) or (N,) (2-D x)."""
    arr = _numbers(value, name)
    if x.ndim == 1:
        if arr.ndim != 0:
            raise ValueError(
                f"{name} must be a scalar when x has shape (4,); found shape {arr.shape}"
            )
    else:
        n = x.shape[0]
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        elif arr.shape != (n,):
            raise ValueError(
                f"{name} must be a scalar or have shape ({n},) to match x; "
                f"found shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; found {arr!r}")
    return arr


def mmp_valve_flows(P_h, P_r, params=None):
    """Flows of the four valves at chamber pressures P_h, P_r, (10)-(11).

    Parameters
    ----------
    P_h, P_r : float or array_like
        Gauge pressures of the head and rod chamber lines [Pa], as they act (the
        floored pressures of :func:`mmp_chamber_pressures`); broadcast together.
    params : MMPParameters, optional
        Defaults to ``MMPParameters()``.

    Returns
    -------
    Q_1v, Q_2v : ndarray
        Check-valve flows into the head and rod lines from the reservoir [m^3/s],
        (10). Positive when a line is fed, negative when it discharges through
        a piloted-open valve.
    Q_3v, Q_4v : ndarray
        Relief-valve flows out of the head and rod lines to the reservoir
        [m^3/s], (11).

    Notes
    -----
    .. math::

        Q = C_d A(p_e) \\sqrt{2/\\rho}\\, \\frac{p}{(p^2 + p_{cr}^2)^{1/4}}

    with the opening area ``A`` piecewise linear in the control pressure
    ``p_e`` (``A_leak`` below the opening pressure, ``A_max`` when fully open).
    Check valves: ``p_1 = P_res - P_h``, ``p_1e = p_1 + k_pv max(P_r - P_res, 0)``,
    ``p_cr = p_crack`` (as printed in (10)). Relief valves: ``p_3 = P_h - P_res``,
    opening at ``p_set``, fully open at ``p_set + p_reg``,
    ``p_3cr = (p_avg + P_atm)(1 - B_lam)``. (11)'s misplaced square root is not
    reproduced.

    Examples
    --------
    >>> Q1, Q2, Q3, Q4 = mmp_valve_flows(-1e5, 0.0)   # head line sucked below tank
    >>> bool(Q1 > 1e-5), bool(abs(Q3) < 1e-9)
    (True, True)
    """
    p = _check_params(params)
    P_h, P_r = _as_pressure(P_h, "P_h"), _as_pressure(P_r, "P_r")
    try:
        np.broadcast_shapes(P_h.shape, P_r.shape)
    except ValueError:
        raise ValueError(f"P_h and P_r must have broadcastable shapes; found {P_h.shape} "
                         f"and {P_r.shape}") from None
    Q1, Q2, Q3, Q4 = _valve_flows(P_h, P_r, p)
    return tuple(np.broadcast_arrays(Q1, Q2, Q3, Q4))


def mmp_chamber_pressures(x, params=None):
    r"""Chamber pressures acting on the piston and the valves, at states ``x``.

    The pressure states ``P_h``, ``P_r`` floored smoothly at the oil's vapour pressure
    (cavitation): equal to the states above ``P_vap + p_cav`` absolute, never below
    :attr:`MMPParameters.pressure_floor` (gauge). Below the floor a state measures the
    vapour volume of its chamber, ``V_vap ~ V (P_floor - P) / beta_e``.

    Parameters
    ----------
    x : array_like, shape (4,) or (N, 4)
        States ``x_p, v_p, P_h, P_r``.
    params : MMPParameters, optional
        Defaults to ``MMPParameters()``.

    Returns
    -------
    ndarray, shape (2,) or (N, 2)
        Gauge pressures ``(P_h, P_r)`` [Pa].

    Notes
    -----
    With ``z = P + P_atm - P_vap`` and ``w = p_cav``:

    .. math::

        P_{act} = P_{vap} - P_{atm} + m(z), \qquad
        m(z) = \begin{cases} z & z \ge w \\ (z + w)^2 / (4 w) & |z| < w \\
        0 & z \le -w \end{cases}

    continuously differentiable (for Newton), exactly the state above the
    transition, so that the model is (1)-(11) unchanged wherever the absolute
    pressure stays above ``P_vap + p_cav``.

    Examples
    --------
    >>> from sftc.plants.mmp import MMPParameters
    >>> p = MMPParameters()
    >>> mmp_chamber_pressures([0.0, 0.0, 2e5, -5e5]).tolist()   # rod side cavitates
    [200000.0, -100325.0]
    >>> bool(mmp_chamber_pressures([0.0, 0.0, 0.0, -1e5])[1] > p.pressure_floor)
    True
    """
    p = _check_params(params)
    x = _as_states(x)
    return _floored(x[..., 2:], p)


def _measured(x, p):
    """The signals of OUTPUT_NAMES at states x (..., 4): the states with the pressures
    acting (floored) in place of the pressure states."""
    out = np.array(x, dtype=float)
    out[..., 2:] = _floored(out[..., 2:], p)
    return out


def mmp_rhs(x, omega, d=0.0, params=None):
    """Right-hand side dx/dt of the physical model, eqs (1)-(11).

    Vectorised across runs: this is what the fast simulator integrates.

    Parameters
    ----------
    x : array_like, shape (4,) or (N, 4)
        States ``x_p`` [m], ``v_p`` [m/s], ``P_h`` [Pa], ``P_r`` [Pa] (gauge; the
        pressure states, see :func:`mmp_chamber_pressures`).
    omega : float or array_like, shape () or (N,)
        Pump speed [rad/s]; saturated at ``+-params.omega_max``.
    d : float or array_like, shape () or (N,)
        Disturbance (load) force [N], opposing extension, (1).
    params : MMPParameters, optional
        Defaults to ``MMPParameters()``.

    Returns
    -------
    ndarray
        ``dx/dt``, same shape as ``x``.

    Raises
    ------
    ValueError
        If ``x`` is not of shape (4,) or (N, 4), an input does not match, or
        anything is not finite.

    Notes
    -----
    Piston (1)-(3) with the end stops' force, continuity (4)-(5) with leakage (6),
    pump (9), chamber flows (7)-(8), check valves (10) and relief valves (11), all
    with the pressures floored at the vapour pressure (:func:`mmp_chamber_pressures`).
    See the package docstring for the sign conventions and the departures from the
    paper.

    Examples
    --------
    >>> dx = mmp_rhs(np.zeros(4), omega=10.0)   # at rest, pump starts
    >>> dx.shape, bool(dx[2] > 0), bool(dx[3] < 0)
    ((4,), True, True)
    >>> mmp_rhs(np.zeros((5, 4)), np.linspace(0, 10, 5)).shape
    (5, 4)
    """
    p = _check_params(params)
    x = _as_states(x)
    omega = _as_inputs(omega, "omega", x)
    d = _as_inputs(d, "d", x)
    return _rhs(x, omega, d, p)



def _jacobian_central(x, omega, d, p):
    x = np.asarray(x, dtype=float)
    u = np.array([omega, d], dtype=float)
    A = np.empty((4, 4))
    B = np.empty((4, 2))
    for j in range(4):
        h = 1e-6 * max(abs(x[j]), _FD_FLOOR[j])
        e = np.zeros(4)
        e[j] = h
        A[:, j] = (_rhs(x + e, u[0], u[1], p) - _rhs(x - e, u[0], u[1], p)) / (2 * h)
    for j in range(2):
        h = 1e-6 * max(abs(u[j]), 1.0)
        e = np.zeros(2)
        e[j] = h
        up, um = u + e, u - e
        B[:, j] = (_rhs(x, up[0], up[1], p) - _rhs(x, um[0], um[1], p)) / (2 * h)
    return A, B


def mmp_jacobian(x, omega=0.0, d=0.0, params=None):
    """Continuous-time Jacobians of (1)-(11) at a state and input.

    Parameters
    ----------
    x : array_like, shape (4,)
        State ``(x_p, v_p, P_h, P_r)``.
    omega, d : float
        Pump speed [rad/s] and disturbance force [N].
    params : MMPParameters, optional
        Defaults to ``MMPParameters()``.

    Returns
    -------
    A : ndarray, shape (4, 4)
        ``d(dx/dt)/dx``.
    B : ndarray, shape (4, 2)
        ``d(dx/dt)/d(omega, d)``.

    Notes
    -----
    Central differences with steps ``1e-6 * max(|x_j|, floor_j)``, floors
    (1e-4 m, 1e-4 m/s, 1e3 Pa, 1e3 Pa). At a kink of the piecewise-linear valve
    areas of (10)-(11) or of the speed saturation, the result is the mean of
    the one-sided slopes.

    Examples
    --------
    >>> A, B = mmp_jacobian(np.zeros(4))
    >>> A.shape, B.shape, round(float(B[2, 0]) / 1e3, 1)   # beta_e D_p / V_ch [kPa/rad]
    ((4, 4), (4, 2), 772.9)
    """
    p = _check_params(params)
    x = _as_states(x)
    if x.ndim != 1:
        raise ValueError(f"x must have shape (4,); found shape {x.shape}")
    omega = float(_as_inputs(omega, "omega", x))
    d = float(_as_inputs(d, "d", x))
    return _jacobian_central(x, omega, d, p)


def _check_outputs(outputs):
    if isinstance(outputs, str):
        outputs = (outputs,)
    try:
        outputs = tuple(outputs)
    except TypeError:
        raise ValueError(
            f"outputs must be a sequence of names from {sorted(OUTPUT_NAMES)}; "
            f"found {outputs!r}"
        ) from None
    if len(outputs) == 0:
        raise ValueError(
            f"outputs must name at least one of {sorted(OUTPUT_NAMES)}; found ()"
        )
    for name in outputs:
        if name not in OUTPUT_NAMES:
            raise ValueError(
                f"unknown output {name!r}; allowed outputs are {sorted(OUTPUT_NAMES)}"
            )
    if len(set(outputs)) != len(outputs):
        raise ValueError(f"outputs must not repeat a name; found {outputs!r}")
    return outputs


def mmp_physical_model(params=None, outputs=("position",), name="mmp"):
    """Nonlinear continuous-time MMP model (1)-(11) as an I/O system.

    Parameters
    ----------
    params : MMPParameters, optional
        Defaults to ``MMPParameters()``. Fixed at construction (the system's
        ``params`` dict is not used); build a new system to change them.
    outputs : sequence of str or str
        Measured signals, any of ``"position"`` [m], ``"velocity"`` [m/s],
        ``"P_h"``, ``"P_r"`` [Pa], in the order given.
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Continuous time (``dt = 0``); states ``x_p, v_p, P_h, P_r``; inputs
        ``omega`` [rad/s], ``d`` [N]; outputs named as requested.

    Raises
    ------
    ValueError
        If an output name is unknown (the message lists the allowed ones),
        repeated, or none is given.

    See Also
    --------
    mmp_rhs : the same right-hand side, vectorised.

    Examples
    --------
    >>> sys = mmp_physical_model(outputs=("position", "P_h"))
    >>> sys.nstates, sys.ninputs, sys.output_labels
    (4, 2, ['position', 'P_h'])
    """
    import control

    p = _check_params(params)
    outputs = _check_outputs(outputs)
    check_name(name, allow_none=False)
    idx = np.array([OUTPUT_NAMES[o] for o in outputs])

    def updfcn(t, x, u, params):
        u = np.asarray(u, dtype=float)
        return _rhs(np.asarray(x, dtype=float), u[0], u[1], p)

    def outfcn(t, x, u, params):
        return _measured(np.asarray(x, dtype=float), p)[idx]

    return control.nlsys(
        updfcn,
        outfcn,
        states=list(STATE_NAMES),
        inputs=list(INPUT_NAMES),
        outputs=list(outputs),
        name=name,
        dt=0,
    )
