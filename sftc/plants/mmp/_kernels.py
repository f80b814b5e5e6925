"""Compiled per-run stepper of the MMP physical model (numba, the ``fast`` extra).

Scalar, numba-compatible forms of the right-hand side (1)-(11) and of the SDIRK2 and
RK4 sub-steps of :mod:`sftc.plants.mmp`, and batch kernels that loop over runs
(``prange`` when the batch is large). :func:`sftc.plants.mmp.mmp_step` and
:class:`sftc.plants.mmp.MMPDiscrete` call them through :func:`step` and :func:`simulate`
when numba is installed; their vectorised numpy code is the reference, and stays the
path used without numba.

Same arithmetic as the reference, operation by operation: the same expressions in the
same order, the constants of the reference precomputed the way it computes them
(:func:`param_array`), the same forward-difference Jacobian, the same per-run
simplified Newton iteration (same tolerance, same refresh rule, same stopping, so the
same number of iterations for every run), the same step-size control (the same halvings
of the same sub-steps). What differs is rounding, a few ulps a step:
numpy's SIMD ``exp`` and ``tanh`` against the C library's, LAPACK's 4 x 4 inverse
against the adjugate here, BLAS's matrix-vector product against a left-to-right sum.
Over the 15 s of the case study the states agree to about 1e-16 m and 1e-6 Pa.

A caveat for long runs: where a pilot-operated check valve hovers at its cracking
pressure (the kink of its piecewise-linear area, (10)) under a slowly moving PID loop,
the closed loop amplifies any perturbation, ulps included, by up to 1e9 within a
second. Two implementations that differ in rounding (these two, or numpy on two CPUs)
then differ by up to 1e-8 m and 100 Pa; so does the numpy path against itself for a
1e-15 relative change of the state.

The tangent of the sub-steps (``step(..., jacobian=True)``, :func:`_sdirk2_tangent`)
is the reference's too (``_stepping._sdirk2_tangent``); it is made of central-difference
Jacobians of f (relative step 1e-6) at the converged stages, which amplify the few ulps
by which the two backends' stages differ by 1e6: the Jacobians agree to about 1e-10
relative per column, at most 1e-7 in the tests (where a valve's kink lies within the
difference step).

Compilation is lazy (first call) and cached on disk (:mod:`sftc._cache`), as in
:mod:`sftc._kernels`, whose :func:`sftc._kernels.numba_available` decides whether the
compiled path exists.
The helpers are bound to their compiled versions in this module's namespace when the
first kernel is compiled, so that the kernels call compiled code. Every constant the
kernels use comes in the parameter array, so that a change in :mod:`sftc.plants.mmp`
(a tolerance, a scale) cannot be hidden by a stale on-disk cache.
"""

import math

import numpy as np

from ... import _kernels
from . import _numerics

# ---------------------------------------------------------------------------------------
# The parameter array: fields of MMPParameters, constants derived from them exactly as
# _physics._rhs and _physics._valve_flows_stacked derive them, and the numerical
# constants of the stepper (_numerics).
# ---------------------------------------------------------------------------------------

(
    _INV_VST, _FRIC_A, _F_C,                                    # friction (3)
    _A_H, _A_R, _B_V, _K_SP, _INV_MP,                           # piston (1)-(2)
    _D_P, _OMEGA_MAX, _C_LEAK, _BETA_E,                         # (4)-(6), (9)
    _VH0, _VR0, _V_MIN, _VM2,                                   # volumes (4)-(5)
    _P_RES, _K_PV, _P_CRACK, _CV_SLOPE, _A_LEAK_CV, _CV_DA, _CV_K, _PCR2,  # (10)
    _P_SET, _RV_SLOPE, _A_LEAK_RV, _RV_DA, _RV_K, _P_ATM, _FLOOR2, _PCR_K,  # (11)
    _GAMMA, _SQRT_EPS, _NEWTON_TOL, _NEWTON_MAXITER,           # stepper
    _X_MIN, _X_MAX, _K_STOP, _B_STOP, _E_STOP, _INV_E_STOP,    # end stops
    _P_CAV, _CAV_Z0, _CAV_P0, _CAV_K,                          # cavitation floor
) = range(46)
_S = 46  # state scale, 4 entries
_FD = 50  # floors of the difference steps, 4 entries
_RATIO = 54  # s_j / s_i at 4 i + j, 16 entries
_TANGENT_STEP = 70  # relative step of the tangent's central differences
_NPARAM = 71


