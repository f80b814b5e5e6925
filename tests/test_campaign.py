"""Campaign runner: fault injection, metrics, executors, failures, writers, CLI."""

import json
import math
import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("filterpy")

from sftc import campaign as cp  # noqa: E402
from sftc.faults import FaultSignal, bias, gain, make_fault, ramp, stuck_at  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def tiny(**kw):
    base = dict(configs=("paper",), estimators=("uio", "ekf", "ukf", "none"),
                faults=("bias", "stuck_at", "noise_burst"), seeds=3, t_final=0.3,
                measurement_noise=0.001, batch_size=2)
    base.update(kw)
    return cp.Campaign(**base)


from conftest import assert_same_results as same, result_numbers as numbers  # noqa: E402


@pytest.fixture(scope="module")
def inprocess():
    c = tiny()
    return c, cp.run_campaign(c, progress=False)


# --------------------------------------------------------------------------- faults
@pytest.mark.parametrize("make", [
    lambda t: stuck_at(t, t_on=0.2, t_off=0.5),
    lambda t: stuck_at(t, t_on=0.0, value=1.25),
    lambda t: gain(t, t_on=0.3, factor=0.25),
    lambda t: bias(t, t_on=0.1, magnitude=-0.5, t_off=0.4),
])
def test_injector_step_by_step_equals_fault_signal_apply(make):
    t = np.linspace(0.0, 1.0, 11)
    f = make(t)
    Y = np.vstack([np.sin(3 * t) + 2, np.cos(t)])  # two runs (N = 2), one sensor
    inj = cp.SensorFaultInjector([f, f], Fs=[[1.0]])
    state, ys, ss = inj.start(), [], []
    for k in range(t.size):
        y, s, state = inj.step(k, Y[:, k:k + 1], state)
        ys.append(y[:, 0])
        ss.append(s[:, 0])
    np.testing.assert_allclose(np.array(ys).T, f.apply(Y))
    np.testing.assert_allclose(np.array(ss).T, f.equivalent_additive(Y))


def test_injector_batch_of_different_stuck_faults_on_one_of_two_sensors():
    # runs stuck at different times (one at a given value, one released and stuck
    # again), on sensor 1 only: each run as FaultSignal.apply, sensor 0 untouched, and
    # the state passed in is never modified (a new one is returned)
    from sftc.faults import FaultSignal

    t = np.linspace(0.0, 1.0, 21)
    again = FaultSignal(values=np.where((t >= 0.1) & (t < 0.3) | (t >= 0.6), 1.0, 0.0),
                        intervals=[(0.1, 0.3), (0.6, 1.0)], kind="stuck_twice",
                        mode="stuck")
    faults = [stuck_at(t, t_on=0.2, t_off=0.5), stuck_at(t, t_on=0.0, value=1.25),
              again, stuck_at(t, t_on=0.95)]
    rng = np.random.default_rng(0)
    Y = rng.normal(size=(4, 2, t.size))
    inj = cp.SensorFaultInjector(faults, Fs=[[0.0], [1.0]])
    state, ys = inj.start(), []
    for k in range(t.size):
        before = {key: v.copy() for key, v in state.items()}
        y, s, new = inj.step(k, Y[:, :, k], state)
        for key in before:
            np.testing.assert_array_equal(state[key], before[key])
        np.testing.assert_array_equal(s[:, 0], y[:, 1] - Y[:, 1, k])
        ys.append(y)
        state = new
    ys = np.stack(ys, axis=-1)
    np.testing.assert_array_equal(ys[:, 0], Y[:, 0])
    for i, f in enumerate(faults):
        np.testing.assert_array_equal(ys[i, 1], f.apply(Y[i, 1]))


def test_injector_acts_on_the_faulty_sensor_only():
    t = np.arange(4.0)
    inj = cp.SensorFaultInjector([gain(t, t_on=1.0, factor=3.0)], Fs=[[1.0], [0.0]])
    y, s, _ = inj.step(2, np.array([[1.0, 1.0]]), inj.start())
    assert y.tolist() == [[3.0, 1.0]] and s.tolist() == [[2.0]]
    with pytest.raises(ValueError, match="gain faults need a single fault channel"):
        cp.SensorFaultInjector([gain(t, 1.0, 2.0)], Fs=np.eye(2))
    with pytest.raises(ValueError, match="stuck faults need a single fault channel"):
        cp.SensorFaultInjector([bias(t, 1.0, 1.0), stuck_at(t, 1.0)], Fs=np.eye(2))


