"""The compiled MMP stepper (numba, the `fast` extra) equals the numpy reference."""

import dataclasses

import numpy as np
import pytest

from sftc import _kernels
from sftc.pid import PAPER_GAINS
from sftc.plants import mmp
from sftc.plants.mmp import _kernels as _mmp_kernels
from sftc.plants.mmp import MMPDiscrete, MMPParameters, mmp_step
from sftc.casestudy.scenario import paper_scenario

P = MMPParameters()
# agreement required after a sample and after 15 s: position [m], velocity [m/s], pressures [Pa]
ATOL = np.array([1e-9, 1e-9, 1e-3, 1e-3])


def _assert_close(a, b, atol=ATOL):
    diff = np.abs(np.asarray(a) - np.asarray(b))
    assert np.all(diff <= atol), f"max |diff| per state: {diff.reshape(-1, 4).max(0)}"


def _control_pressures(x, p=P):
    """Opening fractions of the check valves (10) and relief valves (11) at states x."""
    P_h, P_r = x[:, 2], x[:, 3]
    p1e = (p.P_res - P_h) + p.k_pv * (P_r - p.P_res)
    p2e = (p.P_res - P_r) + p.k_pv * (P_h - p.P_res)
    cv = np.clip((np.stack([p1e, p2e]) - p.p_crack) / (p.p_max - p.p_crack), 0, 1)
    rv = np.clip((np.stack([P_h, P_r]) - p.P_res - p.p_set) / p.p_reg, 0, 1)
    return cv, rv


def _random_states(rng, n, p=P):
    """States over the valve regimes: check valves closed, cracking (partly open), fully
    open, piloted open; relief valves closed, regulating, fully open; and in contact
    with an end stop, or with a pressure state in the cavitation floor or below it."""
    kind = rng.integers(0, 6, n)
    x = np.empty((n, 4))
    x[:, 0] = rng.uniform(-0.12, 0.035, n)
    x[:, 1] = rng.uniform(-0.08, 0.08, n) * rng.choice([1.0, 1e-3], n)  # incl. Stribeck zone
    # 0: pressures about the reservoir (suction, cracking): p_e across [p_crack, p_max]
    P_h = rng.uniform(-2.5e5, 1e5, n)
    P_r = rng.uniform(-2.5e5, 1e5, n)
    # 1: one line pressurised, the other piloted open or cracking
    P_h = np.where(kind == 1, rng.uniform(0, 3e6, n), P_h)
    P_r = np.where(kind == 1, rng.uniform(-1e5, 3e4, n), P_r)
    # 2, 3: head or rod line about the relief setting, regulating or fully open
    hi = rng.uniform(p.p_set - 2e5, p.p_relief_full + 3e5, n)
    P_h = np.where(kind == 2, hi, P_h)
    P_r = np.where(kind == 2, rng.uniform(-5e4, 5e4, n), P_r)
    P_r = np.where(kind == 3, hi, P_r)
    P_h = np.where(kind == 3, rng.uniform(-5e4, 5e4, n), P_h)
    # 4: at or in an end stop (penetration up to 0.2 mm); 5: one line cavitating
    stop = np.where(rng.random(n) < 0.5, p.x_max + rng.uniform(-5e-5, 2e-4, n),
                    p.x_min - rng.uniform(-5e-5, 2e-4, n))
    x[:, 0] = np.where(kind == 4, stop, x[:, 0])
    cav = p.pressure_floor + rng.uniform(-3e5, 2 * p.p_cav, n)
    head = rng.random(n) < 0.5
    P_h = np.where((kind == 5) & head, cav, P_h)
    P_r = np.where((kind == 5) & ~head, cav, P_r)
    x[:, 2], x[:, 3] = P_h, P_r
    return x


