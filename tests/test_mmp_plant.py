"""Tests of the MMP plant: parameters, physical model (1)-(11), discrete form, paper model."""

import dataclasses
import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sftc.plants import mmp
from sftc.plants.mmp import (
    PAPER_A,
    PAPER_F_N,
    PAPER_H,
    PAPER_L,
    PAPER_L1,
    PAPER_P_N,
    PAPER_TS,
    PARAMETER_SOURCES,
    MMPDiscrete,
    MMPParameters,
    linearize_mmp,
    mmp_equilibrium,
    mmp_jacobian,
    mmp_paper_disturbance_matrix,
    mmp_paper_formula_model,
    mmp_paper_gammas,
    mmp_paper_model,
    mmp_physical_model,
    mmp_rhs,
    mmp_step,
    mmp_valve_flows,
)

P = MMPParameters()
TABLE_1 = {
    "A_h": 0.0013,
    "A_r": 9.4e-4,
    "V_ch": 2.09e-4,
    "V_cr": 4.0065e-5,
    "m_p": 10.0,
    "beta_e": 2.9e8,
    "K_sp": 2383.0,
    "D_p": 3.5e-6 / (2 * math.pi),  # 3.5 cm^3/rev, stored per radian
}
# typical magnitudes used to compare states: 1 mm, 10 mm/s, 10 kPa, 10 kPa
SCALE = np.array([1e-3, 1e-2, 1e4, 1e4])


def reversal_profile(T=500):
    """+30 rad/s, then -30 rad/s, then 0; a 50 N load from 0.3 s (ZOH samples)."""
    t = np.arange(T) * PAPER_TS
    omega = np.where(t < 0.2, 30.0, np.where(t < 0.4, -30.0, 0.0))
    d = np.where(t < 0.3, 0.0, 50.0)
    return omega, d


# --------------------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------------------


def test_every_field_has_a_source():
    names = {f.name for f in dataclasses.fields(MMPParameters)}
    assert names == set(PARAMETER_SOURCES)
    for name in names:
        text = PARAMETER_SOURCES[name]
        assert isinstance(text, str) and len(text) > 10, name
        if name in TABLE_1:
            assert "Table 1" in text, name
        else:
            assert text.startswith(("assumed:", "numerical:", "standard atmosphere")), name


def test_table_1_values():
    for name, value in TABLE_1.items():
        assert getattr(P, name) == pytest.approx(value, rel=1e-12), name
    # Table 1's areas are those of the phi40-phi20 cylinder
    assert P.A_h == pytest.approx(math.pi / 4 * 0.040**2, rel=0.04)
    assert P.A_r == pytest.approx(math.pi / 4 * (0.040**2 - 0.020**2), rel=0.01)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("m_p", -1.0, "MMPParameters.m_p must be positive"),
        ("A_h", 0.0, "MMPParameters.A_h must be positive"),
        ("beta_e", float("nan"), "MMPParameters.beta_e must be a finite"),
        ("p_set", float("inf"), "MMPParameters.p_set must be a finite"),
        ("K_sp", -5.0, "MMPParameters.K_sp must be non-negative"),
        ("C_leak", -1e-13, "MMPParameters.C_leak must be non-negative"),
        ("F_brk", 10.0, "MMPParameters.F_brk must be >= F_C"),
        ("p_max", 1e4, "MMPParameters.p_max must be > p_crack"),
        ("A_max_rv", 1e-13, "MMPParameters.A_max_rv must be > A_leak_rv"),
        ("B_lam", 1.0, "MMPParameters.B_lam must lie in"),
        ("V_min", 1e-4, "MMPParameters.V_min must be smaller"),
        ("rho", "850", "MMPParameters.rho must be a finite real"),
    ],
)
def test_validate_names_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        MMPParameters(**{field: value})


def test_zero_allowed_where_physical():
    p = MMPParameters(B_v=0.0, F_C=0.0, F_brk=0.0, C_leak=0.0, K_sp=0.0, P_res=0.0)
    assert p.validate() is None


def test_hydraulic_natural_frequency():
    # physical check, not the formula re-typed: omega_h^2 = k_h / m_p with the hydraulic
    # stiffness k_h measured on the model itself, as the force rate per unit of piston
    # speed of the sealed chambers (no pump, no leakage, valves closed at rest)
    sealed = MMPParameters(C_leak=0.0)
    v = 1e-5
    rates = mmp_rhs(np.array([0.0, v, 0.0, 0.0]), 0.0, 0.0, params=sealed)
    k_h = -(P.A_h * rates[2] - P.A_r * rates[3]) / v
    assert P.omega_h == pytest.approx(math.sqrt(k_h / P.m_p), rel=1e-5)
    f_h = P.omega_h / (2 * math.pi)
    assert 50.0 < f_h < 500.0  # a compact EHA: of the order of 100 Hz
    # the rod chamber shrinks as the piston extends: stiffer
    assert P.hydraulic_natural_frequency(0.03) > P.omega_h > P.hydraulic_natural_frequency(-0.1)
    with pytest.raises(ValueError, match="stroke limits"):
        P.hydraulic_natural_frequency(0.05)
    # oracle: without friction the linearisation at rest oscillates at omega_h
    # (the spring adds K_sp/m_p = 238 to omega_h^2 = 8.7e5; the valves are closed)
    frictionless = MMPParameters(B_v=0.0, F_C=0.0, F_brk=0.0)
    A, _ = mmp_jacobian(np.zeros(4), params=frictionless)
    w = np.abs(np.linalg.eigvals(A).imag).max()
    assert w == pytest.approx(math.sqrt(P.omega_h**2 + P.K_sp / P.m_p), rel=1e-3)