def test_injector_mixed_modes_give_each_run_its_own_modes_numbers():
    """A batch of additive, gain and stuck faults: every run's y and s bitwise those of
    a batch of its mode alone, sensor 0 untouched, the state passed in never modified."""
    t = np.linspace(0.0, 1.0, 41)
    faults = [bias(t, t_on=0.2, magnitude=0.7), gain(t, t_on=0.3, factor=1.5),
              stuck_at(t, t_on=0.25, t_off=0.6), ramp(t, t_on=0.1, slope=2.0),
              stuck_at(t, t_on=0.5, value=-0.4), gain(t, t_on=0.0, factor=0.5)]
    Fs = [[0.0], [1.0]]
    Y = np.random.default_rng(1).normal(size=(len(faults), 2, t.size))
    mixed = cp.SensorFaultInjector(faults, Fs)
    assert mixed.mode == "mixed"
    alone = [cp.SensorFaultInjector([f], Fs) for f in faults]
    st, st1 = mixed.start(), [a.start() for a in alone]
    for k in range(t.size):
        before = {key: v.copy() for key, v in st.items()}
        y, s, new = mixed.step(k, Y[:, :, k], st)
        for key in before:
            np.testing.assert_array_equal(st[key], before[key])
        st = new
        for i, a in enumerate(alone):
            yi, si, st1[i] = a.step(k, Y[i:i + 1, :, k], st1[i])
            np.testing.assert_array_equal(y[i:i + 1], yi)
            np.testing.assert_array_equal(s[i:i + 1], si)
    np.testing.assert_array_equal(y[:, 0], Y[:, 0, -1])


def _paper_plant():
    cfg = cp.configuration("paper", None)
    return cfg


def test_injector_hook_is_exact_for_additive_faults():
    """Through the sensor_fault hook, an additive fault gives the simulator's own numbers
    (``fault=`` through Fs), to the order of the additions."""
    from sftc.pid import PAPER_GAINS
    from sftc.simulate import simulate_closed_loop

    cfg = _paper_plant()
    t = np.arange(400) * 1e-3
    f = bias(t, t_on=0.1, magnitude=0.5)
    noise = 1e-3 * np.random.default_rng(0).standard_normal((1, 1, t.size))
    kw = dict(timepts=t, reference=np.full(t.size, 1.5), Fs=cfg.Fs, threshold=0.05,
              initial_state=cfg.plant.initial, backend="numpy", noise=noise)
    ref = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS, fault=f.values, **kw)
    got = simulate_closed_loop(cfg.plant, cfg.observer, PAPER_GAINS,
                               sensor_fault=cp.SensorFaultInjector([f], cfg.Fs), **kw)
    for name in ("position", "measured", "shat", "alarm", "control"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                   atol=1e-13)
    assert got.alarm.any()  # the fault is seen
    np.testing.assert_array_equal(got.fault[0, 0], f.values)


def test_injector_hook_stuck_sensor_holds_the_noisy_reading():
    from sftc.pid import PAPER_GAINS
    from sftc.simulate import simulate_closed_loop

    cfg = _paper_plant()
    t = np.arange(300) * 1e-3
    f = stuck_at(t, t_on=0.1, t_off=0.2)
    noise = 1e-3 * np.random.default_rng(1).standard_normal((1, 1, t.size))
    sig = simulate_closed_loop(cfg.plant, None, PAPER_GAINS, timepts=t, reference=1.5 + t,
                               noise=noise, sensor_fault=cp.SensorFaultInjector([f], cfg.Fs),
                               Fs=cfg.Fs, initial_state=cfg.plant.initial)
    healthy = sig.position[0] + noise[0, 0]
    y = sig.measured[0, 0]
    on = f.active_mask(t)
    np.testing.assert_allclose(y[~on], healthy[~on])
    assert np.all(y[on] == healthy[100])  # frozen at its (noisy) value at onset
    np.testing.assert_allclose(sig.fault[0, 0], y - healthy, atol=1e-15)


