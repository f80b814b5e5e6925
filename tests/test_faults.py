"""Tests for sftc.faults: every generator at hand-checked times, seeding, errors."""

import dataclasses
import math

import numpy as np
import pytest

from sftc import faults as F
from sftc.casestudy.scenario import Scenario, paper_fault, reference

T10 = np.arange(10.0)  # 0, 1, ..., 9 s


def test_as_generator():
    assert F.as_generator(3).random() == np.random.default_rng(3).random()
    rng = np.random.default_rng(0)
    assert F.as_generator(rng) is rng
    assert isinstance(F.as_generator(None), np.random.Generator)
    seq = np.random.SeedSequence(5)
    assert F.as_generator(seq).random() == np.random.default_rng(5).random()
    assert F.as_generator(np.int64(3)).random() == np.random.default_rng(3).random()
    with pytest.raises(TypeError, match="seed must be an int >= 0.*found bool"):
        F.as_generator(True)
    with pytest.raises(TypeError, match="found float"):
        F.as_generator(1.0)
    with pytest.raises(ValueError, match="seed must be a non-negative int; found -1"):
        F.as_generator(-1)


@pytest.mark.parametrize(
    "gap, intervals",
    [
        ("zero", [(2.945, 7.75), (8.75, 10.0)]),
        ("hold", [(2.945, 10.0)]),
        ("interp", [(2.945, 10.0)]),
    ],
)
def test_paper_profile(gap, intervals):
    t = Scenario().timepts
    f = F.paper_profile(t, gap=gap)
    np.testing.assert_array_equal(f.values, paper_fault(t, gap))
    assert f.intervals == intervals and f.kind == "paper" and f.params == {"gap": gap}
    assert f.mode == "additive"
    y = reference(t)
    np.testing.assert_allclose(f.apply(y, t), y + f.values)
    # ground truth: the fault is nonzero exactly on its intervals
    np.testing.assert_array_equal(f.active_mask(t), f.values != 0)


def test_paper_profile_bad_gap():
    with pytest.raises(ValueError, match="gap must be one of"):
        F.paper_profile(T10, gap="cubic")


def test_bias():
    f = F.bias(T10, t_on=2.0, magnitude=0.5, t_off=5.0)
    assert f.values.tolist() == [0, 0, 0.5, 0.5, 0.5, 0, 0, 0, 0, 0]
    assert f.intervals == [(2.0, 5.0)] and f.kind == "bias"
    assert f.params == {"t_on": 2.0, "magnitude": 0.5, "t_off": 5.0}
    open_ended = F.bias(T10, t_on=7.5, magnitude=-1.0)
    assert open_ended.values.tolist() == [0] * 8 + [-1.0, -1.0]
    assert open_ended.intervals == [(7.5, math.inf)]
    # onset before the record: active from the first sample
    assert F.bias(T10, t_on=-1.0, magnitude=1.0).values[0] == 1.0


def test_ramp():
    f = F.ramp(T10, t_on=2.0, slope=0.25, t_off=6.0)
    # hand: 0.25 * (t - 2) on [2, 6), zero elsewhere (the drift ends at t_off)
    assert f.values.tolist() == [0, 0, 0.0, 0.25, 0.5, 0.75, 0, 0, 0, 0]
    assert f.intervals == [(2.0, 6.0)]
    assert f.active_mask(T10).tolist() == [False, False] + [True] * 4 + [False] * 4


def test_intermittent_regular():
    t = np.arange(0.0, 10.0, 0.5)
    f = F.intermittent(t, t_on=1.0, t_off=7.0, magnitude=0.8, period=2.0, duty=0.5)
    # pulses [1, 2), [3, 4), [5, 6)
    assert f.intervals == [(1.0, 2.0), (3.0, 4.0), (5.0, 6.0)]
    on = {1.0, 1.5, 3.0, 3.5, 5.0, 5.5}
    expected = [0.8 if x in on else 0.0 for x in t]
    assert f.values.tolist() == expected
    # the last pulse is cut at t_off
    g = F.intermittent(t, t_on=1.0, t_off=5.5, magnitude=1.0, period=2.0, duty=0.5)
    assert g.intervals[-1] == (5.0, 5.5)


def test_intermittent_jitter_is_seeded():
    t = np.arange(0.0, 20.0, 0.01)
    kw = dict(t_on=1.0, t_off=19.0, magnitude=0.6, period=2.0, duty=0.25)
    a = F.intermittent(t, seed=1, **kw)
    b = F.intermittent(t, seed=1, **kw)
    c = F.intermittent(t, seed=2, **kw)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.intervals == b.intervals and a.intervals != c.intervals
    assert len(a.intervals) == 9
    for k, (start, stop) in enumerate(a.intervals):
        slot = 1.0 + 2.0 * k
        assert slot <= start < slot + 1.5  # offset in [0, (1 - duty) period)
        assert stop == pytest.approx(start + 0.5)  # width duty * period
    regular = F.intermittent(t, **kw)
    assert a.intervals != regular.intervals
    np.testing.assert_array_equal(a.active_mask(t), a.values != 0)