def test_derived_speeds_and_relief():
    assert P.piston_speed_per_pump_speed == pytest.approx(P.D_p / P.A_h)
    assert P.piston_speed_per_pump_speed_retract == pytest.approx(P.D_p / P.A_r)
    assert 0.05 < P.max_piston_speed < 0.5  # m/s at the pump speed limit
    assert P.p_relief_full == pytest.approx(P.P_res + P.p_set + P.p_reg)
    # the relief setting is far above the spring load over the valid stroke
    lo, hi = P.stroke_limits
    assert lo == pytest.approx(-P.V_ch / P.A_h) and hi == pytest.approx(P.V_cr / P.A_r)
    assert P.K_sp * max(abs(lo), hi) / P.A_h < 0.1 * P.p_set


# --------------------------------------------------------------------------------------
# valves, (10)-(11)
# --------------------------------------------------------------------------------------


def test_check_valve_opens_at_the_cracking_pressure():
    # v1 as a plain check valve (no pilot: P_r = reservoir): driven by p_1 = -P_h
    p1 = np.linspace(-2e4, 3e5, 641)  # P_res - P_h
    Q1, Q2, Q3, Q4 = mmp_valve_flows(P.P_res - p1, P.P_res)
    closed = p1 < P.p_crack - 1.0
    leak_bound = P.C_d_cv * P.A_leak_cv * math.sqrt(2 / P.rho) * math.sqrt(3e5)
    assert np.all(np.abs(Q1[closed]) <= leak_bound)
    # open above the cracking pressure, fully open beyond p_max
    assert np.all(Q1[p1 > P.p_crack + 1e3] > 100 * leak_bound)
    assert np.all(np.diff(Q1) >= 0)  # monotone in the pressure drop
    full = P.C_d_cv * P.A_max_cv * math.sqrt(2 / P.rho) * p1[-1] / (p1[-1] ** 2
                                                                  + P.p_crack**2) ** 0.25
    assert Q1[-1] == pytest.approx(full, rel=1e-12)
    # the other valves stay shut; v2 mirrors v1
    assert np.all(np.abs(Q3) < leak_bound) and np.all(np.abs(Q4) < leak_bound)
    Q1b, Q2b, _, _ = mmp_valve_flows(P.P_res, P.P_res - p1)
    np.testing.assert_allclose(Q2b, Q1, rtol=1e-12)


def test_check_valve_pilot_opening():
    # head pressurised (P_h = 50 kPa): v1 opens when k_pv P_r - P_h > p_crack and then
    # discharges the head line into the reservoir (negative flow)
    P_h = 5e4
    P_r = np.linspace(0.0, 2e5, 401)
    Q1, _, _, _ = mmp_valve_flows(P_h, P_r)
    threshold = (P.p_crack + P_h) / P.k_pv
    leak = P.C_d_cv * P.A_leak_cv * math.sqrt(2 / P.rho) * math.sqrt(P_h)
    assert np.all(np.abs(Q1[P_r < threshold - 1.0]) <= leak)
    assert np.all(Q1[P_r > threshold + 1e3] < -100 * leak)
    assert np.all(np.diff(Q1) <= 0)  # opens further as the pilot pressure rises
    # fully open once k_pv P_r - P_h >= p_max
    k_full = np.searchsorted(P_r, (P.p_max + P_h) / P.k_pv) + 1
    assert np.all(Q1[k_full:] == Q1[-1])


def test_relief_valve_opens_at_p_set():
    p3 = np.linspace(0.0, 1.2 * P.p_set, 1201)
    _, _, Q3, _ = mmp_valve_flows(P.P_res + p3, P.P_res)
    leak = P.C_d_rv * P.A_leak_rv * math.sqrt(2 * p3[-1] / P.rho)
    assert np.all(np.abs(Q3[p3 < P.p_set]) <= leak)
    assert np.all(Q3[p3 > P.p_set + 1e4] > 1e3 * leak)
    assert np.all(np.diff(Q3) >= 0)
    # fully open (area A_max) beyond p_set + p_reg: the turbulent orifice law
    q_full = P.C_d_rv * P.A_max_rv * math.sqrt(2 * p3[-1] / P.rho)
    assert Q3[-1] == pytest.approx(q_full, rel=1e-3)
    # half way up the regulation range: about half the area
    mid = P.p_set + 0.5 * P.p_reg
    _, _, q_mid, _ = mmp_valve_flows(P.P_res + mid, P.P_res)
    assert q_mid == pytest.approx(0.5 * P.C_d_rv * P.A_max_rv * math.sqrt(2 * mid / P.rho),
                                  rel=1e-3)


def test_valve_flows_are_smooth_through_zero():
    # v1 piloted fully open (P_r = 100 kPa), head pressure around the reservoir's: the
    # form p / (p^2 + p_crack^2)^(1/4) of (10) has the finite laminar slope
    # C_d A_max sqrt(2/rho) / sqrt(p_crack) at p = 0 (a sqrt(|p|) law would not)
    p = np.linspace(-50.0, 50.0, 101)
    Q1, _, _, _ = mmp_valve_flows(P.P_res + p, P.P_res + 1e5)
    slope = -np.diff(Q1) / np.diff(p)
    laminar = P.C_d_cv * P.A_max_cv * math.sqrt(2 / P.rho) / math.sqrt(P.p_crack)
    np.testing.assert_allclose(slope, laminar, rtol=1e-3)
    # the relief valves likewise, around zero pressure drop (closed: leakage area)
    _, _, Q3, Q4 = mmp_valve_flows(P.P_res + p, P.P_res - p)
    assert np.all(np.isfinite(Q3)) and np.all(np.diff(Q3) > 0) and np.all(np.diff(Q4) < 0)


# --------------------------------------------------------------------------------------
# right-hand side and I/O system
# --------------------------------------------------------------------------------------