class Exploding:
    """A LinearPlant that raises when any run leaves |position| < 3 (one failing run)."""

    def __init__(self, plant):
        self._plant = plant

    def __getattr__(self, name):
        return getattr(self._plant, name)

    def step(self, x, u, d):
        if np.any(np.abs(x[:, 0]) > 3):
            raise FloatingPointError("position out of range")
        return self._plant.step(x, u, d)


@pytest.mark.parametrize("estimator", ["none", "ukf"])
def test_guarded_plant_stops_only_the_failing_run(estimator):
    from sftc.pid import PAPER_GAINS
    from sftc.simulate import simulate_closed_loop

    cfg = _paper_plant()
    est = cp._FACTORIES[estimator](cfg, tiny())
    t = np.arange(300) * 1e-3
    ref = np.array([[1.5], [10.0], [1.6]]) + 0 * t  # run 1 drives the plant out of range
    kw = dict(timepts=t, fault=0 * t, Fs=cfg.Fs, initial_state=cfg.plant.initial,
              threshold=0.05)
    guard = cp._GuardedPlant(Exploding(cfg.plant), 3)
    with np.errstate(invalid="ignore"):
        sig = simulate_closed_loop(guard, est, PAPER_GAINS, reference=ref, **kw)
    assert list(guard.errors) == [1]
    k, exc = guard.errors[1]
    assert "out of range" in str(exc) and 0 < k < 300
    assert np.all(sig.position[1, k + 1:] == sig.position[1, k])  # frozen, finite
    alone = simulate_closed_loop(cfg.plant, est, PAPER_GAINS, reference=ref[[0, 2]], **kw)
    np.testing.assert_allclose(sig.position[[0, 2]], alone.position, rtol=1e-12)


# --------------------------------------------------------------------------- metrics
def test_run_metrics_on_hand_made_arrays():
    t = np.arange(10) * 0.1
    s = np.where((t >= 0.3 - 1e-9) & (t < 0.6 - 1e-9), 1.0, 0.0)
    shat = s.copy()
    shat[3] = 0.0  # one sample late
    alarm = np.zeros(10, bool)
    alarm[[4, 5, 8]] = True
    sig = SimpleNamespace(reference=np.ones((1, 10)), position=np.ones((1, 10)),
                          shat=shat[None, None], alarm=alarm[None])
    sig.position[0, 9] = 0.0
    m = cp.run_metrics(t, sig, 0, bias(t, t_on=0.3, magnitude=1.0, t_off=0.6), s[None],
                       grace=0.1)
    assert m["fault_rmse"] == pytest.approx(math.sqrt(1 / 10))
    assert m["fault_max_error"] == 1.0
    assert m["detection_delay"] == pytest.approx(0.1)
    # fault-free time: 10 samples minus [0.3, 0.7) -> 6 samples; alarm at 0.8 s
    assert m["false_alarm_rate"] == pytest.approx(1 / 6)
    assert (m["false_alarm_samples"], m["fault_free_samples"]) == (1, 6)
    assert m["missed_detection"] is False
    assert m["tracking_rmse"] == pytest.approx(math.sqrt(0.1))
    assert m["tracking_max"] == 1.0
    none = cp.run_metrics(t, sig, 0, bias(t, 0.3, 1.0), s[None], estimated=False)
    assert math.isnan(none["fault_rmse"]) and math.isnan(none["missed_detection"])
    silent = SimpleNamespace(**{**vars(sig), "alarm": np.zeros((1, 10), bool)})
    m2 = cp.run_metrics(t, silent, 0, bias(t, 0.3, 1.0, 0.6), s[None])
    assert m2["missed_detection"] is True and math.isnan(m2["detection_delay"])


def test_summarize_counts_failures_and_missed_detections():
    rows = [dict(config="c", estimator="e", fault="f", status="ok", fault_rmse=r,
                 detection_delay=d, false_alarm_rate=0.0, missed_detection=m,
                 tracking_rmse=1.0, tracking_max=2.0, fault_max_error=r, us_per_step=2.0)
            for r, d, m in ((1.0, 0.1, False), (3.0, math.nan, True))]
    rows.append(dict(config="c", estimator="e", fault="f", status="failed",
                     fault_rmse=math.nan, us_per_step=math.nan))
    s = cp.summarize(rows)[0]
    assert (s["runs"], s["failed"]) == (3, 1)
    assert s["fault_rmse"] == {"mean": 2.0, "std": pytest.approx(math.sqrt(2)), "n": 2}
    assert s["detection_delay"]["n"] == 1 and s["detection_delay"]["std"] == 0.0
    assert s["missed_detection_rate"] == 0.5 and s["us_per_step"] == 2.0
    assert "| c | f | e | 3 | 1 | 2.0000 ± 1.4142 |" in cp.markdown_table([s])


