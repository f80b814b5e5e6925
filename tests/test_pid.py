"""Tests for sftc.pid: hand-computed sequences, saturation, anti-windup, batches."""

import numpy as np
import pytest

from sftc.pid import PAPER_GAINS, PID, pid_sequence

# Hand computation, Kp = 2, Ki = 10, Kd = 0.1, dt = 0.1 (so Ki*dt = 1, Kd/dt = 1),
# error e = [1, 0.5, -0.5, 0], e_{-1} = e_0:
#   k  P = 2 e   I = I_prev + 1*e        D = 1*(e - e_prev)   u = P + I + D
#   0  2.0       0 + 1.0    = 1.0        (1 - 1)     =  0.0    3.0
#   1  1.0       1.0 + 0.5  = 1.5        (0.5 - 1)   = -0.5    2.0
#   2  -1.0      1.5 - 0.5  = 1.0        (-0.5-0.5)  = -1.0   -1.0
#   3  0.0       1.0 + 0    = 1.0        (0 + 0.5)   =  0.5    1.5
HAND_GAINS = dict(Kp=2.0, Ki=10.0, Kd=0.1, dt=0.1)
HAND_ERROR = [1.0, 0.5, -0.5, 0.0]
HAND_U = [3.0, 2.0, -1.0, 1.5]
HAND_I = [1.0, 1.5, 1.0, 1.0]


def test_paper_gains():
    assert PAPER_GAINS == {"Kp": 1.536, "Ki": 1.32, "Kd": 0.0015}


def test_hand_computed_sequence():
    pid = PID(**HAND_GAINS)
    for e, u_exp, i_exp in zip(HAND_ERROR, HAND_U, HAND_I):
        u = pid.step(e, 0.0)
        assert isinstance(u, float)
        assert u == pytest.approx(u_exp, abs=1e-12)
        assert pid.integral == pytest.approx(i_exp, abs=1e-12)
        assert pid.output == pytest.approx(u_exp, abs=1e-12)
    assert pid.n_steps == 4


def test_hand_computed_with_reference_and_measurement():
    # r = 1, y = 1 - e gives the same error, hence the same output
    pid = PID(**HAND_GAINS)
    out = [pid.step(1.0, 1.0 - e) for e in HAND_ERROR]
    np.testing.assert_allclose(out, HAND_U, atol=1e-12)


def test_first_step_has_no_derivative_kick():
    # pure D controller: e_{-1} = e_0, so u_0 = 0 even for a large first error
    pid = PID(0.0, 0.0, 1.0, dt=0.01)
    assert pid.step(5.0, 0.0) == 0.0
    assert pid.step(5.0, 0.0) == 0.0
    assert pid.step(6.0, 0.0) == pytest.approx(100.0)  # 1 * (6 - 5) / 0.01


def test_derivative_on_measurement_ignores_reference_steps():
    # reference step 0 -> 1 at k = 1 with y = 0: error derivative kicks, measurement not
    refs, ys = [0.0, 1.0, 1.0], [0.0, 0.0, 0.5]
    d_err = PID(0.0, 0.0, 0.1, dt=0.1)
    d_meas = PID(0.0, 0.0, 0.1, dt=0.1, derivative="measurement")
    u_err = [d_err.step(r, y) for r, y in zip(refs, ys)]
    u_meas = [d_meas.step(r, y) for r, y in zip(refs, ys)]
    # hand: error e = [0, 1, 0.5] -> D = 1*(de) = [0, 1, -0.5]
    np.testing.assert_allclose(u_err, [0.0, 1.0, -0.5], atol=1e-12)
    # hand: D = -1*(dy) = [0, 0, -0.5]
    np.testing.assert_allclose(u_meas, [0.0, 0.0, -0.5], atol=1e-12)


def test_pid_sequence_matches_hand_and_stepping():
    np.testing.assert_allclose(pid_sequence(**HAND_GAINS, error=HAND_ERROR), HAND_U, atol=1e-12)
    rng = np.random.default_rng(3)
    e = rng.normal(size=(3, 50))
    closed = pid_sequence(**PAPER_GAINS, dt=1e-3, error=e)
    pid = PID(**PAPER_GAINS, dt=1e-3, n_runs=3)
    stepped = np.stack([pid.step(e[:, k], 0.0) for k in range(50)], axis=-1)
    np.testing.assert_allclose(closed, stepped, rtol=1e-12, atol=1e-12)
    assert closed.shape == (3, 50)


def test_pid_sequence_with_limits_equals_pid():
    e = np.sin(np.linspace(0, 20, 200)) * 3
    u = pid_sequence(1.0, 2.0, 0.01, 0.05, e, output_limits=(-1.0, 1.0))
    pid = PID(1.0, 2.0, 0.01, 0.05, output_limits=(-1.0, 1.0))
    np.testing.assert_allclose(u, [pid.step(x, 0.0) for x in e])
    assert u.max() <= 1.0 and u.min() >= -1.0