def test_rhs_vectorised_matches_single():
    rng = np.random.default_rng(0)
    X = rng.uniform([-0.05, -0.1, -5e4, -5e4], [0.03, 0.1, 5e6, 5e6], size=(7, 4))
    w = rng.uniform(-300, 300, size=7)
    d = rng.uniform(-500, 500, size=7)
    batch = mmp_rhs(X, w, d)
    assert batch.shape == (7, 4)
    for k in range(7):
        np.testing.assert_array_equal(batch[k], mmp_rhs(X[k], w[k], d[k]))
    # scalar inputs broadcast over the batch
    np.testing.assert_array_equal(mmp_rhs(X, 10.0, 0.0)[3], mmp_rhs(X[3], 10.0, 0.0))


def test_rhs_at_rest_and_piston_equation():
    # at rest with the reservoir pressure everywhere: nothing moves
    np.testing.assert_allclose(mmp_rhs(np.zeros(4), 0.0), 0.0, atol=1e-12)
    # (1): m_p a = A_h P_h - A_r P_r - B_v v - K_sp x - F_frc - d; v = 0 -> no friction
    x = np.array([0.01, 0.0, 2e5, 1e5])
    a = mmp_rhs(x, 0.0, 25.0)[1]
    expected = (P.A_h * 2e5 - P.A_r * 1e5 - P.K_sp * 0.01 - 25.0) / P.m_p
    assert a == pytest.approx(expected, rel=1e-12)
    # (3) at v = v_st / sqrt(2): the Stribeck term peaks at F_brk - F_C
    v = P.v_st / math.sqrt(2)
    f_frc = -P.m_p * mmp_rhs(np.array([0.0, v, 0.0, 0.0]), 0.0)[1] - P.B_v * v
    assert f_frc == pytest.approx(P.F_brk - P.F_C + P.F_C * math.tanh(1 / math.sqrt(2)))
    # (4)-(5), (9): pump flow from the rod line into the head line
    dx = mmp_rhs(np.zeros(4), 10.0)
    assert dx[2] == pytest.approx(P.beta_e / P.V_ch * P.D_p * 10.0, rel=1e-6)
    assert dx[3] < 0
    # the pump saturates at omega_max
    np.testing.assert_array_equal(mmp_rhs(np.zeros(4), 1e4), mmp_rhs(np.zeros(4), P.omega_max))


def test_nonlinear_iosystem_agrees_with_rhs():
    sys = mmp_physical_model(outputs=("P_r", "position", "velocity"), name="plant")
    assert isinstance(sys, control.NonlinearIOSystem)
    assert sys.isctime()
    assert sys.state_labels == ["x_p", "v_p", "P_h", "P_r"]
    assert sys.input_labels == ["omega", "d"]
    assert sys.output_labels == ["P_r", "position", "velocity"]
    assert sys.name == "plant"
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.uniform([-0.05, -0.1, -5e4, -5e4], [0.03, 0.1, 5e6, 5e6])
        u = rng.uniform([-300, -500], [300, 500])
        np.testing.assert_array_equal(sys.dynamics(0.0, x, u), mmp_rhs(x, u[0], u[1]))
        np.testing.assert_array_equal(sys.output(0.0, x, u), x[[3, 0, 1]])


@pytest.mark.parametrize(
    "outputs, message",
    [
        (("position", "force"), r"unknown output 'force'; allowed outputs are"),
        (("pressure",), r"allowed outputs are \['P_h', 'P_r', 'position', 'velocity'\]"),
        ((), "at least one"),
        (("P_h", "P_h"), "must not repeat"),
    ],
)
def test_output_selection_errors(outputs, message):
    with pytest.raises(ValueError, match=message):
        mmp_physical_model(outputs=outputs)
    with pytest.raises(ValueError, match=message):
        linearize_mmp(None, np.zeros(4), outputs=outputs)
    with pytest.raises(ValueError, match=message):
        MMPDiscrete().simulate(np.zeros(4), np.zeros(3), outputs=outputs)


def test_single_output_name_string():
    assert mmp_physical_model(outputs="P_h").output_labels == ["P_h"]


def test_argument_errors():
    with pytest.raises(ValueError,
                       match=r"x must have shape \(4,\) or \(N, 4\).*found shape \(3,\)"):
        mmp_rhs(np.zeros(3), 0.0)
    with pytest.raises(ValueError, match=r"omega must be a scalar or have shape \(2,\).*\(3,\)"):
        mmp_rhs(np.zeros((2, 4)), np.zeros(3))
    with pytest.raises(ValueError, match=r"d must be a scalar when x has shape \(4,\)"):
        mmp_rhs(np.zeros(4), 0.0, np.zeros(2))
    with pytest.raises(ValueError, match="x must be finite"):
        mmp_rhs(np.array([0.0, np.nan, 0.0, 0.0]), 0.0)
    with pytest.raises(ValueError, match="omega must be finite"):
        mmp_step(np.zeros(4), np.inf)
    with pytest.raises(TypeError, match="params must be an MMPParameters"):
        mmp_rhs(np.zeros(4), 0.0, 0.0, {"m_p": 1.0})
    with pytest.raises(ValueError, match="Ts must be a positive finite number"):
        mmp_step(np.zeros(4), 0.0, Ts=0.0)
    with pytest.raises(ValueError, match="substeps must be a positive integer; found 0"):
        MMPDiscrete(substeps=0)
    with pytest.raises(ValueError, match="method must be one of"):
        mmp_step(np.zeros(4), 0.0, method="euler")
    with pytest.raises(ValueError, match=r"omega must have shape \(T,\) or \(2, T\)"):
        MMPDiscrete().simulate(np.zeros((2, 4)), np.zeros((3, 5)))
    with pytest.raises(ValueError, match="x_op must have shape"):
        linearize_mmp(None, np.zeros((2, 4)))