# --------------------------------------------------------------------------- campaign
def test_campaign_validation():
    with pytest.raises(ValueError, match="configs must be among"):
        cp.Campaign(configs=("nope",))
    with pytest.raises(ValueError, match="estimators must be among .* found 'kf'"):
        cp.Campaign(estimators=("uio", "kf"))
    with pytest.raises(ValueError, match="FaultSpec kind must be one of"):
        cp.Campaign(faults=("bias", "drift"))
    with pytest.raises(ValueError, match="fault names must be unique"):
        cp.Campaign(faults=("bias", "bias"))
    with pytest.raises(ValueError, match="seeds must be non-negative ints"):
        cp.Campaign(seeds=(0, -1))
    with pytest.raises(ValueError, match="batch_size must be a positive int"):
        cp.Campaign(batch_size=0)
    with pytest.raises(ValueError, match="t_final must be a multiple of dt"):
        cp.Campaign(t_final=0.0105)
    with pytest.raises(ValueError, match="fault_rate must be a finite positive"):
        cp.Campaign(fault_rate=0.0)
    with pytest.raises(TypeError, match="campaign must be a Campaign"):
        cp.run_campaign({"configs": ("paper",)})


@pytest.mark.parametrize("field, value, exc, match", [
    # a string flag was truthy: "off" switched the disturbance on
    ("disturbance", "off", TypeError, "disturbance must be a bool .* found 'off'"),
    ("randomize_faults", "no", TypeError, "randomize_faults must be a bool .* found 'no'"),
    ("disturbance", None, TypeError, "disturbance must be a bool .* found None"),
    # an empty fault list gave a campaign without runs
    ("faults", (), ValueError, "faults must be a non-empty sequence"),
    # an int seeds builds range(n): 10**9 filled the memory before any check
    ("seeds", 10**9, ValueError, "seeds must hold at most 1,000,000 seeds .* found "
                                 "1,000,000,000"),
])
def test_campaign_refuses_bad_fields_up_front(field, value, exc, match):
    with pytest.raises(exc, match=match):
        tiny(**{field: value})


@pytest.mark.parametrize("kw, exc, match", [
    ({"resume": "no"}, TypeError, "resume must be True or False; found 'no'"),
    ({"progress": "off"}, TypeError, "progress must be None, True or False; found 'off'"),
    ({"executor": 4}, TypeError, "executor must be a concurrent.futures.Executor .* "
                                 "found int"),
    ({"results": 5}, TypeError, "results must be a path .* found int"),
])
def test_run_campaign_refuses_bad_arguments(kw, exc, match):
    with pytest.raises(exc, match=match):
        cp.run_campaign(tiny(estimators=("none",), faults=("bias",), seeds=1), **kw)


def test_campaign_results_are_complete_and_ordered(inprocess):
    c, res = inprocess
    assert [(r["config"], r["estimator"], r["fault"], r["seed"]) for r in res] == c.runs()
    assert not res.failures()
    for r in res:
        assert set(cp.RESULT_FIELDS) <= set(r)
        assert r["campaign_key"] == c.key(r["fault"]) and r["n_steps"] == 301
        if r["estimator"] == "none":
            assert math.isnan(r["fault_rmse"]) and r["us_per_step"] == 0.0
        else:
            assert r["fault_rmse"] >= 0 and r["us_per_step"] > 0
    by = {cp.run_key(r)[:4]: r for r in res}
    # the paper's observer on one noisy sensor vs the EKF (NOTES section 1)
    assert by[("paper", "ekf", "bias", 0)]["fault_rmse"] < 0.05
    # compensation beats no compensation with the EKF
    assert (by[("paper", "ekf", "bias", 0)]["tracking_rmse"]
            < by[("paper", "none", "bias", 0)]["tracking_rmse"])