def param_array(p):
    """The float array the kernels read, built from an :class:`MMPParameters`.

    Use ``p._kernel_array`` (built once per parameter object) rather than this.
    """
    a = np.empty(_NPARAM)
    a[_INV_VST] = 1.0 / p.v_st
    a[_FRIC_A] = _numerics._SQRT_2E * (p.F_brk - p.F_C)
    a[_F_C] = p.F_C
    a[_A_H] = p.A_h
    a[_A_R] = p.A_r
    a[_B_V] = p.B_v
    a[_K_SP] = p.K_sp
    a[_INV_MP] = 1.0 / p.m_p
    a[_D_P] = p.D_p
    a[_OMEGA_MAX] = p.omega_max
    a[_C_LEAK] = p.C_leak
    a[_BETA_E] = p.beta_e
    a[_VH0] = p.V_ch - p.V_min
    a[_VR0] = p.V_cr - p.V_min
    a[_V_MIN] = p.V_min
    a[_VM2] = p.V_min * p.V_min
    a[_P_RES] = p.P_res
    a[_K_PV] = p.k_pv
    a[_P_CRACK] = p.p_crack
    a[_CV_SLOPE] = 1.0 / (p.p_max - p.p_crack)
    a[_A_LEAK_CV] = p.A_leak_cv
    a[_CV_DA] = p.A_max_cv - p.A_leak_cv
    a[_CV_K] = p.C_d_cv * math.sqrt(2.0 / p.rho)
    a[_PCR2] = p.p_crack * p.p_crack
    a[_P_SET] = p.p_set
    a[_RV_SLOPE] = 1.0 / p.p_reg
    a[_A_LEAK_RV] = p.A_leak_rv
    a[_RV_DA] = p.A_max_rv - p.A_leak_rv
    a[_RV_K] = p.C_d_rv * math.sqrt(2.0 / p.rho)
    a[_P_ATM] = p.P_atm
    floor = 0.1 * p.P_atm
    a[_FLOOR2] = floor * floor
    a[_PCR_K] = 0.5 * (1.0 - p.B_lam)
    a[_GAMMA] = _numerics._SDIRK_GAMMA
    a[_SQRT_EPS] = _numerics._SQRT_EPS
    a[_NEWTON_TOL] = _numerics._NEWTON_TOL
    a[_NEWTON_MAXITER] = _numerics._NEWTON_MAXITER
    a[_X_MIN] = p.x_min
    a[_X_MAX] = p.x_max
    a[_K_STOP] = p.K_stop
    a[_B_STOP] = p.B_stop
    a[_E_STOP] = p.delta_stop
    a[_INV_E_STOP] = 1.0 / p.delta_stop
    a[_P_CAV] = p.p_cav
    a[_CAV_Z0] = p.P_atm - p.P_vap
    a[_CAV_P0] = p.P_vap - p.P_atm
    a[_CAV_K] = 0.25 / p.p_cav
    a[_S:_S + 4] = _numerics._STATE_SCALE
    a[_FD:_FD + 4] = _numerics._FD_FLOOR
    a[_RATIO:_RATIO + 16] = _numerics._SCALE_RATIO.reshape(16)  # [i, j] = s_j / s_i
    a[_TANGENT_STEP] = _numerics._TANGENT_STEP
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------------------
# Right-hand side (1)-(11), one run; the pieces are separate so that the Jacobian can
# re-evaluate only those that depend on the perturbed state (bitwise the same result
# as a whole evaluation)
# ---------------------------------------------------------------------------------------


def _clip(v, lo, hi):
    """np.minimum(np.maximum(v, lo), hi), NaN passed through as numpy does."""
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


def _floored(P, prm):
    # the pressure acting: the state floored smoothly at the vapour pressure, as
    # _physics._floored
    z = P + prm[_CAV_Z0]
    if z >= prm[_P_CAV]:
        return P
    q = max(z + prm[_P_CAV], 0.0)
    return prm[_CAV_P0] + q * q * prm[_CAV_K]


def _stop_force(x_p, v_p, prm):
    # force of the end stops (C1 ramp over delta_stop), as _physics._stop_force
    e = prm[_E_STOP]
    a = _clip((prm[_X_MIN] - x_p) * prm[_INV_E_STOP], 0.0, 1.0)
    b = _clip((x_p - prm[_X_MAX]) * prm[_INV_E_STOP], 0.0, 1.0)
    ra = (0.5 * e) * a * a if a < 1.0 else (prm[_X_MIN] - x_p) - 0.5 * e
    rb = (0.5 * e) * b * b if b < 1.0 else (x_p - prm[_X_MAX]) - 0.5 * e
    return prm[_K_STOP] * (ra - rb) - prm[_B_STOP] * v_p * (a + b)


def _friction(v_p, prm):
    # (3) Stribeck friction
    s = v_p * prm[_INV_VST]
    return prm[_FRIC_A] * math.exp(-s * s) * s + prm[_F_C] * math.tanh(s)


def _volumes(x_p, prm):
    # V_h, V_r of (4)-(5), floored smoothly at V_min
    u_h = prm[_VH0] + prm[_A_H] * x_p
    u_r = prm[_VR0] - prm[_A_R] * x_p
    V_h = prm[_V_MIN] + 0.5 * (u_h + math.sqrt(u_h * u_h + prm[_VM2]))
    V_r = prm[_V_MIN] + 0.5 * (u_r + math.sqrt(u_r * u_r + prm[_VM2]))
    return V_h, V_r


def _check_valve(p_in, P_pilot, prm):
    # (10): flow into a line from the reservoir; p_in = P_res - P_line, pilot pressure
    # from the other line
    p_e = p_in + prm[_K_PV] * max(P_pilot - prm[_P_RES], 0.0)  # pilot only pushes
    s = _clip((p_e - prm[_P_CRACK]) * prm[_CV_SLOPE], 0.0, 1.0)
    A_cv = prm[_A_LEAK_CV] + prm[_CV_DA] * s
    return prm[_CV_K] * A_cv * p_in / math.sqrt(math.sqrt(p_in * p_in + prm[_PCR2]))