def _reference_runs(x, w, d, p=P, **kw):
    """The numpy reference run by run: the runs it integrates (some random states are
    too violent for 4 sub-steps) and their results."""
    ok = np.ones(len(x), bool)
    ref = np.full(x.shape, np.nan)
    for i in range(len(x)):
        try:
            ref[i] = mmp_step(x[i], w[i], d[i], p, backend="numpy", **kw)
        except FloatingPointError:
            ok[i] = False
    return ok, ref


def test_single_steps_at_random_states_incl_valve_regimes():
    pytest.importorskip("numba")
    rng = np.random.default_rng(5)
    n = 600
    x = _random_states(rng, n)
    w = rng.uniform(-400.0, 400.0, n)  # beyond omega_max: saturation too
    d = rng.uniform(-3e3, 3e3, n)
    ok, single = _reference_runs(x, w, d)
    assert ok.mean() > 0.9
    x, w, d, single = x[ok], w[ok], d[ok], single[ok]
    cv, rv = _control_pressures(x)
    assert np.sum((cv > 0) & (cv < 1)) > 50  # check valves cracking (partly open)
    assert np.sum(cv == 1) > 50  # fully open (plain or piloted)
    assert np.sum((rv > 0) & (rv < 1)) > 30 and np.sum(rv == 1) > 30  # relief valves open
    fast = mmp_step(x, w, d, backend="numba")  # >= 256 runs: the parallel kernel
    _assert_close(fast, single, ATOL * 1e-3)
    # a run's result does not depend on the batch (per-run Newton decisions)
    np.testing.assert_array_equal(mmp_step(x, w, d, backend="numpy"), single)
    for i in range(0, len(x), 37):  # the serial kernel
        np.testing.assert_array_equal(mmp_step(x[i], w[i], d[i], backend="numba"), fast[i])


def test_other_parameters_and_rk4():
    pytest.importorskip("numba")
    rng = np.random.default_rng(6)
    values = {f.name: getattr(P, f.name) * rng.uniform(0.9, 1.1) for f in dataclasses.fields(P)}
    # every field differs from the default (the end stops inside the scaled stroke)
    values.update(B_lam=0.995, P_res=2e4, x_min=-0.14, x_max=0.033)
    p = MMPParameters(**values)
    n = 80
    x = _random_states(rng, n, p)
    w, d = rng.uniform(-300.0, 300.0, n), rng.uniform(-2e3, 2e3, n)
    ok, single = _reference_runs(x, w, d, p)
    _assert_close(mmp_step(x[ok], w[ok], d[ok], p, backend="numba"), single[ok], ATOL * 1e-3)
    # explicit RK4 at a stable sub-step (h = 10 us), from rest states
    xs = np.array([mmp.mmp_equilibrium(p, pos)[0] for pos in (-0.05, 0.0, 0.02)])
    kw = dict(params=p, substeps=100, method="rk4")
    _assert_close(mmp_step(xs, [30.0, -30.0, 5.0], 50.0, backend="numba", **kw),
                  mmp_step(xs, [30.0, -30.0, 5.0], 50.0, backend="numpy", **kw), ATOL * 1e-3)


def _closed_loop(backend):
    """15 s of three PID loops as in the case study (``sftc.casestudy.MMPPlant``): the
    paper's reference, disturbance (1 kN per unit) and gains; run 1 with the paper's
    sensor fault on its measurement, run 2 with a 9.5 kN load pulse (50 ms ramps) that
    opens the head-side relief valve. Returns the final states and the largest P_h."""
    sc = paper_scenario(disturbance=True)
    ref, fault, dist = sc.reference(), sc.fault(), sc.disturbance_signal()
    dt = 1e-3
    K_u = 20.0 * P.A_h / (1e3 * P.D_p)  # omega per unit u, the case study's K_u
    Kp, Ki, Kd = PAPER_GAINS["Kp"], PAPER_GAINS["Ki"], PAPER_GAINS["Kd"]
    x = np.tile(mmp.mmp_equilibrium(P, 1.5e-3)[0], (3, 1))
    I = np.zeros(3)
    e_prev = None
    P_h_max = np.full(3, -np.inf)
    for k, t in enumerate(sc.timepts):
        e = ref[k] - (x[:, 0] * 1e3 + np.array([0.0, fault[k], 0.0]))  # [mm]
        e_prev = e if e_prev is None else e_prev
        I = I + Ki * dt * e
        u = Kp * e + I + Kd * (e - e_prev) / dt
        e_prev = e
        pulse = 9.5e3 * min(max(min(t - 7.0, 7.2 - t) / 0.05, 0.0), 1.0)
        d = np.array([1e3 * dist[k], 1e3 * dist[k], pulse])
        x = mmp_step(x, K_u * u, d, P, dt, mmp.DEFAULT_SUBSTEPS, mmp.DEFAULT_METHOD, backend)
        P_h_max = np.maximum(P_h_max, x[:, 2])
    return x, P_h_max