def test_same_seed_same_signals_for_every_estimator():
    c = tiny(faults=("noise_burst",))
    runs = [cp.simulate_run(c, "paper", e, "noise_burst", 1) for e in ("uio", "none")]
    np.testing.assert_array_equal(runs[0]["true_fault"], runs[1]["true_fault"])
    other = cp.simulate_run(c, "paper", "none", "noise_burst", 2)
    assert not np.array_equal(other["true_fault"], runs[1]["true_fault"])
    assert runs[0]["fault"].intervals != other["fault"].intervals  # randomised onset


def test_rerun_is_identical(inprocess):
    c, res = inprocess
    same(res, cp.run_campaign(c, progress=False))


def test_process_pool_gives_identical_numbers(inprocess):
    c, res = inprocess
    with ProcessPoolExecutor(max_workers=2) as ex:
        same(res, cp.run_campaign(c, executor=ex, progress=False))


def test_physical_plant_campaign_identical_on_processes():
    """The dual-sensor configuration (nonlinear MMP plant, certified UIO, EKF)."""
    c = tiny(configs=("dual-sensor",), estimators=("uio", "ekf"), faults=("stuck_at",),
             seeds=2, t_final=0.2)
    res = cp.run_campaign(c, progress=False)
    assert not res.failures()
    with ProcessPoolExecutor(max_workers=2) as ex:
        same(res, cp.run_campaign(c, executor=ex, progress=False))


def test_dask_local_cluster_gives_identical_numbers(inprocess):
    distributed = pytest.importorskip("distributed")
    c, res = inprocess
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        same(res, cp.run_campaign(c, executor=client.get_executor(), progress=False))


def flaky_fault(timepts, seed, magnitude=0.5):
    """A fault generator that fails for seed 1 and is huge for seed 2."""
    if seed == 1:
        raise RuntimeError("deliberate failure of seed 1")
    return bias(timepts, t_on=0.1, magnitude=50.0 if seed == 2 else magnitude)


class FragileUIO:
    """The configuration's UIO, raising when a measurement exceeds 10 (a failing run)."""

    def __init__(self, obs):
        self._obs = obs

    def __getattr__(self, name):
        return getattr(self._obs, name)

    def batch_correct(self, Z, y):
        if np.any(np.abs(y) > 10):
            raise ValueError("measurement out of range")
        return self._obs.batch_correct(Z, y)


def test_failing_runs_are_recorded_not_fatal():
    cp.register_estimator("fragile", lambda cfg, c: FragileUIO(cfg.observer))
    c = tiny(estimators=("fragile", "uio"), faults=(cp.FaultSpec("flaky", flaky_fault),),
             seeds=(0, 1, 2, 3), batch_size=4)
    with ThreadPoolExecutor(2) as ex:
        res = cp.run_campaign(c, executor=ex, progress=False)
    status = {(r["estimator"], r["seed"]): (r["status"], r["error"]) for r in res}
    assert status[("fragile", 1)] == ("failed", "RuntimeError: deliberate failure of seed 1")
    assert status[("uio", 1)][0] == "failed"
    assert status[("fragile", 2)] == ("failed", "ValueError: measurement out of range")
    assert status[("uio", 2)][0] == "ok"  # the plain UIO copes with the huge fault
    for s in (0, 3):  # the batch fell back to single runs; the others are fine
        assert status[("fragile", s)] == ("ok", "")
    assert len(res) == 8 and len(res.failures()) == 3
    summ = {(r["estimator"]): r for r in res.summary()}
    assert summ["fragile"]["failed"] == 2 and summ["fragile"]["fault_rmse"]["n"] == 2


def test_lost_task_is_recorded():
    class Broken(ThreadPoolExecutor):
        def submit(self, fn, *args, **kwargs):
            return super().submit(_raise_lost)

    c = tiny(estimators=("none",), faults=("bias",), seeds=2)
    with Broken(1) as ex:
        res = cp.run_campaign(c, executor=ex, progress=False)
    assert [r["status"] for r in res] == ["failed", "failed"]
    assert "worker lost" in res[0]["error"]


def _raise_lost():
    raise ConnectionError("worker lost")