def _relief_valve(P, prm):
    # (11): flow out of a line at gauge pressure P to the reservoir
    p_out = -(prm[_P_RES] - P)
    s = _clip((p_out - prm[_P_SET]) * prm[_RV_SLOPE], 0.0, 1.0)
    A_rv = prm[_A_LEAK_RV] + prm[_RV_DA] * s
    a = 0.5 * (P + prm[_P_RES]) + prm[_P_ATM]
    p_cr = prm[_PCR_K] * (a + math.sqrt(a * a + prm[_FLOOR2]))
    return prm[_RV_K] * A_rv * p_out / math.sqrt(math.sqrt(p_out * p_out + p_cr * p_cr))


def _assemble(x_p, v_p, P_h, P_r, w, d, F_frc, F_stop, V_h, V_r, Q1, Q2, Q3, Q4, prm):
    # P_h, P_r: the pressures acting (floored)
    # (1): m_p a + B_v v + K_sp x + F_frc + d = A_h P_h - A_r P_r, plus the end stops
    acc = (prm[_A_H] * P_h - prm[_A_R] * P_r - prm[_B_V] * v_p - prm[_K_SP] * x_p
           - F_frc - d + F_stop) * prm[_INV_MP]
    # (9) pump at the saturated speed, (6) leakage, (4)-(5) with (7)-(8)
    Q_pump = prm[_D_P] * _clip(w, -prm[_OMEGA_MAX], prm[_OMEGA_MAX])
    Q_i = prm[_C_LEAK] * (P_h - P_r)
    dP_h = prm[_BETA_E] * (Q_pump + (Q1 - Q3) - Q_i - prm[_A_H] * v_p) / V_h
    dP_r = prm[_BETA_E] * ((Q2 - Q4) - Q_pump + Q_i + prm[_A_R] * v_p) / V_r
    return v_p, acc, dP_h, dP_r


def _rhs(x_p, v_p, P_h, P_r, w, d, prm):
    """dx/dt of (1)-(11) for one run, as _physics._rhs; P_h, P_r the pressure states."""
    P_h = _floored(P_h, prm)
    P_r = _floored(P_r, prm)
    F_frc = _friction(v_p, prm)
    F_stop = _stop_force(x_p, v_p, prm)
    V_h, V_r = _volumes(x_p, prm)
    Q1 = _check_valve(prm[_P_RES] - P_h, P_r, prm)
    Q2 = _check_valve(prm[_P_RES] - P_r, P_h, prm)
    Q3 = _relief_valve(P_h, prm)
    Q4 = _relief_valve(P_r, prm)
    return _assemble(x_p, v_p, P_h, P_r, w, d, F_frc, F_stop, V_h, V_r, Q1, Q2, Q3, Q4,
                     prm)


# ---------------------------------------------------------------------------------------
# SDIRK2 sub-step with simplified Newton, as _stepping._sdirk2_substep (per run)
# ---------------------------------------------------------------------------------------


def _inv4(a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33):
    """The inverse of a 4 x 4 matrix by its adjugate (2 x 2 minors, one division),
    row by row as a 16-tuple.

    Branch-free; here the matrix is I - gh J, well conditioned for the sub-steps used
    (eigenvalues 1 - gh lambda), and the simplified Newton iteration needs its inverse
    only approximately: the converged result does not depend on it.
    """
    s0 = a00 * a11 - a10 * a01
    s1 = a00 * a12 - a10 * a02
    s2 = a00 * a13 - a10 * a03
    s3 = a01 * a12 - a11 * a02
    s4 = a01 * a13 - a11 * a03
    s5 = a02 * a13 - a12 * a03
    c5 = a22 * a33 - a32 * a23
    c4 = a21 * a33 - a31 * a23
    c3 = a21 * a32 - a31 * a22
    c2 = a20 * a33 - a30 * a23
    c1 = a20 * a32 - a30 * a22
    c0 = a20 * a31 - a30 * a21
    r = 1.0 / (s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0)
    return ((a11 * c5 - a12 * c4 + a13 * c3) * r, (-a01 * c5 + a02 * c4 - a03 * c3) * r,
            (a31 * s5 - a32 * s4 + a33 * s3) * r, (-a21 * s5 + a22 * s4 - a23 * s3) * r,
            (-a10 * c5 + a12 * c2 - a13 * c1) * r, (a00 * c5 - a02 * c2 + a03 * c1) * r,
            (-a30 * s5 + a32 * s2 - a33 * s1) * r, (a20 * s5 - a22 * s2 + a23 * s1) * r,
            (a10 * c4 - a11 * c2 + a13 * c0) * r, (-a00 * c4 + a01 * c2 - a03 * c0) * r,
            (a30 * s4 - a31 * s2 + a33 * s0) * r, (-a20 * s4 + a21 * s2 - a23 * s0) * r,
            (-a10 * c3 + a11 * c1 - a12 * c0) * r, (a00 * c3 - a01 * c1 + a02 * c0) * r,
            (-a30 * s3 + a31 * s1 - a32 * s0) * r, (a20 * s3 - a21 * s1 + a22 * s0) * r)


def _delta(y, floor, prm):
    # forward-difference step: sqrt(eps) max(|y|, floor)
    a = abs(y)
    return prm[_SQRT_EPS] * (a if a >= floor else floor)


