"""Blocks that connect by name, and the whole loop as one python-control system."""
import warnings

import control as ct
import numpy as np
import pytest

import sftc
from sftc.detection import SensorFaultCompensator

GAINS = dict(Kp=20.0, Ki=5.0, Kd=0.5)


@pytest.fixture(scope="module")
def motor():
    P = ct.c2d(ct.ss([[0, 1], [0, -10]], [[0], [20]], [[1, 0], [1, 0]], 0), 1e-3)
    obs = sftc.design_uio(P, Fs=[[1], [0]], region=sftc.Disk(0.5, 0.45))
    return P, obs


def _out(resp, loop, name):
    return resp.outputs[loop.output_labels.index(name)]


def test_naive_interconnect_connects_every_block_by_name(motor):
    """Finding 5: plant, faulty sensors, observer, compensator and sftc.PID connect with
    no renaming and no warning (the motor's input used to be left unconnected)."""
    P, obs = motor
    blocks = [sftc.with_sensor_faults(P, obs.Fs), obs.to_iosystem(residual="fault"),
              SensorFaultCompensator(obs.Fs, obs.plant_C, threshold=0.02).to_iosystem(dt=1e-3),
              sftc.PID(**GAINS, dt=1e-3).to_iosystem()]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loop = ct.interconnect(blocks, inputs=["y_r", "s[0]"],
                               outputs=["ytrue[0]", "shat[0]", "alarm", "u[0]"],
                               ignore_outputs=["uio.yhat[0]", "uio.yhat[1]", "uio.r[0]",
                                               "uio.r[1]", "compensator.yc[1]",
                                               "plant.ytrue[1]"])
    ref = sftc.ftc_interconnect(P, obs, GAINS, threshold=0.02)
    t = np.arange(400) * 1e-3
    U = [np.ones(t.size), 0.2 * (t >= 0.1)]
    a = ct.input_output_response(loop, t, U)
    b = ct.input_output_response(ref, t, U)
    for name in ("ytrue[0]", "shat[0]", "alarm", "u[0]"):
        np.testing.assert_allclose(_out(a, loop, name), _out(b, ref, name), rtol=0, atol=1e-12)


def test_ftc_interconnect_equals_simulate_closed_loop(motor):
    """Same numbers by both routes: the bias, the alarm, the compensation."""
    P, obs = motor
    t = np.arange(1500) * 1e-3
    s = np.where(t >= 0.5, 0.2, 0.0)
    ref = 1.0 + 0.5 * np.sin(4 * t)
    for on in (True, False):
        loop = sftc.ftc_interconnect(P, obs, GAINS, threshold=0.02, sftc=on)
        assert isinstance(loop, ct.InterconnectedSystem)
        assert loop.input_labels == ["y_r", "s[0]"]
        resp = ct.input_output_response(loop, t, [ref, s])
        sig = simulate_closed_loop_motor(P, obs, t, ref, s, on)
        np.testing.assert_allclose(_out(resp, loop, "ytrue[0]"), sig.position[0], rtol=0,
                                   atol=1e-9)
        np.testing.assert_allclose(_out(resp, loop, "shat[0]"), sig.shat[0, 0], rtol=0,
                                   atol=1e-9)
        np.testing.assert_array_equal(_out(resp, loop, "alarm") > 0.5, sig.alarm[0])
        np.testing.assert_allclose(_out(resp, loop, "u[0]"), sig.control[0], rtol=0, atol=1e-7)
        np.testing.assert_allclose(_out(resp, loop, "r[0]"), sig.residual[0, 0], rtol=0,
                                   atol=1e-9)
        np.testing.assert_allclose(_out(resp, loop, "yc[0]"), sig.compensated[0, 0], rtol=0,
                                   atol=1e-9)
    assert sig.alarm[0, t >= 0.5].all()


def simulate_closed_loop_motor(P, obs, t, ref, s, on):
    return sftc.simulate_closed_loop(P, obs, GAINS, timepts=t, reference=ref, fault=s,
                                     threshold=0.02, sftc=on)


def test_ftc_interconnect_refusals(motor):
    P, obs = motor
    with pytest.raises(ValueError, match="plant must be discrete-time"):
        sftc.ftc_interconnect(ct.ss([[0, 1], [0, -10]], [[0], [20]], [[1, 0], [1, 0]], 0),
                              obs, GAINS, threshold=0.02)
    with pytest.raises(ValueError, match=r"observer has dt=0.001, but plant has dt=0.01"):
        sftc.ftc_interconnect(ct.c2d(ct.ss([[0, 1], [0, -10]], [[0], [20]],
                                           [[1, 0], [1, 0]], 0), 1e-2),
                              obs, GAINS, threshold=0.02)
    with pytest.raises(ValueError, match="threshold is required"):
        sftc.ftc_interconnect(P, obs, GAINS, threshold=None)
    with pytest.raises(ValueError, match="pid has dt=0.002"):
        sftc.ftc_interconnect(P, obs, sftc.PID(1, 0, 0, dt=2e-3), threshold=0.02)
    with pytest.raises(TypeError, match="observer must be an sftc.UnknownInputObserver or "
                                        "sftc.LipschitzUIO; found dict"):
        sftc.ftc_interconnect(P, {"Fs": [[1.0], [0.0]]}, GAINS, threshold=0.02)


def test_observer_sizes_named_unambiguously(motor):
    """Finding 8 (part): the observer's sizes vs the sizes of its I/O system."""
    P, obs = motor
    io = obs.to_iosystem()
    assert (obs.nmeasurements, obs.ncontrols) == (2, 1)
    assert io.ninputs == obs.nmeasurements + obs.ncontrols
    assert io.noutputs == obs.nplant + obs.nfaults + 2 * obs.nmeasurements
    assert (obs.noutputs, obs.ninputs) == (2, 1)  # kept: the plant's, as documented
    assert "nmeasurements=2, ncontrols=1" in repr(obs)


def test_to_iosystem_fault_residual(motor):
    P, obs = motor
    rng = np.random.default_rng(0)
    Y, U = rng.standard_normal((2, 50)), rng.standard_normal((1, 50))
    est = obs.estimate(Y, U)
    xhat = est.outputs[:2]
    out = ct.input_output_response(obs.to_iosystem(residual="fault"), est.time, np.vstack([Y, U]))
    np.testing.assert_allclose(out.outputs[-2:], Y - obs.plant_C @ xhat, atol=1e-9)
    with pytest.raises(ValueError, match="residual must be one of 'paper', 'fault'"):
        obs.to_iosystem(residual="raw")