@pytest.mark.slow
def test_closed_loop_15s_agrees():
    pytest.importorskip("numba")
    fast, P_h_max = _closed_loop("numba")
    assert P_h_max[2] > P.P_res + P.p_set  # the relief valve opened
    ref, _ = _closed_loop("numpy")  # ~15 s: 15 000 numpy steps
    _assert_close(fast, ref)


def test_simulate_compiled_equals_numpy():
    pytest.importorskip("numba")
    t = np.arange(400) * 1e-3
    omega = np.outer([1.0, -1.0, 0.5], 60.0 * np.sin(15.0 * t))
    d = np.outer([0.0, 500.0, -800.0], np.ones(400))
    x0 = np.zeros((3, 4))
    a = MMPDiscrete(backend="numba").simulate(x0, omega, d, outputs=("position", "P_h"))
    b = MMPDiscrete(backend="numpy").simulate(x0, omega, d, outputs=("position", "P_h"))
    _assert_close(a.states.transpose(1, 2, 0), b.states.transpose(1, 2, 0), ATOL * 1e-3)
    np.testing.assert_array_equal(a.outputs, a.states[[0, 2]])
    one = MMPDiscrete(backend="numba").simulate(x0[0], omega[1], d[1])
    np.testing.assert_array_equal(one.states, a.states[:, 1])
    assert MMPDiscrete(backend="numba").step(x0[0], 5.0).shape == (4,)


