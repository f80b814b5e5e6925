"""The compiled path (numba, the `fast` extra) equals the numpy reference path."""

import control as ct
import numpy as np
import pytest

import sftc
from sftc import _kernels
from sftc.pid import PAPER_GAINS
from sftc.casestudy.scenario import paper_scenario
from sftc.simulate import LinearPlant, simulate_closed_loop

FIELDS = ("position", "measured", "compensated", "feedback", "xhat", "shat", "residual",
          "control", "states")


def _assert_same(a, b, tol=1e-9):
    for f in FIELDS:
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=tol, err_msg=f)
    np.testing.assert_array_equal(a.alarm, b.alarm)


@pytest.fixture(scope="module")
def paper_cfg():
    from sftc import casestudy

    return casestudy.build_configuration("paper")


def _paper_args(cfg, N=4):
    sc = paper_scenario(disturbance=True)
    return dict(timepts=sc.timepts, reference=sc.reference(),
                fault=np.tile(sc.fault(), (N, 1)), Fs=cfg.Fs,
                disturbance=np.tile(sc.disturbance_signal(), (N, 1)) * np.arange(N)[:, None] % 2,
                initial_state=cfg.plant.initial, sftc=[True, False] * (N // 2), threshold=0.05)


def test_paper_scenario_fast_equals_reference(paper_cfg):
    pytest.importorskip("numba")
    args = _paper_args(paper_cfg)
    ref = simulate_closed_loop(paper_cfg.plant, paper_cfg.observer, PAPER_GAINS,
                               backend="numpy", **args)
    fast = simulate_closed_loop(paper_cfg.plant, paper_cfg.observer, PAPER_GAINS,
                                backend="numba", **args)
    _assert_same(ref, fast)


def test_paper_scenario_paper_residual_and_limits(paper_cfg):
    pytest.importorskip("numba")
    args = _paper_args(paper_cfg, N=2)
    gains = dict(PAPER_GAINS, output_limits=(-0.05, 0.05))  # saturating: clamping active
    kw = dict(args, residual="paper", threshold=0.01)
    ref = simulate_closed_loop(paper_cfg.plant, paper_cfg.observer, gains, backend="numpy", **kw)
    fast = simulate_closed_loop(paper_cfg.plant, paper_cfg.observer, gains, backend="numba", **kw)
    assert np.any(np.abs(ref.control) >= 0.05 - 1e-12)  # the limits were hit
    _assert_same(ref, fast)


def _random_loop(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 4))
    A = rng.standard_normal((n, n))
    A *= rng.uniform(0.3, 0.98) / np.max(np.abs(np.linalg.eigvals(A)))
    B = 0.01 * rng.standard_normal((n, 1))  # weak loop gain: the closed loop stays stable
    C = rng.standard_normal((1, n))
    C = np.vstack([C, C + 0.1 * rng.standard_normal((1, n))])
    sys = ct.ss(A, B, C, 0, dt=0.01)
    Fs = np.array([[1.0], [0.0]])
    obs = sftc.design_uio(sys, Fs=Fs, region=sftc.Disk(0.0, 0.8))
    return sys, Fs, obs, rng


@pytest.mark.parametrize("seed", range(6))
def test_random_systems_fast_equals_reference(seed):
    pytest.importorskip("numba")
    sys, Fs, obs, rng = _random_loop(seed)
    T, N = 800, 3
    t = np.arange(T) * 0.01
    kw = dict(timepts=t, reference=np.sin(t), fault=rng.standard_normal((N, 1, T)).cumsum(-1) * 0.01,
              Fs=Fs, disturbance=rng.standard_normal((N, T)), noise=0.01 * rng.standard_normal((N, 2, T)),
              initial_state=rng.standard_normal(sys.nstates), observer_initial="zero",
              sftc=[True, False, True], threshold=0.02)
    plant = LinearPlant(sys, Dd=rng.standard_normal((sys.nstates, 1)))
    gains = dict(Kp=0.5, Ki=0.2, Kd=0.001)
    ref = simulate_closed_loop(plant, obs, gains, backend="numpy", **kw)
    assert np.abs(ref.states).max() < 1e3  # a bounded run, so 1e-9 is a meaningful bound
    assert ref.alarm.any() and not ref.alarm.all()  # both branches of (56) exercised
    _assert_same(ref, simulate_closed_loop(plant, obs, gains, backend="numba", **kw))


@pytest.mark.parametrize("N", [3, 9])  # 9 >= 8: the parallel kernel
def test_exact_observer_start_made_inside_the_compiled_loop(N):
    """With observer_initial="exact" the compiled loop sets z_0 = [x_0; 0] - H y_0 from
    its own first measurement, fault and noise included: the first estimate is then the
    true state and zero fault in every run, as on the numpy path."""
    pytest.importorskip("numba")
    sys, Fs, obs, rng = _random_loop(5)
    T = 400
    t = np.arange(T) * 0.01
    x0 = rng.standard_normal((N, sys.nstates))
    kw = dict(timepts=t, reference=np.cos(t), Fs=Fs,
              fault=0.3 + rng.standard_normal((N, 1, T)).cumsum(-1) * 0.01,  # s_0 != 0
              noise=0.01 * rng.standard_normal((N, 2, T)), initial_state=x0,
              sftc=True, threshold=0.02)
    plant = LinearPlant(sys)
    gains = dict(Kp=0.5, Ki=0.2, Kd=0.001)
    ref = simulate_closed_loop(plant, obs, gains, backend="numpy", **kw)
    fast = simulate_closed_loop(plant, obs, gains, backend="numba", **kw)
    np.testing.assert_allclose(fast.xhat[:, :, 0], x0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.shat[:, :, 0], 0.0, rtol=0, atol=1e-12)
    _assert_same(ref, fast)
    # the same start given as an array: the observer's own batch_start, not the kernel's
    given = np.hstack([x0, np.zeros((N, 1))])
    _assert_same(fast, simulate_closed_loop(plant, obs, gains, backend="numba",
                                            observer_initial=given, **kw))


def test_estimate_fast_equals_reference():
    pytest.importorskip("numba")
    sys, Fs, obs, rng = _random_loop(11)
    Y = rng.standard_normal((2, 500))
    U = rng.standard_normal((1, 500))
    a = obs.estimate(Y, U, backend="numpy")
    b = obs.estimate(Y, U)
    np.testing.assert_allclose(a.outputs, b.outputs, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-9)


def test_fallback_without_numba(monkeypatch, paper_cfg):
    """Without the extra, 'auto' runs the numpy loop and 'numba' names the extra."""
    args = _paper_args(paper_cfg, N=2)
    args["timepts"] = args["timepts"][:500]
    for key in ("reference",):
        args[key] = args[key][:500]
    args["fault"] = args["fault"][:, :500]
    args["disturbance"] = args["disturbance"][:, :500]
    expected = simulate_closed_loop(paper_cfg.plant, paper_cfg.observer, PAPER_GAINS,
                                    backend="numpy", **args)
    monkeypatch.setattr(_kernels, "_NUMBA", False)
    got = simulate_closed_loop(paper_cfg.plant, paper_cfg.observer, PAPER_GAINS, **args)
    _assert_same(expected, got, tol=0)  # the very same numpy loop
    with pytest.raises(ImportError, match=r"sftc\[fast\]"):
        simulate_closed_loop(paper_cfg.plant, paper_cfg.observer, PAPER_GAINS,
                             backend="numba", **args)
    Y = np.zeros((1, 20))
    U = np.zeros((1, 20))
    assert paper_cfg.observer.estimate(Y, U).outputs.shape[1] == 20


def test_backend_argument_checked(paper_cfg):
    args = _paper_args(paper_cfg, N=2)
    with pytest.raises(ValueError, match="backend must be one of 'auto', 'numba', 'numpy'"):
        simulate_closed_loop(paper_cfg.plant, paper_cfg.observer, PAPER_GAINS,
                             backend="cuda", **args)


def test_two_sensor_paper_model_fast_equals_reference():
    """The well-posed linear configuration (the paper's A_k with a healthy sensor)."""
    pytest.importorskip("numba")
    from conftest import PAPER_A, PAPER_B, PAPER_C, PAPER_DD, TWO_SENSOR_FS

    sys = ct.ss(PAPER_A, PAPER_B, np.vstack([PAPER_C, PAPER_C]), 0, dt=1e-3)
    obs = sftc.design_uio(sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=sftc.Disk(0.5, 0.45))
    sc = paper_scenario(disturbance=True)
    N = 12  # >= 8: the parallel kernel
    kw = dict(timepts=sc.timepts, reference=sc.reference(), fault=sc.fault(), Fs=TWO_SENSOR_FS,
              disturbance=sc.disturbance_signal(N), initial_state=[1.5, 0, 0],
              sftc=np.arange(N) % 3 > 0, threshold=0.05)
    plant = LinearPlant(sys, Dd=PAPER_DD)
    ref = simulate_closed_loop(plant, obs, PAPER_GAINS, backend="numpy", **kw)
    _assert_same(ref, simulate_closed_loop(plant, obs, PAPER_GAINS, backend="numba", **kw))
    part = simulate_closed_loop(plant, obs, PAPER_GAINS, backend="numba",
                                record=("position", "shat"), **kw)
    assert part.measured is None and part.alarm is None
    np.testing.assert_allclose(part.shat, ref.shat, rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="record must name signals among"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, record=("pos",), **kw)


def test_threshold_zero_on_an_exact_model_fast_equals_reference():
    """An exact model started at the true state: until the fault starts the residual is
    exactly 0.0, i.e. exactly on the threshold 0, where (56) says "no alarm" (|r| <= k).
    Both paths must agree (a compiled `>=` instead of `>` alarms at every sample)."""
    pytest.importorskip("numba")
    sys, Fs, obs, rng = _random_loop(3)
    T, k0 = 300, 120
    t = np.arange(T) * 0.01
    fault = np.where(np.arange(T) >= k0, 0.5, 0.0)[None, None, :]
    kw = dict(timepts=t, reference=np.zeros(T), fault=fault, Fs=Fs,
              initial_state=np.zeros(sys.nstates), observer_initial="exact",
              sftc=[True], threshold=0.0)
    plant = LinearPlant(sys)
    gains = dict(Kp=0.5, Ki=0.2, Kd=0.001)
    ref = simulate_closed_loop(plant, obs, gains, backend="numpy", **kw)
    assert np.all(ref.residual[..., :k0] == 0.0)
    assert not ref.alarm[..., :k0].any() and ref.alarm[..., k0:].any()
    fast = simulate_closed_loop(plant, obs, gains, backend="numba", **kw)
    _assert_same(ref, fast)


def test_feedback_from_the_second_sensor_fast_equals_reference():
    """The compiled loop keeps y[fb] and yc[fb] in scalars: fb = 1, and a sensor row of C
    that is not a selection (2 x_0) beside one that is."""
    pytest.importorskip("numba")
    from conftest import PAPER_A, PAPER_B, PAPER_C, PAPER_DD, TWO_SENSOR_FS

    C = np.vstack([PAPER_C, 2.0 * np.asarray(PAPER_C, float)])
    sys = ct.ss(PAPER_A, PAPER_B, C, 0, dt=1e-3)
    obs = sftc.design_uio(sys, Fs=TWO_SENSOR_FS[::-1], Dd=PAPER_DD, region=sftc.Disk(0.5, 0.45))
    sc = paper_scenario(disturbance=True)
    T = 3000
    kw = dict(timepts=sc.timepts[:T], reference=2.0 * sc.reference()[:T],
              fault=sc.fault()[:T], disturbance=sc.disturbance_signal(2)[:, :T],
              initial_state=[1.5, 0, 0], sftc=[False, True], threshold=0.05, feedback=1)
    plant = LinearPlant(sys, Dd=PAPER_DD)
    ref = simulate_closed_loop(plant, obs, PAPER_GAINS, backend="numpy", **kw)
    assert ref.alarm[1].any()  # the fault on sensor 1 (the fed-back one) is compensated
    _assert_same(ref, simulate_closed_loop(plant, obs, PAPER_GAINS, backend="numba", **kw))


@pytest.mark.parametrize("N", [3, 9])  # 9 >= 8: the parallel kernel, one check row per run
def test_input_checks_inside_the_compiled_loop(N):
    """The compiled loop checks the spacing of timepts and the finiteness of every input
    as it runs (one pass less); it must refuse exactly what the numpy loop refuses, with
    the same message, whichever run and sample holds the bad value."""
    pytest.importorskip("numba")
    from conftest import PAPER_A, PAPER_B, PAPER_C, PAPER_DD, TWO_SENSOR_FS

    sys = ct.ss(PAPER_A, PAPER_B, np.vstack([PAPER_C, PAPER_C]), 0, dt=1e-3)
    obs = sftc.design_uio(sys, Fs=TWO_SENSOR_FS, Dd=PAPER_DD, region=sftc.Disk(0.5, 0.45))
    plant = LinearPlant(sys, Dd=PAPER_DD)
    T = 50
    t = np.arange(T) * 1e-3

    def kw():
        return dict(timepts=t.copy(), reference=np.ones((N, T)), fault=np.zeros((N, T)),
                    disturbance=np.zeros((N, T)), noise=np.zeros((N, 2, T)),
                    Fs=TWO_SENSOR_FS, threshold=0.05)

    def bad(name, value, where):
        a = kw()
        a[name][where] = value
        return a

    cases = [
        (bad("timepts", 0.0305, 30), "timepts must be uniformly spaced"),
        (bad("timepts", np.nan, T - 1), "timepts must be finite"),
        (bad("timepts", np.inf, 17), "timepts must be finite"),
        (bad("reference", np.inf, (N - 1, T - 1)), "reference must be finite"),
        (bad("fault", np.nan, (N - 1, 20)), "fault must be finite"),
        (bad("disturbance", -np.inf, (1, 0)), "disturbance must be finite"),
        (bad("noise", np.nan, (N - 1, 1, 33)), "noise must be finite"),
    ]
    for args, msg in cases:
        for backend in ("auto", "numpy"):
            with pytest.raises(ValueError, match=msg):
                simulate_closed_loop(plant, obs, PAPER_GAINS, backend=backend, **args)
    # two bad inputs: the first in the numpy loop's order is named
    a = bad("noise", np.nan, (0, 0, 5))
    a["reference"][0, 7] = np.nan
    with pytest.raises(ValueError, match="reference must be finite"):
        simulate_closed_loop(plant, obs, PAPER_GAINS, **a)
    # a finite, very large fault through Fs is not refused (1e308 * 0 = 0)
    a = kw()
    a["fault"][:, 10] = 1e308
    sig = simulate_closed_loop(plant, obs, PAPER_GAINS, record=("position",),
                               **dict(a, Fs=np.zeros((2, 1))))
    assert np.isfinite(sig.position).all()


def test_set_up_fast_paths_keep_their_checks_and_numbers(paper_cfg):
    """The per-call set-up checks a few values in Python and many in numpy
    (initial_state: one run's state, or 30 runs' 90 values), and takes sftc=True/False
    without numpy: the same message on both backends either way, and the same numbers
    as the equivalent array forms."""
    cfg = paper_cfg
    T = 40
    t = np.arange(T) * 1e-3
    kw = dict(timepts=t, reference=np.ones(T), fault=0.1 * (t > 0.02), Fs=cfg.Fs,
              threshold=0.05)
    for backend in ("auto", "numpy"):
        for x0, N in (([np.inf, 0.0, 0.0], 1),
                      (np.vstack([np.zeros((29, 3)), [[0.0, 0.0, np.nan]]]), 30)):
            with pytest.raises(ValueError, match="initial_state must be finite"):
                simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, backend=backend,
                                     initial_state=x0, **dict(kw, reference=np.ones((N, T))))
        for on in (True, False):
            a = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, backend=backend,
                                     sftc=on, **kw)
            b = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, backend=backend,
                                     sftc=np.array([on]), **kw)
            assert a.position.tobytes() == b.position.tobytes()
            assert np.array_equal(a.compensating, b.compensating)
            assert a.compensating.any() == on  # the fault is compensated exactly when on