def _column(g, f0, f1, f2, f3, delta, gh, e0, e1, e2, e3, r0, r1, r2, r3):
    # a column of I - gh (J * ratio): J[:, j] = (g - f) / delta, e = I[:, j],
    # r = ratio[:, j] = s_j / s
    return (e0 - gh * ((g[0] - f0) / delta * r0), e1 - gh * ((g[1] - f1) / delta * r1),
            e2 - gh * ((g[2] - f2) / delta * r2), e3 - gh * ((g[3] - f3) / delta * r3))


def _pieces(x_p, v_p, P_h, P_r, prm):
    """The terms of f at a state (as _rhs computes them), for :func:`_moved`."""
    P_res = prm[_P_RES]
    Ph = _floored(P_h, prm)
    Pr = _floored(P_r, prm)
    V_h, V_r = _volumes(x_p, prm)
    return (Ph, Pr, _friction(v_p, prm), _stop_force(x_p, v_p, prm), V_h, V_r,
            _check_valve(P_res - Ph, Pr, prm), _check_valve(P_res - Pr, Ph, prm),
            _relief_valve(Ph, prm), _relief_valve(Pr, prm))


def _moved(j, y, x_p, v_p, w, d, pc, prm):
    """f with state j moved to y, recomputing only the terms that depend on it (the
    others are bitwise those of the state): pc are the state's :func:`_pieces`."""
    Ph, Pr, F_frc, F_stop, V_h, V_r, Q1, Q2, Q3, Q4 = pc
    P_res = prm[_P_RES]
    if j == 0:  # x_p: the volumes, the spring and the end stops
        Vh_j, Vr_j = _volumes(y, prm)
        return _assemble(y, v_p, Ph, Pr, w, d, F_frc, _stop_force(y, v_p, prm), Vh_j, Vr_j,
                         Q1, Q2, Q3, Q4, prm)
    if j == 1:  # v_p: the friction and the end stops' damping
        return _assemble(x_p, y, Ph, Pr, w, d, _friction(y, prm), _stop_force(x_p, y, prm),
                         V_h, V_r, Q1, Q2, Q3, Q4, prm)
    if j == 2:  # P_h: v1, v3, and v2 through its pilot
        y = _floored(y, prm)
        return _assemble(x_p, v_p, y, Pr, w, d, F_frc, F_stop, V_h, V_r,
                         _check_valve(P_res - y, Pr, prm), _check_valve(P_res - Pr, y, prm),
                         _relief_valve(y, prm), Q4, prm)
    # P_r: v2, v4, and v1 through its pilot
    y = _floored(y, prm)
    return _assemble(x_p, v_p, Ph, y, w, d, F_frc, F_stop, V_h, V_r,
                     _check_valve(P_res - Ph, y, prm), _check_valve(P_res - y, Ph, prm), Q3,
                     _relief_valve(y, prm), prm)


def _fd_column(j, y, x_p, v_p, w, d, pc, f, gh, prm, central):
    """Column j of I - gh (J * ratio), scaled, J[:, j] by a difference of f in state j
    (value y): forward, (f(y + delta e_j) - f) / delta with delta = sqrt(eps) max(|y|,
    floor) and f = f(y) given (the Newton matrix); or central, (f(y + delta e_j) - f(y -
    delta e_j)) / (2 delta) with delta = 1e-6 max(|y|, floor) (the tangent's, as
    _stepping._tangent_matrix; f unused). Returns the column as a 4-tuple."""
    R = _RATIO + j
    if central:
        a = abs(y)
        floor = prm[_FD + j]
        dl = prm[_TANGENT_STEP] * (a if a >= floor else floor)
        f = _moved(j, y - dl, x_p, v_p, w, d, pc, prm)
        g = _moved(j, y + dl, x_p, v_p, w, d, pc, prm)
        dl = 2.0 * dl
    else:
        dl = _delta(y, prm[_FD + j], prm)
        g = _moved(j, y + dl, x_p, v_p, w, d, pc, prm)
    return _column(g, f[0], f[1], f[2], f[3], dl, gh, 1.0 if j == 0 else 0.0,
                   1.0 if j == 1 else 0.0, 1.0 if j == 2 else 0.0, 1.0 if j == 3 else 0.0,
                   prm[R], prm[R + 4], prm[R + 8], prm[R + 12])


def _inv_columns(c0, c1, c2, c3):
    # the inverse (a 16-tuple, row by row) of the matrix with columns c0 .. c3
    return _inv4(c0[0], c1[0], c2[0], c3[0], c0[1], c1[1], c2[1], c3[1],
                 c0[2], c1[2], c2[2], c3[2], c0[3], c1[3], c2[3], c3[3])


