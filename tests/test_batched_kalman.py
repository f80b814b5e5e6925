"""Batched EKF/UKF (sftc.baselines.batched) against filterpy's own objects, per step."""

import control as ct
import numpy as np
import pytest

pytest.importorskip("filterpy")

from filterpy.kalman import MerweScaledSigmaPoints, unscented_transform  # noqa: E402

from sftc.baselines import (DEFAULT_FAULT_RATE, DEFAULT_RESOLUTION, FaultEKF,  # noqa: E402
                            FaultUKF, batched)

TOL = 1e-9  # the agreement required per step, states and covariances

#: the tuning inputs the filters of these tests used as defaults before the rule asked for
#: them: the case study's fault rate (mm/s) and resolution (mm)
CASE_STUDY = dict(fault_rate=DEFAULT_FAULT_RATE, resolution=DEFAULT_RESOLUTION)


def random_model(seed=0, n=3, p=2):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= 0.95 / max(abs(np.linalg.eigvals(A)))
    return ct.ss(A, rng.normal(size=(n, 1)), rng.normal(size=(p, n)), 0, dt=0.01)


def covariances(state):
    """(N, n, n) covariances of a batch state, either engine."""
    if isinstance(state, list):
        return np.array([f.P for f in state])
    return state.P.copy()


def run_both(make, X0, Y, U):
    """Run the batch interface with both engines; states and covariances per step.

    Returns {engine: (xhat (T, N, nb), P after update (T, N, nb, nb), P after predict)}.
    """
    out = {}
    for engine in ("filterpy", "batched"):
        est = make(engine)
        st = est.batch_start(len(X0), X0, Y[0])
        xs, Pu, Pp = [], [], []
        for k in range(len(Y)):
            xh = est.batch_correct(st, Y[k])
            xs.append(xh)
            Pu.append(covariances(st))
            st = est.batch_advance(st, xh, Y[k], U[k])
            Pp.append(covariances(st))
        out[engine] = tuple(np.array(a) for a in (xs, Pu, Pp))
    return out


def assert_agree(out, tol=TOL):
    ref, got = out["filterpy"], out["batched"]
    for a, b in zip(got, ref):
        live = np.isfinite(b)
        np.testing.assert_array_equal(np.isfinite(a), live)
        assert np.max(np.abs(a[live] - b[live])) <= tol * max(1.0, np.max(np.abs(b[live])))


@pytest.fixture
def linear_data():
    rng = np.random.default_rng(5)
    T, N = 150, 6
    Y = rng.normal(size=(T, N, 2))
    Y[40:, 4] = np.nan  # run 4's plant fails at k = 40: frozen, NaN from then on
    return rng.normal(size=(N, 4)), Y, rng.normal(size=(T, N, 1))


@pytest.fixture(params=["compiled", "numpy"])
def kernels(request, monkeypatch):
    """Both paths of the batched EKF: numba kernels (when installed) and numpy."""
    from sftc.baselines import _batched_kernels

    if request.param == "numpy":
        monkeypatch.setattr(_batched_kernels, "get", lambda name, *a, **k: None)
    elif _batched_kernels.get("ekf_update") is None:
        pytest.skip("numba is not installed")
    return request.param


@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
def test_linear_filters_agree_with_filterpy_per_step(cls, linear_data, kernels):
    X0, Y, U = linear_data
    out = run_both(lambda e: cls(random_model(), [[1.0], [0.0]], noise_std=0.1, engine=e,
                                 **CASE_STUDY),
                   X0, Y, U)
    assert_agree(out)
    x = out["batched"][0]
    assert np.all(np.isnan(x[40:, 4])) and np.all(np.isfinite(x[:40, 4]))
    assert np.all(np.isfinite(np.delete(x, 4, axis=1)))


def test_ukf_with_other_sigma_point_parameters_agrees_with_filterpy(linear_data):
    X0, Y, U = linear_data
    out = run_both(lambda e: FaultUKF(random_model(1), [[1.0], [1.0]], alpha=0.3, beta=2.0,
                                      kappa=1.0, noise_std=0.05, engine=e, **CASE_STUDY), X0, Y, U)
    assert_agree(out)