# --------------------------------------------------------------------------------------
# rest states and linearisation
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("position, d", [(0.0, 0.0), (0.02, 0.0), (0.035, 0.0),
                                         (-0.03, 0.0), (0.01, 150.0), (0.01, -150.0)])
def test_equilibrium_holds(position, d):
    xeq, ueq = mmp_equilibrium(P, position=position, d=d)
    assert xeq.shape == (4,) and ueq.shape == (2,)
    assert xeq[0] == position and xeq[1] == 0.0 and ueq[1] == d
    # the spring force and the load balanced by A_h P_h - A_r P_r, (1)-(2)
    assert P.A_h * xeq[2] - P.A_r * xeq[3] == pytest.approx(P.K_sp * position + d,
                                                            rel=1e-9, abs=1e-9)
    # a true rest point: rhs ~ 0
    dx = mmp_rhs(xeq, ueq[0], ueq[1])
    assert np.all(np.abs(dx) / np.array([1e-6, 1e-6, 1e-2, 1e-2]) < 1.0), dx
    # only leakage to make up: a tiny pump speed
    assert abs(ueq[0]) < 0.1
    # valve logic: the unloaded side sits at the reservoir, the loaded side carries it
    F = P.K_sp * position + d
    if F > 0:
        assert abs(xeq[3] - P.P_res) < 1.0 and xeq[2] > P.P_res
    elif F < 0:
        assert abs(xeq[2] - P.P_res) < 1.0 and xeq[3] > P.P_res


def test_equilibrium_is_a_rest_point_of_the_simulator():
    positions = [0.02, -0.03]
    X0, U = zip(*(mmp_equilibrium(P, x) for x in positions))
    r = MMPDiscrete().simulate(np.array(X0), np.outer([u[0] for u in U], np.ones(200)))
    drift = np.abs(r.states[:, :, -1] - np.array(X0).T)
    assert np.all(drift[0] < 1e-8) and np.all(drift[2:] < 1.0), drift


def test_equilibrium_errors():
    with pytest.raises(ValueError, match=r"position must lie between the end stops "
                                         r"x_min = -0.155 m and x_max = 0.037 m"):
        mmp_equilibrium(P, position=0.04)
    with pytest.raises(ValueError, match="position must be a finite real number"):
        mmp_equilibrium(P, position=float("nan"))


def test_linearisation_matches_the_simulator():
    xeq, ueq = mmp_equilibrium(P, 0.02)
    sysd = linearize_mmp(P, xeq, ueq[0], Ts=1e-3, outputs=("position", "P_h", "P_r"))
    assert sysd.isdtime(strict=True) and sysd.dt == 1e-3
    assert sysd.input_labels == ["omega", "d"]
    assert sysd.state_labels == ["x_p", "v_p", "P_h", "P_r"]
    np.testing.assert_array_equal(sysd.C, np.eye(4)[[0, 2, 3]])
    np.testing.assert_array_equal(sysd.D, 0.0)
    # oracle: the Jacobian of one simulator sample (central differences)
    h = np.array([1e-7, 1e-6, 1.0, 1.0])
    Ad = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h[j]
        Ad[:, j] = (mmp_step(xeq + e, ueq[0], substeps=32)
                    - mmp_step(xeq - e, ueq[0], substeps=32)) / (2 * h[j])
    Bd = np.column_stack([
        (mmp_step(xeq, ueq[0] + du, ueq[1] + dd, substeps=32)
         - mmp_step(xeq, ueq[0] - du, ueq[1] - dd, substeps=32)) / (2 * (du + dd))
        for du, dd in ((0.1, 0.0), (0.0, 1.0))
    ])
    S = np.diag(SCALE)
    Si = np.linalg.inv(S)
    np.testing.assert_allclose(Si @ sysd.A @ S, Si @ Ad @ S, atol=2e-3)
    col = np.abs(Si @ Bd).max(axis=0)
    np.testing.assert_allclose(Si @ sysd.B / col, Si @ Bd / col, atol=2e-3)
    # at rest the linearisation is stable
    assert np.all(np.abs(np.linalg.eigvals(sysd.A)) < 1.0)


def _scaled_observability_sv(params, position):
    xeq, ueq = mmp_equilibrium(params, position)
    sysd = linearize_mmp(params, xeq, ueq[0], outputs=("P_h", "P_r"))
    S = np.diag([1e-2, 1e-1, 1e6, 1e6])  # cm, dm/s, MPa
    O = control.obsv(np.linalg.solve(S, sysd.A @ S), sysd.C @ S / 1e6)
    return np.linalg.svd(O, compute_uv=False)


@pytest.mark.parametrize("position", [0.0, 0.02, -0.02])
def test_observable_from_the_pressures_alone(position):
    # position + chamber-pressure configuration: the pressures alone already observe
    # the whole state, because the spring K_sp x_p of (2) enters the piston
    # acceleration, which the pressures see through (4)-(5)
    sv = _scaled_observability_sv(P, position)
    assert sv[-1] / sv[0] > 5e-4, sv  # measured: 4.4e-3, 1.2e-3, 3.7e-3
    # without the spring, x_p is unobservable from the pressures (rank 3)
    sv0 = _scaled_observability_sv(dataclasses.replace(P, K_sp=0.0), position)
    assert sv0[-1] / sv0[0] < 1e-9, sv0


# --------------------------------------------------------------------------------------
# physical sanity in simulation
# --------------------------------------------------------------------------------------