def _newton_matrix(x_p, v_p, P_h, P_r, w, d, prm, gh):
    """f(y) and the inverse of I - gh J(y), scaled, J by forward differences.

    As _stepping._newton_matrix: column j of J is (f(y + delta_j e_j) - f(y)) / delta_j
    with delta = sqrt(eps) max(|y|, floor). Each perturbed evaluation recomputes only
    the terms that depend on the perturbed state (:func:`_moved`).
    Returns f0, f1, f2, f3 and the inverse as a 16-tuple, row by row.
    """
    pc = _pieces(x_p, v_p, P_h, P_r, prm)
    Ph, Pr, F_frc, F_stop, V_h, V_r, Q1, Q2, Q3, Q4 = pc
    f = _assemble(x_p, v_p, Ph, Pr, w, d, F_frc, F_stop, V_h, V_r, Q1, Q2, Q3, Q4, prm)
    Minv = _inv_columns(_fd_column(0, x_p, x_p, v_p, w, d, pc, f, gh, prm, False),
                        _fd_column(1, v_p, x_p, v_p, w, d, pc, f, gh, prm, False),
                        _fd_column(2, P_h, x_p, v_p, w, d, pc, f, gh, prm, False),
                        _fd_column(3, P_r, x_p, v_p, w, d, pc, f, gh, prm, False))
    return f[0], f[1], f[2], f[3], Minv


def _tangent_matrix(x_p, v_p, P_h, P_r, w, d, prm, gh):
    """The inverse of I - gh J(y), scaled, J by central differences: as
    _stepping._tangent_matrix (2e-10 of rounding error where the Newton matrix's forward
    differences carry sqrt(eps)). Returns the inverse as a 16-tuple, row by row."""
    pc = _pieces(x_p, v_p, P_h, P_r, prm)
    f = (0.0, 0.0, 0.0, 0.0)  # not used by central differences
    return _inv_columns(_fd_column(0, x_p, x_p, v_p, w, d, pc, f, gh, prm, True),
                        _fd_column(1, v_p, x_p, v_p, w, d, pc, f, gh, prm, True),
                        _fd_column(2, P_h, x_p, v_p, w, d, pc, f, gh, prm, True),
                        _fd_column(3, P_r, x_p, v_p, w, d, pc, f, gh, prm, True))


def _solve(m, g0, g1, g2, g3):
    # Minv @ g, Minv a 16-tuple row by row
    return (m[0] * g0 + m[1] * g1 + m[2] * g2 + m[3] * g3,
            m[4] * g0 + m[5] * g1 + m[6] * g2 + m[7] * g3,
            m[8] * g0 + m[9] * g1 + m[10] * g2 + m[11] * g3,
            m[12] * g0 + m[13] * g1 + m[14] * g2 + m[15] * g3)


def _newton_stage(c0, c1, c2, c3, y0, y1, y2, y3, w, d, prm, gh, Minv):
    """Solve Y = c + gh f(Y) from the guess y (simplified Newton).

    As _stepping._newton_stage for one run: stop when the scaled update is below the
    tolerance; refresh the matrix at the iterate when the update shrank by less than
    0.3 or after the third iteration. Returns the iterate, -1.0 on convergence or
    else the last scaled update (maybe NaN), and the matrix.
    """
    s0, s1, s2, s3 = prm[_S], prm[_S + 1], prm[_S + 2], prm[_S + 3]
    tol = prm[_NEWTON_TOL]
    prev = np.inf
    size = np.inf
    for it in range(int(prm[_NEWTON_MAXITER])):
        f0, f1, f2, f3 = _rhs(y0, y1, y2, y3, w, d, prm)
        dz0, dz1, dz2, dz3 = _solve(Minv, (y0 - c0 - gh * f0) / s0, (y1 - c1 - gh * f1) / s1,
                                    (y2 - c2 - gh * f2) / s2, (y3 - c3 - gh * f3) / s3)
        y0 = y0 - dz0 * s0
        y1 = y1 - dz1 * s1
        y2 = y2 - dz2 * s2
        y3 = y3 - dz3 * s3
        # max |dz|, NaN propagated as numpy's max does
        size = max(max(abs(dz0), abs(dz1)), max(abs(dz2), abs(dz3)))
        if dz0 != dz0 or dz1 != dz1 or dz2 != dz2 or dz3 != dz3:
            size = np.nan
        if size < tol:
            return y0, y1, y2, y3, -1.0, Minv
        if size > 0.3 * prev or it >= 2:
            _, _, _, _, Minv = _newton_matrix(y0, y1, y2, y3, w, d, prm, gh)
        prev = size
    return y0, y1, y2, y3, size, Minv


def _sdirk2_substep(y0, y1, y2, y3, w, d, prm, h):
    """One SDIRK2 sub-step, as _stepping._sdirk2_substep: the new state and -1.0, or the
    failed Newton update; then the first stage Y1."""
    g = prm[_GAMMA]
    gh = g * h
    s0, s1, s2, s3 = prm[_S], prm[_S + 1], prm[_S + 2], prm[_S + 3]
    f0, f1, f2, f3, Minv = _newton_matrix(y0, y1, y2, y3, w, d, prm, gh)
    # stage 1: Y1 = y + g h f(Y1); guess: one linearly implicit Euler step
    v0, v1, v2, v3 = _solve(Minv, f0 / s0, f1 / s1, f2 / s2, f3 / s3)
    a0, a1, a2, a3, status, Minv = _newton_stage(
        y0, y1, y2, y3, y0 + gh * s0 * v0, y1 + gh * s1 * v1, y2 + gh * s2 * v2,
        y3 + gh * s3 * v3, w, d, prm, gh, Minv)
    if status != -1.0:
        return a0, a1, a2, a3, status, a0, a1, a2, a3
    # stage 2 (= the new state): Y2 = y + (1 - g) h F1 + g h f(Y2), F1 = f(Y1) = (Y1 - y)/gh;
    # guess: the stage equation linearised about Y1
    b = (1.0 - g) * h
    F0, F1, F2, F3 = (a0 - y0) / gh, (a1 - y1) / gh, (a2 - y2) / gh, (a3 - y3) / gh
    c0, c1, c2, c3 = y0 + b * F0, y1 + b * F1, y2 + b * F2, y3 + b * F3
    v0, v1, v2, v3 = _solve(Minv, (c0 + gh * F0 - a0) / s0, (c1 + gh * F1 - a1) / s1,
                            (c2 + gh * F2 - a2) / s2, (c3 + gh * F3 - a3) / s3)
    e0, e1, e2, e3, status, _ = _newton_stage(
        c0, c1, c2, c3, a0 + s0 * v0, a1 + s1 * v1, a2 + s2 * v2, a3 + s3 * v3,
        w, d, prm, gh, Minv)
    return e0, e1, e2, e3, status, a0, a1, a2, a3