def test_saturation_one_sided_and_two_sided():
    pid = PID(1.0, 0.0, 0.0, dt=1.0, output_limits=(-1.0, 1.0))
    assert pid.step(5.0, 0.0) == 1.0
    assert pid.step(-5.0, 0.0) == -1.0
    assert pid.step(0.5, 0.0) == 0.5
    upper_only = PID(1.0, 0.0, 0.0, dt=1.0, output_limits=(None, 2.0))
    assert upper_only.step(-50.0, 0.0) == -50.0
    assert upper_only.step(50.0, 0.0) == 2.0


def _windup_run(anti_windup, **kw):
    """Saturate 50 steps with e = 5, then reverse the error to -0.5."""
    pid = PID(1.0, 1.0, 0.0, dt=0.1, output_limits=(-1.0, 1.0), anti_windup=anti_windup, **kw)
    sat = [pid.step(5.0, 0.0) for _ in range(50)]
    integral_after = pid.integral
    after = [pid.step(-0.5, 0.0) for _ in range(5)]
    return sat, integral_after, after


def test_no_anti_windup_winds_up():
    sat, integral, after = _windup_run(None)
    assert all(u == 1.0 for u in sat)
    assert integral == pytest.approx(50 * 0.1 * 5.0)  # 25
    assert all(u == 1.0 for u in after)  # still saturated long after the reversal


def test_clamp_integrator_does_not_wind_up():
    sat, integral, after = _windup_run("clamp")
    assert all(u == 1.0 for u in sat)
    assert integral == 0.0  # frozen from the first saturated step on
    # reversal: I = -0.05, u = -0.5 - 0.05 = -0.55 at once (hand)
    assert after[0] == pytest.approx(-0.55)
    assert all(u < 0 for u in after)


def test_clamp_integrates_when_it_pulls_out_of_saturation():
    # with Kp < 0 the P term saturates low while the increment Ki dt e > 0 pulls the
    # output back up: conditional integration must keep integrating
    pid = PID(-1.0, 1.0, 0.0, dt=0.1, output_limits=(-1.0, 1.0))
    u = pid.step(5.0, 0.0)  # v = -5 + 0.5 < -1, increment +0.5 pulls out: integrate
    assert u == -1.0
    assert pid.integral == pytest.approx(0.5)


def test_backcalc_converges_to_the_fixed_point():
    # Kaw dt = 0.2; while saturated with e = 5: I* = (u_sat - P) + Ki dt e (1 - c)/c
    # = (1 - 5) + 0.5 * 0.8 / 0.2 = -2, and v - u_sat = Ki e / Kaw = 2.5
    pid = PID(1.0, 1.0, 0.0, dt=0.1, output_limits=(-1.0, 1.0), anti_windup="backcalc", Kaw=2.0)
    integrals = []
    for _ in range(200):
        assert pid.step(5.0, 0.0) == 1.0
        integrals.append(pid.integral)
    assert integrals[-1] == pytest.approx(-2.0, abs=1e-9)
    gaps = np.abs(np.array(integrals) + 2.0)
    assert np.all(np.diff(gaps[gaps > 1e-12]) < 0)  # monotone geometric convergence
    # out of saturation on the reversal, like the clamp
    assert pid.step(-0.5, 0.0) < 0


def test_backcalc_default_kaw():
    pid = PID(**PAPER_GAINS, dt=1e-3, output_limits=(-1, 1), anti_windup="backcalc")
    assert pid.Kaw == pytest.approx(1.32 / 1.536)