def test_pump_direction_and_pressures_in_normal_operation():
    omegas = np.array([-60.0, -20.0, 0.0, 20.0, 60.0])
    r = MMPDiscrete().simulate(np.zeros((5, 4)), np.outer(omegas, np.ones(300)))
    x, v, P_h, P_r = r.states
    assert r.states.shape == (4, 5, 300)
    np.testing.assert_array_equal(np.sign(x[:, -1]), np.sign(omegas))
    np.testing.assert_array_equal(np.sign(v[:, -1]), np.sign(omegas))
    # absolute pressures stay positive: no cavitation in normal operation
    assert np.all(P_h + P.P_atm > 0.5 * P.P_atm) and np.all(P_r + P.P_atm > 0.5 * P.P_atm)
    # extension: the head chamber carries the load, the rod line sits near the reservoir
    assert np.all(P_h[3:, -1] > 1e4) and np.all(np.abs(P_r[3:, -1] - P.P_res) < 2e4)
    # retraction: the other way round
    assert np.all(P_r[:2, -1] > 1e4) and np.all(np.abs(P_h[:2, -1] - P.P_res) < 2e4)
    # omega = 0: nothing moves
    np.testing.assert_allclose(r.states[:, 2, -1], 0.0, atol=1e-9)


def test_steady_piston_speed_per_pump_speed():
    omegas = np.array([30.0, 100.0, -30.0])
    r = MMPDiscrete().simulate(np.zeros((3, 4)), np.outer(omegas, np.ones(250)))
    v_end = r.states[1, :, -50:].mean(axis=1)
    # extension: D_p / A_h, to within 0.2 %
    np.testing.assert_allclose(v_end[:2], P.piston_speed_per_pump_speed * omegas[:2],
                               rtol=2e-3)
    # ... and exactly once the internal leakage (6) and the oil compressed by the
    # rising spring force are accounted for: A_h v + Q_i + (V_h / beta_e) dP_h/dt =
    # D_p omega with dP_h/dt = K_sp v / A_h
    x, _, P_h, P_r = r.states[:, :2, -25]
    Q_i = P.C_leak * (P_h - P_r)
    V_h = P.V_ch + P.A_h * x
    v_model = (P.D_p * omegas[:2] - Q_i) / (P.A_h + V_h * P.K_sp / (P.beta_e * P.A_h))
    np.testing.assert_allclose(v_end[:2], v_model, rtol=2e-4)
    # retraction against friction: D_p / A_r (check valve v1 piloted open)
    assert v_end[2] == pytest.approx(P.piston_speed_per_pump_speed_retract * omegas[2],
                                     rel=2e-3)


def test_disturbance_opposes_extension():
    r = MMPDiscrete().simulate(np.zeros((2, 4)), np.zeros(100), np.outer([500.0, -500.0],
                                                                       np.ones(100)))
    x_end = r.states[0, :, -1]
    assert x_end[0] < 0 < x_end[1]


def test_released_piston_settles_and_is_held():
    # omega = 0, no load, a moving piston and unbalanced pressures: it stops, and the
    # check valves hold it (hydraulic lock), creeping only by the leakage (6)
    x0 = np.array([0.01, 0.02, 0.0, 0.0])
    r = MMPDiscrete().simulate(x0, np.zeros(500))
    x, v, P_h, P_r = r.states
    assert abs(v[-1]) < 1e-5 and np.abs(v[-100:]).max() < 1e-5
    assert abs(x[-1] - 0.01) < 1e-3
    assert P_h[-1] == pytest.approx(P.K_sp * x[-1] / P.A_h, rel=0.01)
    creep = -P.C_leak * (P_h[-1] - P_r[-1]) / P.A_h
    assert v[-1] == pytest.approx(creep, rel=0.05)
    # the total energy (kinetic + spring + hydraulic) decreased
    def energy(s):
        V_h = P.V_ch + P.A_h * s[0]
        V_r = P.V_cr - P.A_r * s[0]
        return (0.5 * P.m_p * s[1] ** 2 + 0.5 * P.K_sp * s[0] ** 2
                + s[2] ** 2 * V_h / (2 * P.beta_e) + s[3] ** 2 * V_r / (2 * P.beta_e))
    assert energy(r.states[:, -1]) < energy(x0)


def test_relief_valve_limits_the_pressure():
    # a load force ramping to 10 kN (7.7 MPa on A_h) against the pump
    T = 350
    t = np.arange(T) * PAPER_TS
    d = np.minimum(t / 0.3, 1.0) * 10e3
    omega = np.full(T, 50.0)
    X = MMPDiscrete().simulate(np.zeros(4), omega, d).states
    assert P.p_set < X[2].max() <= P.p_relief_full
    assert X[1, -1] < 0  # the load wins: the piston is pushed back through v3
    # without the relief valve the head pressure carries the whole load
    no_relief = MMPParameters(p_set=5e7)
    X = MMPDiscrete(no_relief).simulate(np.zeros(4), omega, d).states
    assert X[2].max() > P.p_relief_full and X[2].max() == pytest.approx(
        (10e3 + P.K_sp * X[0, -1]) / P.A_h, rel=0.02)


# --------------------------------------------------------------------------------------
# end stops, cavitation floor, step-size control
# --------------------------------------------------------------------------------------