def _matmul4(m, S, T):
    # T = m @ S, m a 16-tuple row by row, S and T (4, 4) arrays (T may not be S)
    for j in range(4):
        T[0, j], T[1, j], T[2, j], T[3, j] = _solve(m, S[0, j], S[1, j], S[2, j], S[3, j])


def _sdirk2_tangent(Y1, Y2, w, d, prm, h, S, T):
    """The sensitivity S (4, 4, scaled coordinates) carried through an accepted sub-step
    with stages Y1, Y2 (4-tuples), in place, as _stepping._sdirk2_tangent: dY1 =
    (I - gh J(Y1))^-1 dy, dc = dy + (1 - g)/g (dY1 - dy), dY2 = (I - gh J(Y2))^-1 dc,
    J the central-difference Jacobian of f (:func:`_tangent_matrix`)."""
    g = prm[_GAMMA]
    gh = g * h
    r = (1.0 - g) / g
    M1 = _tangent_matrix(Y1[0], Y1[1], Y1[2], Y1[3], w, d, prm, gh)
    _matmul4(M1, S, T)
    for i in range(4):
        for j in range(4):
            T[i, j] = S[i, j] + r * (T[i, j] - S[i, j])
    M2 = _tangent_matrix(Y2[0], Y2[1], Y2[2], Y2[3], w, d, prm, gh)
    _matmul4(M2, T, S)


def _rk4_substep(y0, y1, y2, y3, w, d, prm, h):
    """One classical RK4 sub-step, as _stepping._rk4_substep."""
    hh = 0.5 * h
    a0, a1, a2, a3 = _rhs(y0, y1, y2, y3, w, d, prm)
    b0, b1, b2, b3 = _rhs(y0 + hh * a0, y1 + hh * a1, y2 + hh * a2, y3 + hh * a3, w, d, prm)
    c0, c1, c2, c3 = _rhs(y0 + hh * b0, y1 + hh * b1, y2 + hh * b2, y3 + hh * b3, w, d, prm)
    e0, e1, e2, e3 = _rhs(y0 + h * c0, y1 + h * c1, y2 + h * c2, y3 + h * c3, w, d, prm)
    h6 = h / 6.0
    return (y0 + h6 * (a0 + 2.0 * b0 + 2.0 * c0 + e0), y1 + h6 * (a1 + 2.0 * b1 + 2.0 * c1 + e1),
            y2 + h6 * (a2 + 2.0 * b2 + 2.0 * c2 + e2), y3 + h6 * (a3 + 2.0 * b3 + 2.0 * c3 + e3))


def _advance(y0, y1, y2, y3, w, d, prm, Ts, substeps, method, max_halvings, S, T):
    """One sample: the new state, 0 and the number of sub-step halvings; or 1 and the
    failed Newton update at the smallest sub-step; or 2 (a non-finite state).

    Step-size control as _stepping._sdirk2_adaptive: a piece whose Newton iteration fails is
    retried with half the step, down to h / 2**max_halvings; the longer step resumes
    at its own boundaries. With S of shape (4, 4) (else (0, 0)), SDIRK2 only: S is
    carried through every accepted sub-step (:func:`_sdirk2_tangent`; T is workspace).
    """
    tangent = S.shape[0] == 4
    h = Ts / substeps
    retries = 0
    full = 1 << max_halvings
    for _ in range(substeps):
        if method == 0:
            level = 0
            pos = 0
            while pos < full:
                hs = h / (2.0 ** level)
                a0, a1, a2, a3, status, b0, b1, b2, b3 = _sdirk2_substep(
                    y0, y1, y2, y3, w, d, prm, hs)
                if status == -1.0:
                    if tangent:
                        _sdirk2_tangent((b0, b1, b2, b3), (a0, a1, a2, a3), w, d, prm, hs,
                                        S, T)
                    y0, y1, y2, y3 = a0, a1, a2, a3
                    pos += 1 << (max_halvings - level)
                    while level > 0 and pos % (1 << (max_halvings - level + 1)) == 0:
                        level -= 1
                elif level < max_halvings:
                    level += 1
                    retries += 1
                else:
                    return a0, a1, a2, a3, 1, status, retries
        else:
            y0, y1, y2, y3 = _rk4_substep(y0, y1, y2, y3, w, d, prm, h)
    if not (math.isfinite(y0) and math.isfinite(y1) and math.isfinite(y2)
            and math.isfinite(y3)):
        return y0, y1, y2, y3, 2, 0.0, retries
    return y0, y1, y2, y3, 0, 0.0, retries