def test_intermittent_errors():
    with pytest.raises(ValueError, match=r"duty must be in \(0, 1\]"):
        F.intermittent(T10, 1.0, 8.0, 1.0, period=2.0, duty=1.5)
    with pytest.raises(ValueError, match="pulse width duty\\*period = 0.1 must be at least the sample step"):
        F.intermittent(T10, 1.0, 8.0, 1.0, period=1.0, duty=0.1)
    with pytest.raises(ValueError, match="period must be positive"):
        F.intermittent(T10, 1.0, 8.0, 1.0, period=0.0, duty=0.5)
    with pytest.raises(TypeError, match="t_off must be a real number; found None"):
        F.intermittent(T10, 1.0, None, 1.0, period=2.0, duty=0.5)


def test_stuck_at():
    y = 10.0 * T10
    f = F.stuck_at(T10, t_on=3.0, t_off=6.0)
    assert f.mode == "stuck" and f.values.tolist() == [0, 0, 0, 1, 1, 1, 0, 0, 0, 0]
    # hand: held at y(3) = 30 on samples 3, 4, 5; healthy again at 6
    assert f.apply(y, T10).tolist() == [0, 10, 20, 30, 30, 30, 60, 70, 80, 90]
    assert f.equivalent_additive(y).tolist() == [0, 0, 0, 0, -10, -20, 0, 0, 0, 0]
    batch = f.apply(np.stack([y, -y]))
    assert batch[1].tolist() == [0, -10, -20, -30, -30, -30, -60, -70, -80, -90]
    constant = F.stuck_at(T10, t_on=8.0, value=-1.0)
    assert constant.apply(y).tolist()[-3:] == [70, -1.0, -1.0]
    assert F.stuck_at(T10, t_on=-5.0).apply(y + 1).tolist() == [1.0] * 10  # held at y[0]


def test_gain():
    f = F.gain(T10, t_on=4.0, factor=0.5, t_off=7.0)
    assert f.mode == "gain"
    assert f.values.tolist() == [0, 0, 0, 0, -0.5, -0.5, -0.5, 0, 0, 0]
    y = np.full(10, 2.0)
    assert f.apply(y).tolist() == [2, 2, 2, 2, 1, 1, 1, 2, 2, 2]
    assert f.equivalent_additive(y, T10).tolist() == [0, 0, 0, 0, -1, -1, -1, 0, 0, 0]
    dead = F.gain(T10, t_on=0.0, factor=0.0)
    assert not dead.apply(y).any()
    with pytest.raises(ValueError, match="factor must differ from 1"):
        F.gain(T10, 1.0, factor=1.0)


def test_noise_burst():
    t = np.arange(0.0, 10.0, 1e-3)
    f = F.noise_burst(t, 2.0, 6.0, std=0.3, seed=4)
    inside = (t >= 2.0) & (t < 6.0)
    assert not f.values[~inside].any()
    assert np.all(f.values[inside] != 0)
    assert f.values[inside].std() == pytest.approx(0.3, rel=0.05)
    np.testing.assert_array_equal(f.values, F.noise_burst(t, 2.0, 6.0, 0.3, seed=4).values)
    assert not np.array_equal(f.values, F.noise_burst(t, 2.0, 6.0, 0.3, seed=5).values)
    rng = np.random.default_rng(4)
    np.testing.assert_array_equal(F.noise_burst(t, 2.0, 6.0, 0.3, rng).values, f.values)
    assert f.intervals == [(2.0, 6.0)] and f.params["std"] == 0.3
    with pytest.raises(ValueError, match="std must be positive"):
        F.noise_burst(t, 2.0, 6.0, std=0.0, seed=0)