# --------------------------------------------------------------------------- writers
def test_csv_json_and_dataframe(inprocess, tmp_path):
    c, res = inprocess
    back = cp.read_csv(res.to_csv(tmp_path / "r.csv"))
    same(res, [{**r, "us_per_step": 0.0, "wall_s": 0.0} for r in back])
    res.to_json(tmp_path / "r.json")
    doc = json.loads((tmp_path / "r.json").read_text())
    row = doc["results"][0]
    for key in ("config", "estimator", "fault", "runs", "failed", "missed_detection_rate",
                "us_per_step"):
        assert key in row
    for key in ("fault_rmse", "detection_delay", "false_alarm_rate", "tracking_rmse"):
        assert set(row[key]) >= {"mean", "std"}
    assert len(doc["runs"]) == len(res) and doc["campaign"]["t_final"] == 0.3
    none = [r for r in doc["runs"] if r["estimator"] == "none"][0]
    assert none["fault_rmse"] is None  # NaN -> null
    pd = pytest.importorskip("pandas")
    df = res.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == len(res)


def test_progress_bar_on_request(capsys):
    pytest.importorskip("tqdm")
    cp.run_campaign(tiny(estimators=("none",), faults=("bias",), seeds=1), progress=True)
    assert "campaign" in capsys.readouterr().err


def test_estimator_cost_is_measured():
    cfg = _paper_plant()
    assert 0 < cp.estimator_cost(cfg.observer, steps=100) < 1e4