# ---------------------------------------------------------------------------------------
# Batch kernels: runs are independent, each thread owns whole runs
# ---------------------------------------------------------------------------------------


def prange(*args):
    """``range`` in the reference Python; numba's ``prange`` when compiled."""
    return range(*args)


def _step_run(i, X, W, D, prm, Ts, substeps, method, mh, out, status, info, retries, J,
              S, T):
    """out[i] = one sample from X[i] with inputs W[i], D[i]; status[i], info[i];
    retries[i] += the sub-step halvings. With J of shape (N, 4, 4) (else (0, 4, 4)):
    J[i] = d out[i] / d X[i], the tangent of the SDIRK2 sub-steps (S, T: (4, 4)
    workspace, else (0, 0))."""
    tangent = J.shape[0] > 0
    if tangent:
        for a in range(4):
            for b in range(4):
                S[a, b] = 1.0 if a == b else 0.0
    y0, y1, y2, y3, st, size, r = _advance(X[i, 0], X[i, 1], X[i, 2], X[i, 3], W[i], D[i],
                                           prm, Ts, substeps, method, mh, S, T)
    out[i, 0], out[i, 1], out[i, 2], out[i, 3] = y0, y1, y2, y3
    status[i] = st
    info[i] = size
    retries[i] += r
    if tangent:  # scaled coordinates y / s back to physical ones: s_a S[a, b] / s_b
        for a in range(4):
            for b in range(4):
                J[i, a, b] = S[a, b] * prm[_RATIO + 4 * b + a]


def _simulate_run(i, X0, W, D, prm, Ts, substeps, method, mh, X, status, info, kfail,
                  retries):
    """X[i, :, k + 1] = one sample from X[i, :, k] with W[i, k], D[i, k] (ZOH)."""
    y0, y1, y2, y3 = X0[i, 0], X0[i, 1], X0[i, 2], X0[i, 3]
    X[i, 0, 0], X[i, 1, 0], X[i, 2, 0], X[i, 3, 0] = y0, y1, y2, y3
    status[i] = 0
    none = np.empty((0, 0))
    for k in range(W.shape[1] - 1):
        y0, y1, y2, y3, st, size, r = _advance(y0, y1, y2, y3, W[i, k], D[i, k], prm, Ts,
                                               substeps, method, mh, none, none)
        retries[i] += r
        if st != 0:
            status[i] = st
            info[i] = size
            kfail[i] = k
            return
        X[i, 0, k + 1], X[i, 1, k + 1], X[i, 2, k + 1], X[i, 3, k + 1] = y0, y1, y2, y3


# Serial and parallel kernels are separate functions: numba's on-disk cache does not
# tell the ``parallel`` option apart, so one function compiled both ways would load
# whichever variant was cached first.


def _finite_inputs(i, X, W, D):
    """Whether run i's state and inputs are all finite (the stepper's inputs)."""
    return (math.isfinite(X[i, 0]) and math.isfinite(X[i, 1]) and math.isfinite(X[i, 2])
            and math.isfinite(X[i, 3]) and math.isfinite(W[i]) and math.isfinite(D[i]))


def _step_serial(X, W, D, prm, Ts, substeps, method, mh, out, status, info, retries, J):
    m = 4 if J.shape[0] > 0 else 0
    S = np.empty((m, m))
    T = np.empty((m, m))
    bad = 0
    halvings = 0
    for i in range(X.shape[0]):
        if not _finite_inputs(i, X, W, D):
            status[i] = NONFINITE_INPUT
            bad += 1
            continue
        r0 = retries[i]
        _step_run(i, X, W, D, prm, Ts, substeps, method, mh, out, status, info, retries, J,
                  S, T)
        halvings += retries[i] - r0
        if status[i] != 0:
            bad += 1
    return bad, halvings


def _step_parallel(X, W, D, prm, Ts, substeps, method, mh, out, status, info, retries, J):
    m = 4 if J.shape[0] > 0 else 0
    bad = 0
    halvings = 0
    for i in prange(X.shape[0]):  # runs are independent: each thread owns whole runs
        if not _finite_inputs(i, X, W, D):
            status[i] = NONFINITE_INPUT
            bad += 1
            continue
        S = np.empty((m, m))
        T = np.empty((m, m))
        r0 = retries[i]
        _step_run(i, X, W, D, prm, Ts, substeps, method, mh, out, status, info, retries, J,
                  S, T)
        halvings += retries[i] - r0
        if status[i] != 0:
            bad += 1
    return bad, halvings


def _simulate_parallel(X0, W, D, prm, Ts, substeps, method, mh, X, status, info, kfail,
                       retries):
    for i in prange(X0.shape[0]):
        _simulate_run(i, X0, W, D, prm, Ts, substeps, method, mh, X, status, info, kfail,
                      retries)


_HELPERS = (_finite_inputs, _clip, _floored, _stop_force, _friction, _volumes, _check_valve, _relief_valve,
            _assemble, _rhs, _inv4, _delta, _column, _pieces, _moved, _fd_column,
            _inv_columns, _newton_matrix, _tangent_matrix, _solve, _newton_stage, _sdirk2_substep,
            _matmul4, _sdirk2_tangent, _rk4_substep, _advance, _step_run, _simulate_run)
