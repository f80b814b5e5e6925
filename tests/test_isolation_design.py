"""The fault-to-noise gap of a bank against an independent frequency sweep, and
``design_uio_bank(objective="isolation")`` on the slow three-tank plant (issue 24, item 2)."""

import control as ct
import numpy as np
import pytest

import sftc
from sftc.bank import fault_to_noise_gap
from sftc.casestudy.models import DUAL_REGION
from sftc.casestudy.triplex import NOISE_STD, triplex_model
from sftc.plants.three_tank import three_tank_model

FAST = sftc.Disk(0.5, 0.45)  # the region, at which the tank-1 sensors look alike
TANK_NOISE = 1e-6  # (1 mm)^2


@pytest.fixture(scope="module")
def tanks():
    return three_tank_model()[0]


@pytest.fixture(scope="module")
def chosen(tanks):
    return sftc.design_uio_bank(tanks, objective="isolation", noise_cov=TANK_NOISE)


@pytest.fixture(scope="module")
def fast(tanks):
    return sftc.design_uio_bank(tanks, region=FAST, noise_cov=TANK_NOISE)


def _sweep(bank, R, Qd=None, bands=((0.0, 0.0),), n=20001):
    """The gap per band by a dense sweep of control.frequency_response, from the members'
    own matrices (F, L, H, C_bar, Sigma, Dd_bar: not sftc's residual model)."""
    dt, p, h = bank.dt, bank.noutputs, bank.nmembers
    w_all = np.concatenate([[0.0], np.geomspace(1e-7, np.pi / dt, n)])
    Rh = np.linalg.cholesky(R * np.eye(p) if np.ndim(R) == 0 else R)
    pairs, noise = np.full((len(bands), h, h), np.nan), np.zeros(h)
    for i, m in enumerate(bank.members):
        C = m.descriptor.C
        Dv = np.eye(p) - C @ m.H
        B, D = -m.L @ Rh, Dv @ Rh
        if Qd is not None:
            B = np.hstack([B, m.Sigma @ m.descriptor.Dd * np.sqrt(Qd)])
            D = np.hstack([D, np.zeros((p, 1))])
        resp = ct.frequency_response(ct.ss(m.F, B, C, D, dt=dt), w_all).frdata
        noise[i] = np.linalg.svd(np.moveaxis(resp, -1, 0), compute_uv=False)[:, 0].max()
        for j, Fj in enumerate(bank.Fs_list):
            if j == i:
                continue
            path = ct.ss(m.F, -m.L @ Fj, C, Dv @ Fj, dt=dt)
            for b, (lo, hi) in enumerate(bands):
                w = np.array([lo]) if hi == lo else np.unique(np.concatenate(
                    [np.linspace(lo, hi, n // 2), np.geomspace(max(lo, 1e-7), hi, n // 2)]))
                fr = ct.frequency_response(path, w).frdata.reshape(p, Fj.shape[1], -1)
                s = np.linalg.svd(np.moveaxis(fr, -1, 0), compute_uv=False)[:, -1]
                pairs[b, i, j] = s.min() / noise[i]
    return pairs, noise


def _close(a, b, rtol):
    both = ~np.isnan(b)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.all(np.abs(a[both] / b[both] - 1.0) < rtol), (a, b)


# 1 %: the accuracy. The sweep is a lower bound of an H_inf norm (and an upper
# bound of an H_- index) on a geometric grid of 20001 points (relative spacing 8e-4), so
# it misses a peak of half-width (1 - |pole|)/dt by a relative (spacing / width)^2 at
# most: below 1e-3 for the poles here ((1 - |pole|) >= 2e-3).
RTOL = 0.01


@pytest.mark.parametrize("region", [FAST, sftc.Disk(0.995, 0.0045)])
def test_gap_matches_a_dense_sweep_on_the_three_tank_plant(tanks, region):
    bank = sftc.design_uio_bank(tanks, region=region, noise_cov=TANK_NOISE)
    gap = bank.fault_to_noise_gap
    pairs, noise = _sweep(bank, TANK_NOISE * np.eye(4))
    pairs = pairs[0]
    _close(gap.pairs, pairs, RTOL)
    # the refinement finds the peak the grid samples, or a higher point of it
    assert np.all(gap.noise_gain >= noise * (1 - 1e-9))
    assert np.isnan(np.diag(gap.pairs)).all()
    assert gap.overall == np.nanmin(gap.pairs) and gap.band == (0.0, 0.0)
    # at DC the numerator is the bank's dc_gains (an independent formula, T_i(1) F_s,j)
    G = bank.dc_gains()
    off = ~np.eye(4, dtype=bool)
    assert np.allclose(gap.fault_gain[off], G[off], rtol=1e-9)


def test_gap_with_disturbance_and_bands_on_the_mmp_triplex():
    sys, Dd = triplex_model()
    R, Qd = NOISE_STD ** 2, 0.5
    bank = sftc.design_uio_bank(sys, Dd=Dd, region=sftc.Disk(*DUAL_REGION), noise_cov=R,
                                disturbance_cov=Qd)
    gap = bank.fault_to_noise_gap
    bands = [(0.0, 5.0), (50.0, 200.0)]
    swept = _sweep(bank, R, Qd, bands=[(0.0, 0.0)] + bands)[0]
    _close(gap.pairs, swept[0], RTOL)
    # without the disturbance the denominator can only shrink
    g0 = fault_to_noise_gap(bank, R)
    assert np.all(g0.noise_gain <= gap.noise_gain * (1 + 1e-12))
    gb = fault_to_noise_gap(bank, R, band=bands, disturbance_cov=Qd)
    assert len(gb.by_band) == 2 and gb.bands == tuple(bands)
    for sub, b in zip(gb.by_band, swept[1:]):
        _close(sub.pairs, b, RTOL)
    # the union's H_- is the smaller of the bands'
    assert np.allclose(gb.pairs, np.fmin(gb.by_band[0].pairs, gb.by_band[1].pairs),
                       equal_nan=True)
    assert "worst pair" in str(gb)


def test_isolation_objective_picks_the_largest_certified_gap(chosen, fast):
    search = chosen.design_search
    gaps = np.array([c.gap for c in search.candidates])
    assert all(c.certified for c in search.candidates)
    assert chosen.fault_to_noise_gap.overall == gaps[search.chosen]
    assert np.all(chosen.fault_to_noise_gap.overall >= gaps * (1 - 1e-6))
    assert all(m.certificate.ok for m in chosen.members)
    assert all(search.region.contains(m.poles()).all() for m in chosen.members)
    assert fast.design_search is None
    # the slow plant needs slow observers: the fast disk's gap is far below
    assert chosen.fault_to_noise_gap.overall > 5 * fast.fault_to_noise_gap.overall
    assert "*" in str(search)


def _clopper_pearson(k, n):
    from scipy.stats import beta

    lo = beta.ppf(0.025, k, n - k + 1) if k > 0 else 0.0
    hi = beta.ppf(0.975, k + 1, n - k) if k < n else 1.0
    return lo, hi


def test_chosen_bank_isolates_the_tank1_bias(chosen, fast):
    """A 0.05 m bias on sensor 0 (of the pair on tank 1), 1 mm noise, chi2 at 1e-3:
    Monte Carlo, seed 24, 8 runs of 3000 samples, fault from sample 1000 (16000 faulty
    samples). The share isolated as sensor 0, with its 95 % Clopper-Pearson interval (over
    samples, which are correlated within a run: the interval is indicative)."""
    rng = np.random.default_rng(24)
    T, k0, runs = 3000, 1000, 8
    hits = {"fast": 0, "chosen": 0}
    for _ in range(runs):
        y = 1e-3 * rng.standard_normal((4, T))
        y[0, k0:] += 0.05
        for name, bank in (("fast", fast), ("chosen", chosen)):
            res = bank.isolate(y, np.zeros((2, T)), noise_cov=TANK_NOISE, false_alarm=1e-3,
                               test="chi2")
            hits[name] += int(np.sum(res.isolated[k0:] == 0))
    n = runs * (T - k0)
    lo_c, _ = _clopper_pearson(hits["chosen"], n)
    _, hi_f = _clopper_pearson(hits["fast"], n)
    print(f"isolated share: fast {hits['fast'] / n:.4f} (CP upper {hi_f:.4f}), chosen "
          f"{hits['chosen'] / n:.4f} (CP lower {lo_c:.4f})")
    assert lo_c > 0.9 and hi_f < 0.1


def test_uncertifiable_candidates_are_skipped_and_reported():
    # the second state is unobserved: its mode 0.5 no gain moves
    sys = ct.ss([[0.9, 0.0], [0.0, 0.5]], [[1.0], [1.0]], [[1.0, 0.0]] * 3, 0, dt=0.1)
    bank = sftc.design_uio_bank(sys, objective="isolation", noise_cov=0.01,
                                candidates=[sftc.Disk(0.9, 0.05), sftc.Disk(0.5, 0.45)])
    first, second = bank.design_search.candidates
    assert not first.certified and "UIOExistenceError" in first.reason
    assert np.isnan(first.gap) and second.certified and bank.design_search.chosen == 1
    with pytest.raises(sftc.InfeasibleDesignError, match="no candidate region"):
        sftc.design_uio_bank(sys, objective="isolation", noise_cov=0.01,
                             candidates=[sftc.Disk(0.9, 0.05)])


def test_bad_input(tanks, fast):
    with pytest.raises(TypeError, match="objective='isolation' needs noise_cov"):
        sftc.design_uio_bank(tanks, objective="isolation")
    with pytest.raises(ValueError, match="candidates=.*found region=Disk"):
        sftc.design_uio_bank(tanks, objective="isolation", noise_cov=1e-6, region=FAST)
    with pytest.raises(ValueError, match="objective must be None or 'isolation'; found 'iso'"):
        sftc.design_uio_bank(tanks, objective="iso", noise_cov=1e-6)
    with pytest.raises(ValueError, match="at least two hypotheses"):
        sftc.design_uio_bank(tanks, [np.eye(4)[:, :1]], objective="isolation",
                             noise_cov=1e-6)
    with pytest.raises(ValueError, match="candidates and gain_weights .* without it"):
        sftc.design_uio_bank(tanks, region=FAST, candidates=[FAST])
    with pytest.raises(ValueError, match="candidates and gain_weights .* without it"):
        sftc.design_uio_bank(tanks, region=FAST, gain_weights=[1.0])
    with pytest.raises(ValueError, match=r"gain_weights must be positive and finite; "
                                         r"found \[-1.0\]"):
        sftc.design_uio_bank(tanks, objective="isolation", noise_cov=1e-6,
                             gain_weights=[1.0, -1.0])
    with pytest.raises(TypeError, match="gain_weights must be a sequence"):
        sftc.design_uio_bank(tanks, objective="isolation", noise_cov=1e-6,
                             gain_weights="small")
    with pytest.raises(TypeError, match="candidates must be a list of regions"):
        sftc.design_uio_bank(tanks, objective="isolation", noise_cov=1e-6, candidates=3)
    with pytest.raises(TypeError, match="region must be an sftc.Disk"):
        sftc.design_uio_bank(tanks, objective="isolation", noise_cov=1e-6,
                             candidates=[(0.5, 0.4)])
    with pytest.raises(ValueError, match=r"band must satisfy 0 <= lo <= hi <= pi/dt = "
                                         r"3.14159 rad/s; found \(0.0, 4.0\)"):
        fault_to_noise_gap(fast, 1e-6, band=(0.0, 4.0))
    with pytest.raises(TypeError, match="band must be"):
        fault_to_noise_gap(fast, 1e-6, band="dc")
    with pytest.raises(ValueError, match="disturbance_cov was given but the bank has no Dd"):
        fault_to_noise_gap(fast, 1e-6, disturbance_cov=1.0)
    with pytest.raises(ValueError, match="noise_cov"):
        fault_to_noise_gap(fast, -1.0)


# ---------------------------------------------------------------- the search over the gain
def test_riccati_gain_is_the_kalman_gain_of_the_shifted_dynamics(fast):
    """The gain of sftc.bank._gains against an independent oracle: the Riccati recursion
    of the time-varying Kalman predictor of (A_s, C) iterated to its fixed point (not
    scipy's Schur solver), for two weights; then its poles lie in the disk."""
    from sftc.bank._gains import riccati_gain
    from sftc.lmi.scaling import diagonal_scaling

    m, R = fast.members[0], TANK_NOISE * np.eye(4)
    SA, C = m.SA, m.descriptor.C
    As = (SA - FAST.center * np.eye(SA.shape[0])) / FAST.radius
    d = np.diag(diagonal_scaling(SA, C))
    for w in (1.0, 1e-2):
        Q = w * TANK_NOISE * np.diag(d ** 2)
        X = Q.copy()
        for _ in range(20000):
            K = As @ X @ C.T @ np.linalg.inv(C @ X @ C.T + R)
            X_new = As @ X @ As.T - K @ C @ X @ As.T + Q
            if np.allclose(X_new, X, rtol=1e-13, atol=0):
                break
            X = X_new
        K = As @ X @ C.T @ np.linalg.inv(C @ X @ C.T + R)
        L1 = riccati_gain(m, FAST, R, w)
        # both are the fixed point of the same recursion; the iteration stops at 1e-13
        # relative change of X, and the gain is well conditioned in X here
        assert np.allclose(L1, FAST.radius * K, rtol=1e-8, atol=1e-12 * np.abs(L1).max())
        assert FAST.contains(np.linalg.eigvals(SA - L1 @ C)).all()


def test_gain_search_beats_the_regions_alone(tanks, chosen):
    """Searching the gain too (issue 24, item 2: "over regions and, where free, the
    gain") finds a larger worst-pair gap than the regions with the LMIs' gains, and every
    member it returns is certified with its poles in the region."""
    regions_only = sftc.design_uio_bank(tanks, objective="isolation", noise_cov=TANK_NOISE,
                                        gain_weights=())
    search = chosen.design_search
    assert all(g == "lmi" for c in regions_only.design_search.candidates for g in c.gains)
    # the slow plant: the minimum-energy Riccati gains (poles as slow as the disk allows)
    # more than double the gap of the LMIs' gains at the best region
    assert chosen.fault_to_noise_gap.overall > 2 * regions_only.fault_to_noise_gap.overall
    chosen_c = search.candidates[search.chosen]
    assert any(g.startswith("riccati(") for g in chosen_c.gains)
    for c in search.candidates:
        # the LMIs' gain is among those compared, member by member
        assert c.gap >= c.lmi_gap * (1 - 1e-9)
    for m in chosen.members:
        assert m.certificate.ok
        assert sftc.certify(m, region=search.region).ok
        assert search.region.contains(m.poles()).all()
    assert "LMI gains" in str(search)
    _assert_joint_margins_regular(tanks, chosen, TANK_NOISE)


def test_gain_search_on_the_fully_measured_quadruple_tank():
    """The plant of the literature (Johansson 2000, C = k_c I, 0.01 V noise): the LMIs'
    gains tell its sensors apart poorly at every certified region; the Riccati gains of
    the same regions lift the worst pair's gap several fold."""
    from test_multiloop import quadruple_tank

    P = quadruple_tank()
    kw = dict(objective="isolation", noise_cov=1e-4,
              candidates=[sftc.Disk(0.9, 0.09), sftc.Disk(0.95, 0.045)])
    both = sftc.design_uio_bank(P, **kw)
    regions = sftc.design_uio_bank(P, gain_weights=(), **kw)
    assert both.fault_to_noise_gap.overall > 3 * regions.fault_to_noise_gap.overall
    assert all(m.certificate.ok for m in both.members)
    _assert_joint_margins_regular(P, both, 1e-4)


def _assert_joint_margins_regular(sys, bank, R):
    """The design for isolation keeps the joint GLR (the loop's decision) working: every
    hypothesis isolable from a fault under the library's own 'poor margin' mark of 10
    noise std (window 50, false alarm 1e-3). Slower gains (w -> 0) break this: the
    joint signal's window covariance turns numerically singular (sftc.bank._gains)."""
    from sftc.bank._margin import POOR_MARGIN_STD

    rep = sftc.isolability(sys, noise_cov=R, bank=bank, window=50, false_alarm=1e-3)
    assert np.all(rep.min_isolable_fault < POOR_MARGIN_STD * np.sqrt(R))


def test_the_gain_is_not_searched_where_the_lmi_certifies_more():
    """With a disturbance, only the LMIs' gain carries the bound gamma of (31): the search
    keeps it and says why."""
    sys, Dd = triplex_model()
    bank = sftc.design_uio_bank(sys, Dd=Dd, objective="isolation", noise_cov=NOISE_STD ** 2,
                                candidates=[FAST])
    c = bank.design_search.candidates[0]
    assert c.gains == ("lmi",) * 3 and "gamma" in c.gain_note
    assert c.gap == c.lmi_gap
    assert all(m.certificate.gamma is not None for m in bank.members)