def test_vectorised_equals_scalar_runs():
    rng = np.random.default_rng(0)
    n, steps = 4, 60
    refs = rng.normal(size=(n, steps)) * 2
    meas = rng.normal(size=(n, steps))
    for options in (
        {},
        {"output_limits": (-0.8, 0.8)},
        {"output_limits": (-0.8, 0.8), "anti_windup": "backcalc", "Kaw": 5.0},
        {"output_limits": (None, 0.5), "anti_windup": None, "derivative": "measurement"},
    ):
        batch = PID(1.5, 3.0, 0.05, 0.01, n_runs=n, **options)
        singles = [PID(1.5, 3.0, 0.05, 0.01, **options) for _ in range(n)]
        for k in range(steps):
            u = batch.step(refs[:, k], meas[:, k])
            assert u.shape == (n,)
            expected = [p.step(refs[i, k], meas[i, k]) for i, p in enumerate(singles)]
            np.testing.assert_allclose(u, expected, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(batch.integral, [p.integral for p in singles])


def test_batch_broadcasts_scalar_reference():
    pid = PID(1.0, 0.0, 0.0, dt=1.0, n_runs=3)
    np.testing.assert_allclose(pid.step(1.0, [0.0, 1.0, 2.0]), [1.0, 0.0, -1.0])
    out = pid.step(1.0, 0.0)
    assert out.shape == (3,)


def test_reset():
    pid = PID(**HAND_GAINS)
    first = [pid.step(e, 0.0) for e in HAND_ERROR]
    pid.reset()
    assert pid.integral == 0.0 and pid.output is None and pid.n_steps == 0
    again = [pid.step(e, 0.0) for e in HAND_ERROR]
    assert first == again


def test_repr():
    assert "anti_windup='clamp'" in repr(PID(1, 1, 0, 0.1))


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(Kp="1", Ki=0, Kd=0, dt=1), TypeError, "Kp must be a real number; found str"),
        (dict(Kp=1, Ki=np.nan, Kd=0, dt=1), ValueError, "Ki must be finite"),
        (dict(Kp=1, Ki=0, Kd=True, dt=1), TypeError, "Kd must be a real number; found bool"),
        (dict(Kp=1, Ki=0, Kd=0, dt=0.0), ValueError, "dt must be positive; found 0.0"),
        (dict(Kp=1, Ki=0, Kd=0, dt=1, output_limits=(1, -1)), ValueError, "low < high"),
        (dict(Kp=1, Ki=0, Kd=0, dt=1, output_limits=3), TypeError, "output_limits must be"),
        (dict(Kp=1, Ki=0, Kd=0, dt=1, anti_windup="foo"), ValueError, "anti_windup must be one of"),
        (dict(Kp=1, Ki=0, Kd=0, dt=1, Kaw=1.0), ValueError, "Kaw is used only with"),
        (dict(Kp=1, Ki=1, Kd=0, dt=1, anti_windup="backcalc", Kaw=2.5), ValueError, r"Kaw \* dt"),
        (dict(Kp=0, Ki=1, Kd=0, dt=1, anti_windup="backcalc"), ValueError, "Kaw must be given"),
        (dict(Kp=1, Ki=1, Kd=0, dt=1, anti_windup="backcalc", Kaw=-1), ValueError, "Kaw must be positive"),
        (dict(Kp=1, Ki=0, Kd=0, dt=1, derivative="output"), ValueError, "derivative must be one of"),
        (dict(Kp=1, Ki=0, Kd=0, dt=1, n_runs=0), ValueError, "n_runs must be a positive int"),
        (dict(Kp=1, Ki=0, Kd=0, dt=1, n_runs=2.0), TypeError, "n_runs must be a positive int"),
    ],
)
def test_constructor_errors(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        PID(**kwargs)


def test_unknown_keyword_is_type_error():
    with pytest.raises(TypeError, match="windup"):
        PID(1, 1, 0, 0.1, windup="clamp")


def test_step_errors():
    pid = PID(1, 1, 0, 0.1)
    with pytest.raises(ValueError, match=r"measurement must be a scalar.*found shape \(2,\)"):
        pid.step(1.0, [0.0, 1.0])
    with pytest.raises(ValueError, match="reference must be finite"):
        pid.step(np.nan, 0.0)
    with pytest.raises(TypeError, match="measurement must be a real number"):
        pid.step(1.0, "a")
    batch = PID(1, 1, 0, 0.1, n_runs=3)
    with pytest.raises(ValueError, match=r"shape \(3,\); found shape \(2,\)"):
        batch.step([1.0, 2.0], 0.0)
    with pytest.raises(ValueError, match="measurement must be finite"):
        batch.step(1.0, [0.0, np.inf, 0.0])
    with pytest.raises(TypeError, match="name must be a str; found int"):
        pid.to_iosystem(name=3)


def test_pid_sequence_errors():
    with pytest.raises(ValueError, match=r"error must have shape \(T,\) or \(N, T\)"):
        pid_sequence(1, 1, 0, 0.1, np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="error must be finite"):
        pid_sequence(1, 1, 0, 0.1, [0.0, np.nan])
    with pytest.raises(ValueError, match="dt must be positive"):
        pid_sequence(1, 1, 0, -0.1, [0.0])


def test_batch_fast_path_checks_and_copies():
    # float64 arrays of one value per run skip the conversions; they are still checked
    # (a NaN or an infinity, alone or with its opposite, in any run) and not aliased
    pid = PID(1.0, 1.0, 1.0, dt=1.0, n_runs=3, derivative="measurement")
    for bad in ([0.0, np.nan, 0.0], [np.inf, 0.0, -np.inf], [0.0, 0.0, -np.inf]):
        with pytest.raises(ValueError, match="measurement must be finite"):
            pid.step(np.zeros(3), np.array(bad))
    assert pid.n_steps == 0
    big = np.array([1e308, 1e308, 0.0])  # finite, but its sum overflows: accepted
    with np.errstate(over="ignore"):  # the control law itself overflows on such values
        pid.step(np.zeros(3), big)
    ref = PID(1.0, 1.0, 1.0, dt=1.0, n_runs=3, derivative="measurement")
    y = np.array([1.0, 2.0, 3.0])
    ref.step(np.zeros(3), y.copy())
    pid.reset()
    pid.step(np.zeros(3), y)
    y[:] = 100.0  # the caller reuses its buffer: the PID kept its own y_{k-1}
    np.testing.assert_array_equal(pid.step(np.zeros(3), np.ones(3)),
                                  ref.step(np.zeros(3), np.ones(3)))