_KERNELS = {("step", False): _step_serial, ("step", True): _step_parallel,
            ("simulate", True): _simulate_parallel}
_PY = {f.__name__: f for f in _HELPERS + tuple(_KERNELS.values())}
_COMPILED = {}
_METHOD_CODES = {"sdirk2": 0, "rk4": 1}
#: Batches of at least this many runs step in parallel (when numba has more than one
#: thread). One launch per sample: with fewer runs the launch costs more than it saves,
#: and when the cores are shared with other busy processes (campaign workers) OpenMP's
#: barrier waits make the parallel step slower than the serial one; set
#: ``NUMBA_NUM_THREADS=1`` in such workers.
PARALLEL_MIN_RUNS = 256


def _compile(name, parallel):
    key = (name, parallel)
    if key in _COMPILED:
        return _COMPILED[key]
    import numba

    from ..._cache import njit

    g = globals()
    if "_helpers" not in _COMPILED:
        # the kernels find their callees (and prange) in this namespace when numba
        # compiles them: bind the compiled versions first
        g["prange"] = numba.prange
        for fn in _HELPERS:
            g[fn.__name__] = njit(_PY[fn.__name__], fastmath=False)
        _COMPILED["_helpers"] = True
    fn = njit(_KERNELS[key], fastmath=False, parallel=parallel)
    _COMPILED[key] = fn
    return fn


def get(name, parallel=False):
    """The compiled kernel ``"step"`` (serial or parallel over runs) or ``"simulate"``
    (parallel).

    Raises
    ------
    ImportError
        Without numba (the ``fast`` extra).
    """
    if not _kernels.numba_available():
        raise ImportError("numba is not installed; install it with: pip install 'sftc[fast]'")
    return _compile(name, bool(parallel))


def _num_threads():
    import numba

    return numba.get_num_threads()


def _raise(status, info, method, max_halvings, where=""):
    bad = np.flatnonzero(status)
    if np.any(status[bad] == 1):
        size = float(np.max(info[bad][status[bad] == 1]))
        raise _numerics.newton_failure(size, max_halvings, where)
    raise FloatingPointError(
        f"the {method} integration of the MMP model diverged (non-finite state{where}); "
        "increase substeps or check the inputs"
    )


_NO_JACOBIAN = np.empty((0, 4, 4))
#: ``status`` of a run whose state or inputs are not finite (the kernel does not step it)
NONFINITE_INPUT = 3


class NonFiniteInput(ValueError):
    """A state or input given to :func:`step` is not finite (internal: the callers that
    skip the input checks catch it and make them, for the message naming the input)."""


def step(x2, w, d, prm, Ts, substeps, method, max_halvings, retries, jacobian=False,
         total=False):
    """One sample for N runs: x2 (N, 4), w and d (N,); as _stepping._step_unchecked.
    ``retries`` (N,) int64 is incremented by each run's sub-step halvings. With
    ``jacobian`` (SDIRK2 only): also the Jacobians d out / d x2 (N, 4, 4); with
    ``total``: also the halvings of this sample summed over the runs (an int). A
    non-finite state or input raises :class:`NonFiniteInput` (checked in the kernel:
    one pass over data the stepper reads anyway)."""
    N = x2.shape[0]
    parallel = N >= PARALLEL_MIN_RUNS and _num_threads() > 1
    kernel = get("step", parallel)
    out = np.empty((N, 4))
    status = np.empty(N, np.int64)
    info = np.empty(N)
    J = np.empty((N, 4, 4)) if jacobian else _NO_JACOBIAN
    bad, halvings = kernel(
        np.ascontiguousarray(x2, dtype=float), np.ascontiguousarray(w, dtype=float),
        np.ascontiguousarray(d, dtype=float), prm, float(Ts), int(substeps),
        _METHOD_CODES[method], int(max_halvings), out, status, info, retries, J)
    if bad:
        if np.any(status == NONFINITE_INPUT):
            raise NonFiniteInput("a state or an input of the MMP stepper is not finite")
        _raise(status, info, method, max_halvings)
    res = (out, J) if jacobian else (out,)
    return res + (int(halvings),) if total else (res if jacobian else out)


def simulate(x0, W, D, prm, Ts, substeps, method, max_halvings):
    """States (N, 4, T) from x0 (N, 4) under W, D (N, T), and the sub-step halvings per
    run (N,); as MMPDiscrete.simulate."""
    N, T = W.shape
    kernel = get("simulate", True)  # one launch for all samples: parallel even for 1 run
    X = np.empty((N, 4, T))
    status = np.zeros(N, np.int64)
    info = np.zeros(N)
    kfail = np.zeros(N, np.int64)
    retries = np.zeros(N, np.int64)
    kernel(np.ascontiguousarray(x0, dtype=float), np.ascontiguousarray(W, dtype=float),
           np.ascontiguousarray(D, dtype=float), prm, float(Ts), int(substeps),
           _METHOD_CODES[method], int(max_halvings), X, status, info, kfail, retries)
    if status.any():
        _raise(status, info, method, max_halvings,
               f" at sample {int(kfail[status != 0].min())}")
    return X, retries
