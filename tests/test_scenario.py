"""Tests for sftc.casestudy.scenario: eqs (57), (58), the disturbance and the grid."""

import dataclasses

import numpy as np
import pytest

from sftc.casestudy.scenario import (
    GAP_POLICIES,
    PAPER_FAULT_BREAKPOINTS,
    PAPER_WINDOWS,
    Scenario,
    paper_disturbance,
    paper_fault,
    paper_fault_intervals,
    paper_scenario,
    reference,
)

EPS = 1e-7  # probe distance for left limits; the steepest piece has slope 6


def test_reference_eq57():
    assert reference(0.0) == 1.5
    assert reference(np.pi / (2 * 0.85)) == pytest.approx(2.5)
    assert reference(3 * np.pi / (2 * 0.85)) == pytest.approx(0.5)
    t = np.linspace(0, 15, 31).reshape(1, 31)
    np.testing.assert_allclose(reference(t), np.sin(0.85 * t) + 1.5)
    assert reference(t).shape == (1, 31)


def test_reference_errors():
    with pytest.raises(ValueError, match="t must be finite"):
        reference([0.0, np.nan])
    with pytest.raises(TypeError, match="t must be a real number or array"):
        reference("abc")


# Piece formulas of (58), written out independently of the module.
PIECES = {
    "s1": lambda t: 0.75 * np.sin(8 * t) + 1,
    "s2": lambda t: 0.75,
    "s3": lambda t: 2.55 * t - 17.1,
    "s4": lambda t: -2.55 * t + 17.7,
    "s6": lambda t: 0.8125 * t - 6.034375,
}


@pytest.mark.parametrize("gap", GAP_POLICIES)
def test_eq58_inside_each_piece(gap):
    probes = {
        1.0: 0.0,
        2.9: 0.0,
        3.5: PIECES["s1"](3.5),
        5.0: 0.75,
        6.99: 0.75,
        7.1: PIECES["s3"](7.1),
        7.5: PIECES["s4"](7.5),
        9.0: PIECES["s6"](9.0),
        9.5: PIECES["s6"](9.5),
        12.0: 0.0,
        -1.0: 0.0,
    }
    for t, expected in probes.items():
        assert paper_fault(t, gap) == pytest.approx(expected, abs=1e-12), t


def test_eq58_hand_values():
    # hand: 2.55*7.1 - 17.1 = 18.105 - 17.1 = 1.005; -2.55*7.5 + 17.7 = -1.425;
    # 0.8125*9 - 6.034375 = 1.278125
    assert paper_fault(7.1) == pytest.approx(1.005)
    assert paper_fault(7.5) == pytest.approx(-1.425)
    assert paper_fault(9.0) == pytest.approx(1.278125)


def test_eq58_gap_policies():
    for t in (7.75, 8.0, 8.5, 8.75 - EPS):
        assert paper_fault(t, "zero") == 0.0
        assert paper_fault(t, "hold") == pytest.approx(-2.0625)
    # interp: from -2.0625 at 7.75 to 1.075 at 8.75, slope 3.1375 per s
    assert paper_fault(7.75, "interp") == pytest.approx(-2.0625)
    assert paper_fault(8.25, "interp") == pytest.approx((-2.0625 + 1.075) / 2)
    assert paper_fault(8.5, "interp") == pytest.approx(-2.0625 + 0.75 * 3.1375)
    assert paper_fault(8.75 - EPS, "interp") == pytest.approx(1.075, abs=1e-6)


# The jumps of (58) with left-closed pieces: (left limit, value at the breakpoint).
# Hand values: 0.75 sin(8*2.945) + 1 with 8*2.945 = 23.56 ~ 7.5 pi gives ~0.25;
# 8*3.9275 = 31.42 ~ 10 pi gives ~1.003; 2.55*7.25 - 17.1 = 1.3875;
# -2.55*7.25 + 17.7 = -0.7875; -2.55*7.75 + 17.7 = -2.0625; 0.8125*8.75 - 6.034375 = 1.075;
# 0.8125*10 - 6.034375 = 2.090625.
JUMPS = {
    "zero": {
        2.945: (0.0, 0.250001),
        3.9275: (1.003055, 0.75),
        7.0: (0.75, 0.75),
        7.25: (1.3875, -0.7875),
        7.75: (-2.0625, 0.0),
        8.75: (0.0, 1.075),
        10.0: (2.090625, 0.0),
    },
    "hold": {7.75: (-2.0625, -2.0625), 8.75: (-2.0625, 1.075)},
    "interp": {7.75: (-2.0625, -2.0625), 8.75: (1.075, 1.075)},
}