def test_end_stop_holds_the_piston_within_the_stroke():
    # an 8 kN force pulling the rod out (beyond the rod side's relief force, 6.6 kN),
    # the pump idle; and the pump at full speed extending, then retracting
    T = 1200
    x0 = mmp_equilibrium(P, 1.5e-3)[0]
    omega = np.array([np.zeros(T), np.full(T, P.omega_max), np.full(T, -P.omega_max)])
    d = np.array([np.full(T, -8e3), np.zeros(T), np.zeros(T)])
    r = MMPDiscrete().simulate(np.tile(x0, (3, 1)), omega, d,
                               outputs=("position", "velocity", "P_h", "P_r"))
    x, v, P_h, P_r = r.outputs
    # the piston stops at the stop, penetrating by about force / K_stop
    assert x[0].max() <= P.x_max + 8e3 / P.K_stop + P.delta_stop
    assert x[1].max() <= P.x_max + P.p_relief_full * P.A_h / P.K_stop + P.delta_stop
    assert x[2].min() >= P.x_min - P.p_relief_full * P.A_r / P.K_stop - P.delta_stop
    assert x[0, -1] > P.x_max and x[1, -1] > P.x_max and x[2, -1] < P.x_min  # in contact
    assert np.all(np.abs(v[:, -100:]) < 1e-4)  # at rest against the stops
    # the pump's pressure builds up against the relief valves: the head side's when
    # extending, the rod side's when retracting
    assert P.P_res + P.p_set < P_h[1, -1] <= P.p_relief_full
    assert P.P_res + P.p_set < P_r[2, -1] <= P.p_relief_full
    # without stops the same force pulls the piston beyond the stroke
    free = MMPDiscrete(MMPParameters(K_stop=0.0, B_stop=0.0)).simulate(x0, omega[0], d[0])
    assert free.outputs.max() > P.stroke_limits[1]


def test_pressure_never_below_the_vapour_pressure_under_a_step_load():
    # 12 kN step loads both ways from rest (beyond the relief forces): the piston is
    # driven through a relief valve faster than the check valve refills the other
    # chamber, which cavitates
    T = 400
    x0 = mmp_equilibrium(P, 1.5e-3)[0]
    d = np.outer([12e3, -12e3], np.arange(T) >= 50)
    r = MMPDiscrete().simulate(np.tile(x0, (2, 1)), np.zeros((2, T)), d,
                               outputs=("P_h", "P_r"))
    acting = r.outputs
    assert P.pressure_floor == P.P_vap - P.P_atm
    assert acting.min() >= P.pressure_floor  # never below the vapour pressure
    # the floor did act: each run's low-pressure chamber reached the vapour pressure,
    # and its pressure state fell below the floor (a vapour volume to be refilled)
    assert np.all(acting.min(axis=(0, 2)) < P.pressure_floor + 1.0)
    assert np.all(r.states[2:].min(axis=(0, 2)) < P.pressure_floor - P.p_cav)
    states = r.states.transpose(1, 2, 0).reshape(-1, 4)
    np.testing.assert_array_equal(acting.transpose(1, 2, 0).reshape(-1, 2),
                                  mmp.mmp_chamber_pressures(states))
    # above the transition the floor is the identity (normal operation unchanged)
    x = np.array([[0.0, 0.0, P.pressure_floor + P.p_cav, 5e6]])
    np.testing.assert_array_equal(mmp.mmp_chamber_pressures(x), x[:, 2:])


def test_cavitation_floor_is_continuously_differentiable():
    p = P
    z = np.linspace(-3 * p.p_cav, 3 * p.p_cav, 6001)  # margin above the vapour pressure
    states = np.zeros((z.size, 4))
    states[:, 2] = z + p.pressure_floor
    f = mmp.mmp_chamber_pressures(states)[:, 0] - p.pressure_floor
    assert np.all(f >= 0) and np.all(np.diff(f) >= 0)
    np.testing.assert_allclose(f[z >= p.p_cav], z[z >= p.p_cav], rtol=0, atol=1e-9)
    assert np.all(f[z <= -p.p_cav] == 0.0)
    slope = np.diff(f) / np.diff(z)  # 0 below, 1 above, linear in between: no jump
    assert np.abs(np.diff(slope)).max() < 2e-3
    # the effective bulk modulus: dP/dt = beta_e m'(z) Q / V, m' = sqrt(f / p_cav) inside
    inside = (z[:-1] > -p.p_cav) & (z[1:] < p.p_cav)
    mid = 0.5 * (f[:-1] + f[1:])[inside]
    np.testing.assert_allclose(slope[inside], np.sqrt(mid / p.p_cav), atol=2e-3)


def test_step_size_control_completes_a_run_that_fails_without_it():
    # from rest, the pump reversed at full speed at the default 4 sub-steps: the
    # simplified Newton iteration does not converge in the first samples (the rod side
    # pressurises by MPa within a sub-step); halving the sub-step gets it through
    x0 = mmp_equilibrium(P, 1.5e-3)[0]
    omega = np.full(400, -P.omega_max)
    for backend in ("numpy", "auto"):
        with pytest.raises(FloatingPointError, match="did not converge .* sub-step halved "
                                                     "0 times"):
            MMPDiscrete(max_halvings=0, backend=backend).simulate(x0, omega)
        plant = MMPDiscrete(backend=backend)
        assert plant.retries == 0
        r = plant.simulate(x0, omega)
        assert plant.retries > 0 and np.all(np.isfinite(r.states))
        assert r.states[0, -1] < -0.05  # it retracted
        retries = plant.retries
        assert plant.retries == retries
    # the retries of each step, per run, from mmp_step: the same as the simulation's
    plant = MMPDiscrete()
    plant.simulate(x0, omega[:11])
    x, total = np.tile(x0, (2, 1)), np.zeros(2, int)
    for _ in range(10):
        x, n = mmp_step(x, [-P.omega_max, 0.0], return_retries=True)
        total += n
    assert total.tolist() == [plant.retries, 0] and plant.retries > 0
    with pytest.raises(ValueError, match=r"max_halvings must be an integer in \[0, 30\]; "
                                         "found -1"):
        mmp_step(x0, 0.0, max_halvings=-1)