@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
def test_filters_with_a_nonlinearity_agree_with_filterpy(cls, linear_data, kernels):
    X0, Y, U = linear_data

    def phi(x, u):
        return 0.05 * np.sin(x) + 0.01 * x[::-1] ** 2

    out = run_both(lambda e: cls(random_model(2), [[1.0], [0.0]], nonlinearity=phi,
                                 noise_std=0.2, engine=e, **CASE_STUDY), X0, 0.3 * Y, U)
    assert_agree(out)


def test_sigma_points_weights_and_transform_equal_filterpy():
    rng = np.random.default_rng(0)
    n, N = 5, 4
    M = rng.normal(size=(N, n, n))
    P = M @ np.swapaxes(M, 1, 2) + 0.1 * np.eye(n)
    x = rng.normal(size=(N, n))
    for alpha, beta, kappa in ((1.0, 2.0, 0.0), (0.1, 2.0, 3.0 - n), (0.5, 0.0, 1.0)):
        ref = MerweScaledSigmaPoints(n, alpha=alpha, beta=beta, kappa=kappa)
        Wm, Wc = batched.merwe_weights(n, alpha, beta, kappa)
        np.testing.assert_allclose(Wm, ref.Wm, rtol=1e-15)
        np.testing.assert_allclose(Wc, ref.Wc, rtol=1e-15)
        sig = batched.sigma_points(x, P, alpha, kappa)
        for i in range(N):
            np.testing.assert_allclose(sig[i], ref.sigma_points(x[i], P[i]), rtol=1e-12,
                                       atol=1e-12)
        f = np.tanh(sig)  # a nonlinear map of the points: the transform is not exact
        mean, cov = batched.unscented_transform(f, Wm, Wc, np.eye(n))
        for i in range(N):
            m_ref, c_ref = unscented_transform(f[i], ref.Wm, ref.Wc, np.eye(n))
            np.testing.assert_allclose(mean[i], m_ref, rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(cov[i], c_ref, rtol=1e-12, atol=1e-14)


def test_sigma_points_refuse_a_covariance_that_is_not_positive_definite():
    with pytest.raises(np.linalg.LinAlgError):
        batched.sigma_points(np.zeros((1, 2)), -np.eye(2)[None], 1.0, 0.0)


# ------------------------------------------------------------------ physical MMP model
@pytest.fixture(scope="module")
def mmp_data():
    """Dual-sensor physical MMP driven open loop; a bias on sensor 0 from k = 60."""
    from sftc.casestudy import MMPPlant

    plant = MMPPlant(nsensors=2, model="reduced")
    rng = np.random.default_rng(11)
    N, T = 3, 120
    X = np.repeat(plant.initial_state()[None], N, axis=0)
    U = 0.3 * np.sin(0.05 * np.arange(T)[:, None] + np.arange(N)[None])[:, :, None]
    Y = np.empty((T, N, 2))
    for k in range(T):
        Y[k] = plant.output(X) - plant.y_op + 0.002 * rng.standard_normal((N, 2))
        Y[k, :, 0] += 0.2 * (k >= 60)
        X = plant.step(X, U[k, :, 0] + plant.u_op, np.zeros(N))
    return plant, Y, U


@pytest.mark.parametrize("cls", [FaultEKF, FaultUKF])
def test_physical_plant_filters_agree_with_filterpy(cls, mmp_data, kernels):
    plant, Y, U = mmp_data
    make = lambda e: cls.from_plant(plant, [[1.0], [0.0]], noise_std=0.002,  # noqa: E731
                                    disturbance_rms=0.0026, engine=e, **CASE_STUDY)
    est = make("batched")
    X0 = np.hstack([est.model_state(np.repeat(plant.initial_state()[None], 3, axis=0)),
                    np.zeros((3, 1))])
    out = run_both(make, X0, Y, U)
    assert_agree(out)
    shat = out["batched"][0][:, :, 4]
    assert np.all(np.abs(shat[:50]) < 0.02)  # no fault: near zero
    assert np.all(np.abs(shat[-1] - 0.2) < 0.02)  # the bias, found within 60 ms


# ------------------------------------------------------------------ campaigns
def test_campaign_with_filterpy_objects_gives_the_batched_metrics():
    from sftc.campaign import METRIC_FIELDS, Campaign, run_campaign

    kw = dict(configs=("dual-sensor", "paper"), estimators=("ekf", "ukf", "ekf-nl", "ukf-nl"),
              faults=("bias", "stuck_at"), seeds=2, t_final=0.4)
    runs = {k: run_campaign(Campaign(kalman=k, **kw), progress=False)
            for k in ("batched", "filterpy")}
    assert len(runs["batched"]) == 2 * 4 * 2 * 2
    for a, b in zip(runs["batched"], runs["filterpy"]):
        assert (a["config"], a["estimator"], a["fault"], a["seed"]) == \
            (b["config"], b["estimator"], b["fault"], b["seed"])
        assert a["status"] == b["status"] == "ok", (a["error"], b["error"])
        for m in METRIC_FIELDS:
            if isinstance(a[m], float) and np.isnan(a[m]):
                assert np.isnan(b[m]), m
            else:
                assert a[m] == pytest.approx(b[m], rel=1e-9, abs=1e-12), m
    # the engine is a campaign parameter: part of every run's key
    assert runs["batched"][0]["campaign_key"] != runs["filterpy"][0]["campaign_key"]


def test_filter_substeps_of_campaigns():
    from sftc.campaign import Campaign, run_campaign
    from sftc.campaign._estimators import _FACTORIES
    from sftc.campaign._evaluate import configuration
    from sftc.campaign import campaign_from_dict

    cfg = configuration("dual-sensor", 8)
    # the default: a model with one sub-step per sample, not the simulated plant
    default = _FACTORIES["ukf-nl"](cfg, Campaign())
    assert default.model.plant.substeps == 1 and cfg.plant.substeps == 8
    # None: the simulated plant itself (bitwise its stepper)
    own = _FACTORIES["ekf-nl"](cfg, Campaign(filter_substeps=None))
    assert own.model.plant is cfg.plant
    assert campaign_from_dict({"filter_substeps": 2}).filter_substeps == 2
    # a campaign parameter: part of every run's key, and it changes the numbers
    kw = dict(configs=("dual-sensor",), estimators=("ekf-nl",), faults=("bias",), seeds=1,
              t_final=0.3)
    a, b = (run_campaign(Campaign(filter_substeps=s, **kw), progress=False)[0]
            for s in (1, None))
    assert a["status"] == b["status"] == "ok"
    assert a["campaign_key"] != b["campaign_key"]
    assert a["fault_rmse"] != b["fault_rmse"]
    assert a["fault_rmse"] == pytest.approx(b["fault_rmse"], rel=1e-2)


def test_plant_model_filter_survives_its_own_divergence():
    # paper-mismatch, gain fault, the relief-level load of benchmarks/stress.py: the EKF
    # on the plant model diverges (its estimate reaches 2000 MPa), where one sub-step of
    # its model does not converge; the run completes, its failed model steps refined
    from sftc.campaign import Campaign, run_campaign

    c = Campaign(configs=("paper-mismatch",), estimators=("ekf-nl",), faults=("gain",),
                 seeds=(8,), disturbance_amplitude=9.1)
    [r] = run_campaign(c, progress=False)
    assert r["status"] == "ok", r["error"]


def test_kalman_option_of_campaigns_files_and_cli():
    from sftc.benchmark import campaign_from_args
    from sftc.campaign import Campaign
    from sftc.campaign import CampaignFileError, campaign_from_dict
    from sftc.cli import build_parser

    assert Campaign().kalman == "batched" and "ekf-nl" in Campaign().estimators
    assert campaign_from_dict({"kalman": "filterpy"}).kalman == "filterpy"
    with pytest.raises(CampaignFileError, match="kalman must be one of 'batched', "
                                                 "'filterpy'; found 'numba'"):
        campaign_from_dict({"kalman": "numba"})
    with pytest.raises(CampaignFileError, match="kalman: must be a string"):
        campaign_from_dict({"kalman": 1})
    args = build_parser().parse_args(["benchmark", "--runs", "1", "--kalman", "filterpy"])
    assert campaign_from_args(args).kalman == "filterpy"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["benchmark", "--kalman", "numba"])