# --------------------------------------------------------------------------- CLI
def test_cli_benchmark_smoke(tmp_path):
    out, js = tmp_path / "out", tmp_path / "b.json"
    cmd = [sys.executable, "-m", "sftc.cli", "benchmark", "--runs", "2", "--faults",
           "bias,stuck_at", "--estimators", "uio,ekf,none", "--configs", "paper",
           "--t-final", "0.2", "--json", str(js), "--out", str(out)]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "| paper | bias | uio | 2 | 0 |" in proc.stdout
    assert "us/step, one run" in proc.stdout
    doc = json.loads(js.read_text())
    assert {(r["estimator"], r["fault"]) for r in doc["results"]} == {
        (e, f) for e in ("uio", "ekf", "none") for f in ("bias", "stuck_at")}
    for name in ("results.csv", "benchmark.md", "fault_rmse.png", "detection_delay.png",
                 "trajectories.png"):
        assert (out / name).stat().st_size > 0
    bad = subprocess.run(cmd[:4] + ["--estimators", "kalman", "--no-plots", "--out",
                                    str(out)], cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "estimators must be among" in bad.stderr


def test_plots_of_a_plant_only_campaign(tmp_path):
    # `sftc benchmark --estimators none` crashed in the box plots (nothing to compare):
    # only the trajectories are drawn
    from sftc.benchmark import write_plots

    c = tiny(estimators=("none",), faults=("bias",), seeds=1)
    paths = write_plots(cp.run_campaign(c, progress=False), c, str(tmp_path))
    assert [os.path.basename(p) for p in paths] == ["trajectories.png"]
    assert (tmp_path / "trajectories.png").stat().st_size > 0


def test_make_fault_defaults_are_what_the_campaign_randomises():
    t = np.arange(1001) * 1e-3
    c = tiny(t_final=1.0)
    f = cp._draw_fault(c, c.fault_spec("bias"), 0, t)
    on, off = f.intervals[0]
    assert 0.15 <= on <= 0.25 and 0.6 <= off <= 0.75
    assert 0.375 <= abs(f.params["magnitude"]) <= 1.125
    fixed = cp._draw_fault(tiny(t_final=1.0, randomize_faults=False), c.fault_spec("bias"),
                           0, t)
    np.testing.assert_array_equal(fixed.values, make_fault("bias", t).values)


def test_campaign_helpers_refuse_bad_arguments(tmp_path):
    c = tiny(estimators=("none",), faults=("bias",), seeds=1)
    # faulty_sensor(1.5) was sensor 1 (int(1.5)); True was seed 1
    with pytest.raises(ValueError, match="seed must be a non-negative int; found 1.5"):
        cp.faulty_sensor(1.5)
    with pytest.raises(ValueError, match="p must be the number of sensors, an int >= 1"):
        cp.faulty_sensor(0, 0)
    # were a KeyError and an AttributeError
    with pytest.raises(ValueError, match="estimator must be one of .* found 'foo'"):
        cp.simulate_run(c, "paper", "foo", "bias", 0)
    with pytest.raises(TypeError, match="campaign must be a Campaign; found dict"):
        cp.simulate_run({}, "paper", "none", "bias", 0)
    with pytest.raises(TypeError, match="estimator must implement the batch interface .* "
                                        "found str"):
        cp.estimator_cost("ekf")
    # an int path is a file descriptor to open(): write_csv(rows, 5) wrote to fd 5
    with pytest.raises(TypeError, match="path must be a file name .* found int"):
        cp.write_csv([], 5)
    with pytest.raises(TypeError, match="path must be a file name .* found int"):
        cp.write_json([], 5)


def test_fault_injector_refuses_bad_arguments():
    from sftc.faults import bias

    t = np.arange(5.0)
    with pytest.raises(TypeError, match=r"faults\[0\] must be a FaultSignal; found int"):
        cp.SensorFaultInjector([1], [[1.0]])  # was an AttributeError
    inj = cp.SensorFaultInjector([bias(t, 1.0, 1.0)], [[1.0]])
    state = inj.start()
    # a (1, 2) measurement for one sensor was returned faulty on both columns
    with pytest.raises(ValueError, match=r"y must have shape \(1, 1\) \(runs, sensors\); "
                                         r"found \(1, 2\)"):
        inj.step(0, np.array([[1.0, 2.0]]), state)
    with pytest.raises(IndexError, match=r"k must be a step in \[0, 4\]; found 10"):
        inj.step(10, np.array([[1.0]]), state)


def test_run_metrics_refuses_bad_arguments():
    c = tiny(estimators=("uio",), faults=("bias",), seeds=1)
    out = cp.simulate_run(c, "paper", "uio", "bias", 0)
    args = (out["timepts"], out["signals"])
    # run=-1 silently took the last row; run=5 was an IndexError
    with pytest.raises(ValueError, match=r"run must be a row of signals, an int in "
                                         r"\[0, 0\]; found -1"):
        cp.run_metrics(*args, -1, out["fault"], out["true_fault"])
    with pytest.raises(TypeError, match="fault_signal must be a FaultSignal; found "
                                        "NoneType"):
        cp.run_metrics(*args, 0, None, out["true_fault"])
    with pytest.raises(ValueError, match=r"true_fault must have shape \(1, 301\)"):
        cp.run_metrics(*args, 0, out["fault"], np.zeros((1, 5)))
    with pytest.raises(TypeError, match="estimated must be True or False; found 'no'"):
        cp.run_metrics(*args, 0, out["fault"], out["true_fault"], estimated="no")


@pytest.mark.parametrize("config, estimators", [("dual-sensor", ("uio", "ekf", "none")),
                                                 ("triplex", ("uio-bank",))])
def test_tasks_spanning_faults_give_the_numbers_of_one_fault_per_task(config, estimators):
    """A task holds runs of several faults (additive, stuck-at and gain in one batch, the
    hook composed with the additive path): every run's metrics are bitwise those of a
    campaign with one fault per task, whose batches hold one mode each."""
    # seeds 0, 2 fault sensor 2 of triplex, 1, 6 sensor 1: no batch of one run
    kw = dict(configs=(config,), estimators=estimators, faults=("bias", "stuck_at", "gain"),
              seeds=(0, 1, 2, 6), t_final=0.4)
    wide, narrow = cp.Campaign(**kw, batch_size=12), cp.Campaign(**kw, batch_size=4)
    assert [len(t[2]) for t in wide.tasks()] == [12] * len(estimators)
    assert all(len({f for f, _ in t[2]}) == 1 for t in narrow.tasks())
    a = cp.run_campaign(wide, progress=False)
    b = cp.run_campaign(narrow, progress=False)
    assert [r["status"] for r in a] == ["ok"] * len(a)
    for ra, rb in zip(a, b):
        assert (ra["fault"], ra["seed"]) == (rb["fault"], rb["seed"])
        assert (ra["batch_size"], rb["batch_size"]) == ((12, 4) if config != "triplex"
                                                        else (6, 2))
        for k in cp.METRIC_FIELDS + cp.COUNT_FIELDS:
            x, y = ra[k], rb[k]
            assert x == y or (x != x and y != y), (ra["estimator"], ra["fault"], k, x, y)


@pytest.mark.parametrize("faults, seeds, batch, sizes", [
    (7, 20, 100, [70, 70]), (7, 100, 100, [100] * 7), (1, 101, 100, [51, 50]),
    (2, 3, 4, [3, 3]), (3, 5, 1, [1] * 15), (1, 1, 100, [1])])
def test_tasks_are_the_fewest_of_near_equal_size(faults, seeds, batch, sizes):
    names = ("bias", "ramp", "stuck_at", "gain", "intermittent", "noise_burst", "paper")
    c = cp.Campaign(configs=("paper",), estimators=("uio", "none"), faults=names[:faults],
                    seeds=seeds, t_final=0.3, batch_size=batch)
    tasks = c.tasks()
    assert [len(t[2]) for t in tasks] == sizes * 2
    assert [(cfg, e, *r) for cfg, e, runs in tasks for r in runs] == c.runs()
    assert c.task_memory() == max(sizes) * c.n_steps * cp.TASK_BYTES_PER_STEP


def test_mixed_fault_batch_on_the_three_tank_loop():
    """A plant from the literature (the Amira DTS200 three-tank, two PI loops, four
    sensors): bias, stuck-at and gain faults on sensor 0 in one batch (the bias through
    ``fault``, the others through the mixed injector) give each run bitwise the signals
    of a batch of its kind alone, and the faults act (the stuck and gain runs differ from
    the fault-free level)."""
    import sftc
    from sftc.plants.three_tank import three_tank_model
    from sftc.simulate import LinearPlant, simulate_closed_loop

    sys_, _ = three_tank_model()
    Fs = np.eye(4)[:, [0]]
    obs = sftc.design_uio(sys_, Fs=Fs, region=sftc.Disk(0.5, 0.45))
    T = 1500
    t = np.arange(T) * 1.0
    kinds = [bias(t, t_on=500.0, magnitude=1.5e-3), bias(t, t_on=700.0, magnitude=-1e-3),
             stuck_at(t, t_on=600.0), stuck_at(t, t_on=800.0, value=0.01),
             gain(t, t_on=500.0, factor=1.3), gain(t, t_on=900.0, factor=0.8)]
    noise = 1e-3 * np.random.default_rng(5).standard_normal((6, 4, T))
    pi = [dict(Kp=2e-3, Ki=2e-3 / 60.0, Kd=0.0)] * 2
    kw = dict(timepts=t, reference=np.vstack([0.05 * (t >= 100), 0.0 * t]), Fs=Fs,
              threshold=0.002, feedback=[0, 3], control_inputs=[0, 1], backend="numpy")

    def run(rows):
        fs = [kinds[i] for i in rows]
        add = np.stack([f.values if f.mode == "additive" else 0.0 * f.values
                        for f in fs])[:, None, :]
        inj = cp.SensorFaultInjector([f if f.mode != "additive" else
                                      FaultSignal(0.0 * f.values, [], "zero") for f in fs], Fs)
        return simulate_closed_loop(LinearPlant(sys_), obs, pi, fault=add,
                                    sensor_fault=inj, noise=noise[rows], **kw)

    mixed = run(list(range(6)))
    alone = {0: run([0, 1]), 2: run([2, 3]), 4: run([4, 5])}
    for i in range(6):
        ref, j = alone[i - i % 2], i % 2
        for name in ("states", "measured", "shat", "alarm", "control", "fault"):
            np.testing.assert_array_equal(getattr(mixed, name)[i], getattr(ref, name)[j],
                                          err_msg=f"run {i}: {name}")
    np.testing.assert_array_equal(mixed.fault[0, 0], kinds[0].values)
    # the stuck and gain runs' equivalent faults are nonzero after their onsets
    for i, onset in ((2, 600), (3, 800), (4, 500), (5, 900)):
        assert not np.any(mixed.fault[i, 0, :onset]) and np.any(mixed.fault[i, 0, onset:])


def test_benchmark_worker_processes_run_numba_kernels_on_one_thread():
    # --workers N: the workers share the cores; a parallel kernel in each (the MMP
    # stepper's, ukf-nl's sigma points) would oversubscribe them
    numba = pytest.importorskip("numba")
    from sftc.benchmark import _executor
    from sftc.cli import build_parser

    if numba.get_num_threads() < 2:
        pytest.skip("numba has one thread here: nothing to take away")
    ex, close = _executor(build_parser().parse_args(["benchmark", "--workers", "2"]))
    try:
        assert [ex.submit(numba.get_num_threads).result() for _ in range(2)] == [1, 1]
    finally:
        close()
    assert numba.get_num_threads() >= 2  # this process keeps its threads