def test_stress_campaign_completes():
    # every fault kind and 2-mm sensor steps (the PID's derivative kick), with and
    # without compensation, under random loads up to the head side's relief force
    from sftc.campaign import DEFAULT_FAULTS, Campaign, FaultSpec, run_campaign
    from sftc.casestudy import DISTURBANCE_FORCE

    steps = (FaultSpec("step+2mm", "bias", {"magnitude": 2.0}),
             FaultSpec("step-2mm", "bias", {"magnitude": -2.0}))
    c = Campaign(configs=("dual-sensor",), estimators=("uio", "none"),
                 faults=tuple(DEFAULT_FAULTS) + steps, seeds=2, t_final=1.0,
                 disturbance_amplitude=P.p_set * P.A_h / DISTURBANCE_FORCE)
    res = run_campaign(c, progress=False)
    assert len(res) == 36
    assert [f"{r['estimator']} {r['fault']} {r['seed']}: {r['error']}"
            for r in res if r["status"] != "ok"] == []


# --------------------------------------------------------------------------------------
# the discrete form: convergence and agreement with solve_ivp
# --------------------------------------------------------------------------------------


def test_substep_convergence_over_one_second():
    T = 1000
    t = np.arange(T) * PAPER_TS
    omega = 40.0 * np.sin(2 * np.pi * t)
    runs = {n: MMPDiscrete(substeps=n).simulate(np.zeros(4), omega).states
            for n in (1, 2, 4, 8)}
    diffs = [np.abs(runs[a] - runs[b]).max(axis=1) for a, b in ((1, 2), (2, 4), (4, 8))]
    # measured: x 1.1e-7, 1.5e-8, 4.2e-9 m; P_h 553, 125, 34 Pa
    for coarse, fine in zip(diffs[:-1], diffs[1:]):
        assert np.all(fine < 0.6 * coarse), (coarse, fine)
    assert diffs[-1][0] < 1e-8 and diffs[-1][2] < 100.0


def _solve_ivp_reference(omega, d):
    """LSODA, rtol 1e-10, restarted at every change of the piecewise-constant input."""
    T = len(omega)
    cuts = [0] + [k for k in range(1, T) if omega[k] != omega[k - 1] or d[k] != d[k - 1]]
    cuts.append(T)
    X = [np.zeros(4)]
    for a, b in zip(cuts[:-1], cuts[1:]):
        sol = solve_ivp(lambda t, x: mmp_rhs(x, omega[a], d[a]), (a * PAPER_TS, b * PAPER_TS),
                        X[-1], method="LSODA", t_eval=np.arange(a + 1, b + 1) * PAPER_TS,
                        rtol=1e-10, atol=[1e-12, 1e-11, 1e-4, 1e-4])
        assert sol.success, sol.message
        X.extend(sol.y.T)
    return np.array(X[:T]).T


def test_default_discrete_form_agrees_with_solve_ivp():
    omega, d = reversal_profile(500)
    ref = _solve_ivp_reference(omega, d)
    X = MMPDiscrete().simulate(np.zeros(4), omega, d).states
    err = np.abs(X - ref).max(axis=1)
    # a 60 rad/s pump reversal within one sample, the harshest case tried;
    # measured: 3.9e-7 m, 1.5e-4 m/s, 0.19 kPa, 1.7 kPa
    assert err[0] < 1e-6 and err[1] < 5e-4 and err[2] < 1e3 and err[3] < 5e3, err
    # and the travel is of the order of millimetres
    assert np.abs(ref[0]).max() > 2e-3


def test_rk4_needs_many_more_substeps():
    # near the rod end the open check valve relaxes at ~1.5e5 1/s: at 4 sub-steps
    # (h = 250 us) explicit RK4 is unstable there (the valve then closes and the result
    # chatters with the rod pressure in the MPa), while the implicit default stays at rest
    x0, u0 = mmp_equilibrium(P, 0.035)
    A, _ = mmp_jacobian(x0, *u0)
    assert np.linalg.eigvals(A).real.min() < -1e5
    x_default, x_rk4 = x0, x0
    for _ in range(20):
        x_default = mmp_step(x_default, u0[0])
        x_rk4 = mmp_step(x_rk4, u0[0], substeps=4, method="rk4")
    assert np.abs((x_default - x0) / SCALE).max() < 1e-3
    assert np.abs((x_rk4 - x0) / SCALE).max() > 1.0
    # at 100 sub-steps (h = 10 us) RK4 is stable and agrees
    x = x0
    for _ in range(5):
        x = mmp_step(x, u0[0], substeps=100, method="rk4")
    assert np.abs((x - x0) / SCALE).max() < 1e-3


def test_batch_equals_single_runs():
    omegas = np.array([-25.0, 5.0, 40.0])
    batch = MMPDiscrete().simulate(np.zeros((3, 4)), np.outer(omegas, np.ones(60))).states
    for k, w in enumerate(omegas):
        single = MMPDiscrete().simulate(np.zeros(4), np.full(60, w)).states
        np.testing.assert_allclose(batch[:, k] / SCALE[:, None], single / SCALE[:, None],
                                   rtol=0, atol=1e-6)


def test_simulate_returns_time_response():
    r = MMPDiscrete().simulate(np.zeros(4), np.full(10, 5.0), outputs=("position", "P_h"))
    assert isinstance(r, control.TimeResponseData)
    np.testing.assert_allclose(r.time, np.arange(10) * 1e-3)
    assert r.output_labels == ["position", "P_h"]
    np.testing.assert_array_equal(r.outputs, r.states[[0, 2]])
    assert r.inputs.shape == (2, 10)
    # the state at sample k + 1 follows from the input at sample k
    np.testing.assert_array_equal(r.states[:, 1], MMPDiscrete().step(np.zeros(4), 5.0))


# --------------------------------------------------------------------------------------
# the paper's model, (16) and section 4.3.1
# --------------------------------------------------------------------------------------