def test_ukf_refuses_a_covariance_that_is_not_positive_definite(kernels):
    # both paths: the points of the posterior, and those of the prior (Q < 0 here)
    ukf = FaultUKF(random_model(), [[1.0], [0.0]], noise_std=0.1, **CASE_STUDY)
    st = ukf.batch_start(2, np.zeros((2, 4)), None)
    st.P[1] = -np.eye(4)
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        ukf.batch_advance(st, None, None, np.zeros((2, 1)))
    # a given Q < 0 is refused when the filter is built; set it behind the constructor's
    # back to reach the kernel's own check
    with pytest.raises(ValueError, match="Q must be positive semidefinite; found smallest "
                                         "eigenvalue -1"):
        FaultUKF(random_model(), [[1.0], [0.0]], noise_std=0.1, Q=-np.eye(4), **CASE_STUDY)
    ukf = FaultUKF(random_model(), [[1.0], [0.0]], noise_std=0.1, **CASE_STUDY)
    ukf.Q = -np.eye(4)
    st = ukf.batch_start(2, np.zeros((2, 4)), None)
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        ukf.batch_advance(st, None, None, np.zeros((2, 1)))


@pytest.mark.parametrize("n, p", [(5, 2), (3, 1), (8, 3)])
def test_specialized_kernels_give_bitwise_the_generic_kernels_numbers(n, p):
    # a batch of SPECIALIZE_ROWS runs or more gets the kernels compiled for its
    # dimensions: the same operations in the same order, so the same bits (a reordered
    # sum or a wrong constant dimension would change them on these random data)
    from sftc.baselines import _batched_kernels as bk

    if bk.get("ekf_update") is None:
        pytest.skip("numba is not installed")
    N, K = bk.SPECIALIZE_ROWS, 2 * n + 1
    rng = np.random.default_rng(n * 10 + p)
    G = rng.normal(size=(N, n, n)) * np.logspace(-3, 2, n)
    P0 = G @ np.swapaxes(G, 1, 2) + np.eye(n)
    x0, z = rng.normal(size=(N, n)) * 100, rng.normal(size=(N, p))
    H, F = rng.normal(size=(p, n)), rng.normal(size=(N, n, n))
    G = rng.normal(size=(p, p))
    R, Q = G @ G.T + np.eye(p), np.eye(n) * 0.3
    Wm, Wc = rng.uniform(0.01, 0.2, K), rng.uniform(0.01, 0.2, K)
    rows = np.arange(N)
    sf = rng.normal(size=(N, K, n))

    def run(**dims):
        if dims:
            assert bk.get("ukf_update", N, **dims) is not bk.get("ukf_update")

        def get(name, *keep):
            return bk.get(name, N, **{d: dims[d] for d in keep if d in dims})
        out = {}
        x, P, o = x0.copy(), P0.copy(), np.empty((N, n))
        get("ekf_update", "n", "p")(x, P, H, R, z, rows, o)
        get("ekf_predict", "n")(x, P, x0 * 0.5, F, Q, rows)
        out["ekf"] = (x, P, o)
        x, P, sig = x0.copy(), P0.copy(), np.empty((N, K, n))
        assert get("ukf_sigmas", "n")(x, P, rows, 1.7, sig)
        sig2 = np.empty_like(sig)
        assert get("ukf_prior", "n", "K")(sf, Wm, Wc, Q, 1.7, rows, x, P, sig2)
        x2, P2 = x.copy(), P.copy()
        get("ukf_update", "n", "p", "K")(x2, P2, sig2, H, Wm, Wc, R, z, rows, o)
        out["ukf"] = (sig, x, P, sig2, x2, P2, o)
        return out

    generic, special = run(), run(n=n, p=p, K=K)
    for name in generic:
        for a, b in zip(generic[name], special[name]):
            assert np.all(np.isfinite(a))
            assert np.array_equal(a, b), name


def test_specialized_kernel_falls_back_to_the_generic_one_without_a_writable_dir(
        monkeypatch, tmp_path):
    # the generated source cannot be written (a directory below a regular file): the
    # generic kernel serves the large batch, with its numbers
    from sftc import _cache
    from sftc.baselines import _batched_kernels as bk

    if bk.get("ekf_update") is None:
        pytest.skip("numba is not installed")
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setattr(_cache, "kernel_source_dir", lambda: str(blocker / "kernels"))
    key = ("ekf_update", ("n", 7), ("p", 2))
    monkeypatch.delitem(bk._COMPILED, key, raising=False)
    try:
        assert bk.get("ekf_update", bk.SPECIALIZE_ROWS, n=7, p=2) is bk.get("ekf_update")
    finally:
        bk._COMPILED.pop(key, None)  # not kept for the tests that follow