@pytest.mark.parametrize("gap", GAP_POLICIES)
def test_eq58_jumps_at_every_breakpoint(gap):
    expected = {**JUMPS["zero"], **JUMPS[gap]}
    assert sorted(expected) == list(PAPER_FAULT_BREAKPOINTS)
    for bp, (left, value) in expected.items():
        assert paper_fault(bp - EPS, gap) == pytest.approx(left, abs=1e-5), bp
        assert paper_fault(bp, gap) == pytest.approx(value, abs=1e-6), bp  # new piece
        assert paper_fault(bp + EPS, gap) == pytest.approx(value, abs=1e-5), bp


def test_eq58_jump_sizes():
    jumps = {
        bp: paper_fault(bp) - paper_fault(bp - EPS) for bp in PAPER_FAULT_BREAKPOINTS
    }
    assert jumps[7.25] == pytest.approx(-0.7875 - 1.3875, abs=1e-5)  # -2.175
    assert jumps[7.0] == pytest.approx(0.0, abs=1e-5)  # the only continuous one
    assert all(abs(j) > 0.2 for bp, j in jumps.items() if bp != 7.0)


def test_eq58_on_the_paper_grid():
    t = Scenario().timepts
    s = paper_fault(t)
    # the grid hits the breakpoints: the new piece applies at those samples
    assert s[2944] == 0.0 and s[2945] == pytest.approx(0.250001, abs=1e-6)
    assert s[7249] == pytest.approx(2.55 * 7.249 - 17.1)
    assert s[7250] == pytest.approx(-0.7875)
    assert s[7750] == 0.0 and s[8750] == pytest.approx(1.075)
    assert s[9999] == pytest.approx(0.8125 * 9.999 - 6.034375) and s[10000] == 0.0


def test_eq58_breakpoint_tolerance_on_an_inexact_grid():
    # 0.1 * 72.5 style rounding: a time a hair below the breakpoint takes the new piece
    assert paper_fault(7.25 - 1e-12) == pytest.approx(-0.7875)


def test_eq58_shapes_and_errors():
    assert isinstance(paper_fault(5.0), float)
    assert paper_fault(np.full((2, 3), 5.0)).shape == (2, 3)
    with pytest.raises(ValueError, match="gap must be one of 'zero', 'hold', 'interp'; found 'nan'"):
        paper_fault(8.0, gap="nan")
    with pytest.raises(ValueError, match="t must be finite"):
        paper_fault(np.inf)


def test_paper_fault_intervals():
    assert paper_fault_intervals() == [(2.945, 7.75), (8.75, 10.0)]
    assert paper_fault_intervals("hold") == [(2.945, 10.0)]
    with pytest.raises(ValueError, match="gap must be one of"):
        paper_fault_intervals("linear")


def test_grid():
    sc = Scenario()
    t = sc.timepts
    assert t.shape == (15001,) and sc.n_samples == 15001
    assert t[0] == 0.0 and t[-1] == 15.0
    np.testing.assert_allclose(np.diff(t), 1e-3)
    assert Scenario(dt=0.01, t_final=1.0).timepts.shape == (101,)
    assert Scenario(dt=0.1, t_final=0.3).n_samples == 4  # 0.3/0.1 = 2.9999999999999996
    with pytest.raises(ValueError, match="t_final must be a multiple of dt"):
        Scenario(dt=0.3, t_final=1.0)


def test_scenario_signals():
    sc = Scenario(gap="interp")
    np.testing.assert_array_equal(sc.fault(), paper_fault(sc.timepts, "interp"))
    np.testing.assert_array_equal(sc.reference(), reference(sc.timepts))
    assert sc.fault_signal().intervals == [(2.945, 10.0)]
    sig = sc.signals()
    assert set(sig) == {"timepts", "reference", "fault", "disturbance", "noise"}
    assert not sig["disturbance"].any() and not sig["noise"].any()