def test_failures_raise_like_the_reference():
    pytest.importorskip("numba")
    # in the rod-end stop, high pressures, full pump: Newton fails at 4 sub-steps
    # without step-size control (the same update in both backends); and a state that
    # overflows explicit RK4
    x = np.array([[0.0, 0.0, 0.0, 0.0], [0.038, 0.1, 4.7e6, 2.7e6], [0.036, 0.1, 4.7e6, 2.7e6]])
    w, d = np.array([0.0, 390.0, 390.0]), np.array([0.0, 1e3, 1e3])
    x_inf = np.array([[1e306, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    messages = []
    for backend in ("numpy", "numba"):
        with pytest.raises(FloatingPointError, match=r"did not converge \(scaled Newton "
                                                     r"update .* after 8 iterations, sub-step "
                                                     r"halved 0 times\)") as err:
            mmp_step(x, w, d, backend=backend, max_halvings=0)
        messages.append(str(err.value))
        with pytest.raises(FloatingPointError, match="did not converge .* at sample 0"):
            MMPDiscrete(backend=backend, max_halvings=0).simulate(
                x, np.outer(w, np.ones(3)), np.outer(d, np.ones(3)))
        with np.errstate(all="ignore"), pytest.raises(FloatingPointError,
                                                      match="rk4 integration .* diverged"):
            mmp_step(x_inf, 0.0, method="rk4", backend=backend)
    assert messages[0] == messages[1]  # the largest failed update, of the same runs
    # with step-size control (the default) the sample completes, in both backends with
    # the same retries
    a, ra = mmp_step(x, w, d, backend="numpy", return_retries=True)
    b, rb = mmp_step(x, w, d, backend="numba", return_retries=True)
    assert ra.tolist() == rb.tolist() and ra[0] == 0 and ra[1] > 0 and ra[2] > 0
    _assert_close(b, a, ATOL * 1e-3)


def test_step_size_control_equal_in_both_backends():
    pytest.importorskip("numba")
    # random violent states (stops, cavitation, relief) under random pump speeds and
    # loads at 2 sub-steps, where many samples need retries
    rng = np.random.default_rng(11)
    n = 300
    x = _random_states(rng, n)
    w = rng.uniform(-400.0, 400.0, n)
    d = rng.uniform(-1.5e4, 1.5e4, n)
    ok = np.ones(n, bool)
    ref, rref = np.empty((n, 4)), np.empty(n, int)
    for i in range(n):  # one run at a time: the batch does not change a run's numbers
        try:
            ref[i], rref[i] = mmp_step(x[i], w[i], d[i], substeps=2, backend="numpy",
                                       return_retries=True)
        except FloatingPointError:
            ok[i] = False
    assert ok.mean() > 0.95 and np.sum(rref[ok] > 0) > 20
    fast, rfast = mmp_step(x[ok], w[ok], d[ok], substeps=2, backend="numba",
                           return_retries=True)
    np.testing.assert_array_equal(rfast, rref[ok])
    _assert_close(fast, ref[ok], ATOL * 1e-3)
    batch, rbatch = mmp_step(x[ok], w[ok], d[ok], substeps=2, backend="numpy",
                             return_retries=True)
    np.testing.assert_array_equal(batch, ref[ok])
    np.testing.assert_array_equal(rbatch, rref[ok])


def test_parameter_array_is_cached_and_read_only():
    p = MMPParameters(K_sp=1000.0)
    a = p._kernel_array
    assert a is p._kernel_array and not a.flags.writeable
    assert a.shape == (_mmp_kernels._NPARAM,) and np.all(np.isfinite(a))
    assert p == MMPParameters(K_sp=1000.0)  # the cache is no field
    assert "_kernel_array" not in {f.name for f in dataclasses.fields(p)}


def test_fallback_without_numba(monkeypatch):
    monkeypatch.setattr(_kernels, "_NUMBA", False)
    x = np.zeros((2, 4))
    np.testing.assert_array_equal(mmp_step(x, [10.0, -10.0]),
                                  mmp_step(x, [10.0, -10.0], backend="numpy"))
    r = MMPDiscrete().simulate(x[0], np.full(5, 10.0))
    np.testing.assert_array_equal(r.states[:, 1], mmp_step(x[0], 10.0, backend="numpy"))
    with pytest.raises(ImportError, match=r"sftc\[fast\]"):
        mmp_step(x, 0.0, backend="numba")
    with pytest.raises(ImportError, match=r"sftc\[fast\]"):
        MMPDiscrete(backend="numba")
    with pytest.raises(ImportError, match=r"sftc\[fast\]"):
        _mmp_kernels.get("step")


@pytest.mark.parametrize("backend", ["fast", "", None, "NUMBA"])
def test_bad_backend(backend):
    with pytest.raises(ValueError, match="backend must be one of 'auto', 'numba', 'numpy'"):
        mmp_step(np.zeros(4), 0.0, backend=backend)
    with pytest.raises(ValueError, match="backend must be one of"):
        MMPDiscrete(backend=backend)


def _dual_plant(monkeypatch, numba):
    """The two-sensor MMP plant, on the compiled stepper or (``numba=False``) numpy's."""
    from sftc.casestudy import MMPPlant

    if not numba:
        monkeypatch.setattr(_kernels, "_NUMBA", False)
    return MMPPlant(nsensors=2)


@pytest.mark.parametrize("numba", [True, False])
def test_plant_step_equals_mmp_step_and_checks(monkeypatch, numba):
    # MMPPlant.step skips mmp_step's conversions for float arrays of the right shapes
    # (the closed loop's): the same numbers, and the same checks of anything else
    from sftc.casestudy import DISTURBANCE_FORCE

    plant = _dual_plant(monkeypatch, numba)
    rng = np.random.default_rng(3)
    x = plant.initial_state() + rng.normal(size=(5, 4)) * [1e-4, 1e-3, 1e4, 1e4]
    u, d = rng.normal(size=5), rng.normal(size=5) * 0.01
    want = mmp_step(x, plant.K_u * u, DISTURBANCE_FORCE * d, plant.params, 1e-3,
                    plant.substeps, backend="auto" if numba else "numpy")
    np.testing.assert_array_equal(plant.step(x, u, d), want)
    np.testing.assert_array_equal(plant.step(x.tolist(), u, d), want)  # through mmp_step
    for bad, name in ((x, "d"), (x, "omega")):
        args = [bad, u, d]
        args[2 if name == "d" else 1] = np.where(np.arange(5) == 2, np.inf, 0.0)
        with pytest.raises(ValueError, match=f"{name} must be finite"):
            plant.step(*args)
    xb = x.copy()
    xb[1, 2] = np.nan
    with pytest.raises(ValueError, match="x must be finite"):
        plant.step(xb, u, d)
    with pytest.raises(ValueError, match=r"omega must be a scalar or have shape \(5,\)"):
        plant.step(x, u[:3], d)
    plant.substeps = 0  # the options are checked when they change
    with pytest.raises(ValueError, match="substeps must be a positive integer"):
        plant.step(x, u, d)


@pytest.mark.parametrize("numba", [True, False])
def test_step_and_jacobian_fast_path_and_checks(monkeypatch, numba):
    # float arrays of the right shapes go to the stepper without the conversions (the
    # compiled stepper checks finiteness as it reads them): the same states, Jacobians
    # and halvings as through the checks (lists), and bad input the same errors
    from sftc.casestudy import DISTURBANCE_FORCE

    plant = _dual_plant(monkeypatch, numba)
    rng = np.random.default_rng(11)
    x = _random_states(rng, 60)
    w, d = rng.uniform(-400.0, 400.0, 60), rng.uniform(-1.5e4, 1.5e4, 60)
    ok, _ = _reference_runs(x, w, d, substeps=plant.substeps)
    x, u, d = x[ok], w[ok] / plant.K_u, d[ok] / DISTURBANCE_FORCE
    _, r = mmp_step(x, plant.K_u * u, DISTURBANCE_FORCE * d, plant.params, 1e-3,
                    plant.substeps, return_retries=True)
    assert r.sum() > 0  # inputs violent enough for sub-step halvings
    y, J = plant.step_and_jacobian(x, u, d)
    assert plant.retries == r.sum()
    y2, J2 = plant.step_and_jacobian(x.tolist(), u.tolist(), d.tolist())  # checked path
    np.testing.assert_array_equal(y, y2)
    np.testing.assert_array_equal(J, J2)
    assert plant.retries == 2 * r.sum()
    np.testing.assert_array_equal(plant.step(x, u, d), y)
    for i, name in enumerate(("x", "u", "d")):
        args = [x.copy(), u.copy(), d.copy()]
        args[i].flat[3] = np.nan if i != 1 else np.inf
        with pytest.raises(ValueError, match=f"{name} must be finite"):
            plant.step_and_jacobian(*args)
    with pytest.raises(ValueError, match=r"u must be a scalar or have shape"):
        plant.step_and_jacobian(x, u[:3], d)


def test_kernel_rejects_non_finite_input():
    # the compiled step checks its inputs itself: a non-finite one raises NonFiniteInput
    # (a ValueError), not a result computed from it
    if not _kernels.numba_available():
        pytest.skip("numba not installed")
    x, w, d = np.tile(mmp.MMPPlant().initial_state(), (3, 1)), np.zeros(3), np.zeros(3)
    args = (P._kernel_array, 1e-3, 4, "sdirk2", 10)
    y, total = _mmp_kernels.step(x, w, d, *args, np.zeros(3, np.int64), total=True)
    assert y.shape == (3, 4) and total == 0
    for k, a in enumerate((x, w, d)):
        bad = [x.copy(), w.copy(), d.copy()]
        bad[k][1] = np.nan
        with pytest.raises(_mmp_kernels.NonFiniteInput):
            _mmp_kernels.step(*bad, *args, np.zeros(3, np.int64))


def _richardson(x, w, d, substeps):
    """Fourth-order Richardson extrapolation of central differences of the numpy stepper,
    steps 1e-4 and 5e-5 of the state scale (1 cm, 0.1 m/s, 1 MPa, 1 MPa)."""
    scale = np.array([1e-2, 1e-1, 1e6, 1e6])

    def central(h):
        J = np.empty((len(x), 4, 4))
        for j in range(4):
            e = np.zeros(4)
            e[j] = h * scale[j]
            J[:, :, j] = (mmp_step(x + e, w, d, substeps=substeps, backend="numpy")
                          - mmp_step(x - e, w, d, substeps=substeps, backend="numpy")) / (2 * e[j])
        return J

    return (4 * central(5e-5) - central(1e-4)) / 3


def _column_error(J, ref):
    """Per run, the largest error of a column relative to that column's largest entry."""
    return (np.abs(J - ref).max(axis=1) / np.abs(ref).max(axis=1)).max(axis=1)


@pytest.mark.parametrize("substeps, violent", [(4, False), (2, True)])
def test_tangent_of_the_stepper_in_both_backends(substeps, violent):
    # the Jacobian carried through the SDIRK2 sub-steps (halvings included): the states
    # are the plain stepper's, bitwise; the Jacobians of the two backends agree to the
    # rounding of the central-difference Jacobians of f they are made of; both agree
    # with Richardson-extrapolated central differences of the map
    from sftc.plants.mmp._stepping import _step_jacobian

    rng = np.random.default_rng(11 if violent else 4)
    n = 60
    x = _random_states(rng, n)
    w = rng.uniform(-400.0, 400.0, n) if violent else rng.uniform(-30.0, 30.0, n)
    d = rng.uniform(-1.5e4, 1.5e4, n) if violent else rng.uniform(-300.0, 300.0, n)
    ok, _ = _reference_runs(x, w, d, substeps=substeps)
    x, w, d = x[ok], w[ok], d[ok]
    yn, Jn, rn, hn = _step_jacobian(x, w, d, P, 1e-3, substeps, 10, False)
    y, r = mmp_step(x, w, d, substeps=substeps, backend="numpy", return_retries=True)
    np.testing.assert_array_equal(yn, y)
    np.testing.assert_array_equal(rn, r)
    assert hn == r.sum()
    assert np.sum(r > 0) > (3 if violent else 0)  # sub-steps halved in some runs
    ref = _richardson(x, w, d, substeps)
    err = _column_error(Jn, ref)
    # away from the valves' kinks (most random states): to 1e-5, typically 1e-8 (forward
    # differences of f, sqrt(eps) of rounding, gave 1e-6)
    assert np.mean(err < 1e-5) > 0.9 and np.median(err) < 1e-7, np.sort(err)
    if _kernels.numba_available():
        yk, Jk, rk, hk = _step_jacobian(x, w, d, P, 1e-3, substeps, 10, True)
        np.testing.assert_array_equal(yk, mmp_step(x, w, d, substeps=substeps,
                                                   backend="numba"))
        np.testing.assert_array_equal(rk, r)
        assert hk == r.sum()  # the kernel's own sum of the halvings
        # differences of f amplify the backends' rounding (ulps of exp, tanh) by
        # 1 / step: with central differences of relative step 1e-6, most columns agree
        # to 1e-10, all to 1e-7 (forward differences, step sqrt(eps): 1e-8 and 1e-4)
        err = _column_error(Jk, Jn)
        assert np.median(err) < 1e-9 and np.all(err < 1e-6), np.sort(err)