def test_paper_model_matrices():
    sys = mmp_paper_model()
    assert isinstance(sys, control.StateSpace)
    assert sys.dt == PAPER_TS == 1e-3
    np.testing.assert_array_equal(sys.A, [[1, 0.001, 0], [0, 0.9998, 0.0005],
                                          [0, -0.2911, 0.2311]])
    np.testing.assert_allclose(sys.B, [[1e-3 * 20.0], [0.0], [0.0]])
    np.testing.assert_array_equal(sys.C, [[1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(sys.D, [[0.0]])
    assert sys.input_labels == ["u"] and sys.output_labels == ["y"]
    assert sys.state_labels == ["x[0]", "x[1]", "x[2]"]
    np.testing.assert_array_equal(sys.Dd, [[0.0], [0.0], [1.0]])
    np.testing.assert_array_equal(mmp_paper_disturbance_matrix(), sys.Dd)
    eig = np.sort(np.linalg.eigvals(sys.A).real)
    np.testing.assert_allclose(eig, [0.23129, 0.99961, 1.0], atol=1e-4)
    np.testing.assert_allclose(mmp_paper_model(K_v=5.0).B[0, 0], 5e-3)
    Dd = np.array([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(mmp_paper_model(Dd=Dd).Dd, Dd)


def test_paper_model_reachability():
    # with B in the position row, only the integrator mode 1.0 is reachable (A e1 = e1):
    # stabilisable, since the other modes are stable
    sys = mmp_paper_model()
    assert np.linalg.matrix_rank(control.ctrb(sys.A, sys.B)) == 1
    # the printed B_k = 0 leaves nothing reachable
    assert not np.any(mmp.PAPER_B)


def test_paper_model_errors():
    with pytest.raises(ValueError, match=r"Dd must be a 3 x q matrix; found shape \(2, 1\)"):
        mmp_paper_model(Dd=np.zeros((2, 1)))
    with pytest.raises(ValueError, match="K_v must be a finite real number"):
        mmp_paper_model(K_v=float("nan"))
    with pytest.raises(ValueError, match="method must be 'euler' or 'zoh'"):
        mmp_paper_formula_model(method="tustin")


def test_paper_constants_are_transcribed_not_trusted():
    for name in ("PAPER_A", "PAPER_C", "PAPER_FS", "PAPER_SIGMA", "PAPER_H", "PAPER_Q_N",
                 "PAPER_P_N", "PAPER_L1", "PAPER_L", "PAPER_F_N"):
        value = getattr(mmp, name)
        assert value.ndim == 2 and not value.flags.writeable, name
    np.testing.assert_array_equal(mmp.PAPER_FS, [[1.0]])
    np.testing.assert_array_equal(PAPER_L1.ravel(), [-6.2519e02, -9.3052e-02, 9.2219e-02,
                                                     6.2509e02])
    # what NOTES.md section 1 says about them
    assert np.linalg.matrix_rank(PAPER_P_N) == 3  # singular: rows 1 and 4 equal
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(PAPER_F_N).real),
                               [0.1, 0.2313, 0.9996, 1.0], atol=1e-4)
    assert np.abs(PAPER_L).max() < 1e-12  # L = L1 + L2 = 0
    np.testing.assert_allclose(PAPER_F_N @ PAPER_H, -PAPER_L1, rtol=2e-3)  # F H = -L1


def test_formula_16_does_not_give_the_printed_matrix():
    g1, g2 = mmp_paper_gammas(P)
    assert g1 == pytest.approx((P.B_v + P.F_C / P.v_st) / P.m_p)
    assert g2 == pytest.approx(P.K_sp / P.m_p)
    euler = mmp_paper_formula_model(P)
    np.testing.assert_allclose(euler.A, [[1, 1e-3, 0], [0, 1, 1e-3],
                                         [0, -1e-3 * g2, 1 - 1e-3 * g1]])
    assert euler.A[2, 1] == pytest.approx(-0.2383)
    assert abs(euler.A[2, 1] - PAPER_A[2, 1]) > 0.05  # printed -0.2911
    assert euler.A[1, 1] == 1.0 != PAPER_A[1, 1]  # printed 0.9998
    # the printed A_k and F_n fit a ZOH discretisation of (15) instead
    zoh = mmp_paper_formula_model(P, method="zoh", gamma1=1464.4, gamma2=554.5)
    np.testing.assert_allclose(zoh.A, PAPER_A, atol=5e-5)  # A_k is it, rounded
    np.testing.assert_allclose(zoh.A[:, 1:], PAPER_F_N[:3, 1:3], rtol=2e-3)
    assert zoh.B[0, 0] == pytest.approx(20.0 * 1e-3, rel=1e-9)
    # with the default parameters the ZOH gives the printed A_k[2, 2] too
    assert mmp_paper_formula_model(P, method="zoh").A[2, 2] == pytest.approx(0.2311, abs=2e-4)


def test_public_helpers_refuse_bad_arguments_naming_them():
    from sftc.plants.mmp import mmp_step, mmp_valve_flows

    # were numpy's conversion error and silent NaN flows
    with pytest.raises(TypeError, match=r"P_h must be a number or an array of numbers \[Pa\]; "
                                        r"found str"):
        mmp_valve_flows("x", 1e5)
    with pytest.raises(ValueError, match="P_r must be finite"):
        mmp_valve_flows(1e5, np.nan)
    with pytest.raises(ValueError, match=r"P_h and P_r must have broadcastable shapes"):
        mmp_valve_flows(np.zeros(2), np.zeros(3))
    with pytest.raises(TypeError, match="name must be a str; found int"):
        mmp_physical_model(name=3)
    x0, _ = mmp_equilibrium(position=1.5e-3)
    # "no" was truthy: the retries were returned
    with pytest.raises(TypeError, match="return_retries must be True or False; found 'no'"):
        mmp_step(x0, 0.0, return_retries="no")