@pytest.mark.parametrize(
    "call, exc, match",
    [
        (lambda: F.bias(T10, 5.0, 1.0, t_off=5.0), ValueError, "t_off must be greater than t_on=5.0"),
        (lambda: F.bias(T10, 12.0, 1.0), ValueError, "t_on must not be after the last sample 9.0"),
        (lambda: F.bias(T10, 2.2, 1.0, t_off=2.8), ValueError, "contains no sample"),
        (lambda: F.bias(T10, 1.0, 0.0), ValueError, "magnitude must be nonzero"),
        (lambda: F.bias(T10, "1", 1.0), TypeError, "t_on must be a real number; found str"),
        (lambda: F.bias(T10, 1.0, np.nan), ValueError, "magnitude must be finite"),
        (lambda: F.ramp(T10, 1.0, 0.0), ValueError, "slope must be nonzero"),
        (lambda: F.bias([0.0, 2.0, 1.0], 1.0, 1.0), ValueError, "timepts must be strictly increasing"),
        (lambda: F.bias(np.zeros((2, 2)), 1.0, 1.0), ValueError, "timepts must be a non-empty 1-D"),
        (lambda: F.bias([0.0, np.nan], 1.0, 1.0), ValueError, "timepts must be finite"),
    ],
)
def test_generator_errors(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_fault_signal_is_frozen_and_checked():
    f = F.bias(T10, 2.0, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.kind = "other"
    with pytest.raises(ValueError, match="read-only"):
        f.values[0] = 3.0
    with pytest.raises(ValueError, match=r"y_true must have 10 samples.*found shape \(3,\)"):
        f.apply(np.zeros(3))
    with pytest.raises(ValueError, match="timepts must have 10 samples"):
        f.apply(np.zeros(10), np.arange(5.0))
    with pytest.raises(ValueError, match="mode must be one of 'additive', 'gain', 'stuck'"):
        F.FaultSignal(np.zeros(3), [], "custom", mode="offset")
    with pytest.raises(ValueError, match="each interval needs t_off > t_on"):
        F.FaultSignal(np.zeros(3), [(2.0, 1.0)], "custom")
    custom = F.FaultSignal([0.0, 1.0, 1.0], [(1.0, 3.0)], "custom")
    assert custom.apply([1.0, 1.0, 1.0]).tolist() == [1.0, 2.0, 2.0]


def test_registry_and_make_fault_defaults():
    assert set(F.FAULTS) == {
        "paper", "bias", "ramp", "intermittent", "stuck_at", "gain", "noise_burst"
    }
    sc = Scenario()
    t, y = sc.timepts, sc.reference()
    for kind in F.FAULTS:
        f = F.make_fault(kind, t, seed=0)
        assert f.kind == kind and f.values.shape == t.shape
        first_on = f.intervals[0][0]
        if kind == "intermittent":  # jittered by the seed within the first 0.5 s slot
            assert 3.0 <= first_on < 3.5
        else:
            assert first_on == pytest.approx(3.0 if kind != "paper" else 2.945)
        size = np.max(np.abs(f.equivalent_additive(y, t)))
        assert 0.4 < size < 2.2, (kind, size)  # comparable to (58): 0.75 plateau, 2.09 peak
        if kind not in ("paper", "intermittent"):
            assert f.intervals == [(3.0, 10.0)]
    assert F.make_fault("bias", t).params == {"t_on": 3.0, "magnitude": 0.75, "t_off": 10.0}
    assert F.make_fault("paper", t, gap="hold").intervals == [(2.945, 10.0)]
    assert F.make_fault("bias", t, magnitude=0.2, t_off=None).intervals == [(3.0, math.inf)]


def test_make_fault_seeding():
    t = Scenario().timepts
    for kind in ("intermittent", "noise_burst"):
        a = F.make_fault(kind, t, seed=7)
        b = F.make_fault(kind, t, seed=7)
        c = F.make_fault(kind, t, seed=8)
        np.testing.assert_array_equal(a.values, b.values)
        assert not np.array_equal(a.values, c.values)
    # deterministic kinds ignore the seed
    np.testing.assert_array_equal(
        F.make_fault("ramp", t, seed=1).values, F.make_fault("ramp", t, seed=2).values
    )


def test_make_fault_errors():
    with pytest.raises(ValueError, match="kind must be one of 'paper', 'bias', 'ramp'.*found 'drift'"):
        F.make_fault("drift", T10)
    with pytest.raises(TypeError, match=r"make_fault\('bias'\) got unexpected parameter\(s\): amplitude"):
        F.make_fault("bias", T10, amplitude=1.0)
    with pytest.raises(TypeError, match="kind must be a str"):
        F.make_fault(3, T10)


def test_fault_signal_and_make_fault_refuse_bad_fields():
    t = np.arange(5.0)
    with pytest.raises(TypeError, match="intervals must be a list of .* found NoneType"):
        F.FaultSignal([0.0, 1.0], None, "b")
    with pytest.raises(TypeError, match="params must be a dict; found list"):
        F.FaultSignal([0.0, 1.0], [], "b", params=[1])
    # 0.5 was taken as "active" by apply
    with pytest.raises(ValueError, match="values must be the 0/1 activity indicator for "
                                         "mode='stuck'; found 0.5"):
        F.FaultSignal([0.0, 0.5], [], "b", mode="stuck")
    # a bad seed was ignored by the deterministic kinds
    with pytest.raises(TypeError, match="seed must be an int >= 0.* found str"):
        F.make_fault("bias", t, seed="a")
    with pytest.raises(ValueError, match="seed must be a non-negative int; found -1"):
        F.make_fault("ramp", t, seed=-1)
    assert F.make_fault("bias", t, seed=3).values.tolist() == \
        F.make_fault("bias", t).values.tolist()