def test_disturbance_reproducible_and_bounded():
    t = np.arange(5000) * 1e-3
    d1 = paper_disturbance(t, seed=42)
    d2 = paper_disturbance(t, seed=42)
    np.testing.assert_array_equal(d1, d2)
    assert not np.array_equal(d1, paper_disturbance(t, seed=43))
    assert d1.min() >= 0 and d1.max() < 0.0045
    assert d1.mean() == pytest.approx(0.00225, rel=0.05)  # uniform: not zero-mean
    batch = paper_disturbance(t, seed=42, n_runs=3)
    assert batch.shape == (3, 5000)
    np.testing.assert_array_equal(batch[0], d1)
    assert not np.array_equal(batch[0], batch[1])
    rng = np.random.default_rng(42)
    np.testing.assert_array_equal(paper_disturbance(t, rng), d1)
    np.testing.assert_allclose(paper_disturbance(t, 42, amplitude=1.0) * 0.0045, d1)


def test_scenario_disturbance_and_noise():
    off = paper_scenario()
    assert off.disturbance is False
    assert not off.disturbance_signal().any()
    on = paper_scenario(disturbance=True, seed=5)
    np.testing.assert_array_equal(on.disturbance_signal(), paper_disturbance(on.timepts, 5))
    np.testing.assert_array_equal(on.disturbance_signal(), paper_scenario(True, seed=5).disturbance_signal())
    assert on.disturbance_signal(n_runs=2).shape == (2, 15001)
    noisy = Scenario(measurement_noise=0.01, seed=5)
    n1 = noisy.noise()
    np.testing.assert_array_equal(n1, Scenario(measurement_noise=0.01, seed=5).noise())
    assert not np.array_equal(n1, Scenario(measurement_noise=0.01, seed=6).noise())
    assert n1.std() == pytest.approx(0.01, rel=0.05)
    # an independent stream, not the disturbance's generator
    plain = np.random.default_rng(5).normal(0.0, 0.01, 15001)
    assert not np.array_equal(n1, plain)
    assert noisy.noise(n_runs=3).shape == (3, 15001)


def test_paper_scenario_and_windows():
    sc = paper_scenario()
    assert (sc.dt, sc.t_final, sc.gap, sc.seed) == (1e-3, 15.0, "zero", 0)
    assert PAPER_WINDOWS == [(0.2, 5.0), (5.0, 9.0), (0.2, 9.0), (9.0, 15.0)]
    with pytest.raises(TypeError, match="unexpected keyword argument.*: dtt"):
        paper_scenario(dtt=1e-3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.dt = 0.1
    assert dataclasses.replace(sc, seed=3).seed == 3


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(dt=0.0), ValueError, "dt must be positive"),
        (dict(t_final=-1.0), ValueError, "t_final must be positive"),
        (dict(gap="none"), ValueError, "gap must be one of"),
        (dict(disturbance=1), TypeError, "disturbance must be a bool; found int"),
        (dict(seed=1.5), TypeError, "seed must be an int; found float"),
        (dict(seed=-1), ValueError, "seed must be a non-negative int"),
        (dict(measurement_noise=-0.1), ValueError, "measurement_noise must be non-negative"),
        (dict(disturbance_amplitude=np.nan), ValueError, "disturbance_amplitude must be finite"),
    ],
)
def test_scenario_errors(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        Scenario(**kwargs)


def test_disturbance_errors():
    t = np.arange(10.0)
    with pytest.raises(ValueError, match="amplitude must be non-negative"):
        paper_disturbance(t, 0, amplitude=-1.0)
    with pytest.raises(ValueError, match="n_runs must be a positive int"):
        paper_disturbance(t, 0, n_runs=0)
    with pytest.raises(TypeError, match="seed must be"):
        paper_disturbance(t, "zero")
    with pytest.raises(ValueError, match="timepts must be strictly increasing"):
        paper_disturbance([0.0, 0.0], 0)
