"""Durable campaigns: streamed results, resume, campaign files, failures, time-outs, Dask."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import warnings

import pytest

pytest.importorskip("filterpy")

from sftc import campaign as cp  # noqa: E402
from sftc import results as rs  # noqa: E402
from sftc.campaign import CampaignFileError, campaign_from_dict, load_campaign  # noqa
from sftc.faults import bias  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def tiny(**kw):
    base = dict(configs=("paper",), estimators=("uio", "none"), faults=("bias", "stuck_at"),
                seeds=4, t_final=0.3, measurement_noise=0.001, batch_size=2)
    base.update(kw)
    return cp.Campaign(**base)


from conftest import assert_same_results as same, result_numbers as numbers  # noqa: E402


def lines(path):
    with open(path, "rb") as fh:
        return fh.read().split(b"\n")


def drop_timing(doc):
    """A benchmark JSON document without what depends on the machine."""
    for r in doc["results"]:
        r.pop("us_per_step")
    for r in doc["runs"]:
        for k in cp.TIMING_FIELDS:
            r.pop(k)
    return {k: doc[k] for k in ("campaign", "results", "runs")}


def table(md):
    """Rows of a Markdown results table without the (timing) us/step column."""
    return [line.rsplit("|", 2)[0] for line in md.splitlines()
            if line.startswith("| paper") and line.count("|") == 14]


@pytest.fixture(scope="module")
def reference():
    c = tiny()
    return c, cp.run_campaign(c, progress=False)


# --------------------------------------------------------------------------- streaming
def test_results_file_format_and_round_trip(reference, tmp_path):
    c, ref = reference
    path = tmp_path / "r.jsonl"
    res = cp.run_campaign(c, progress=False, results=path)
    same(res, ref)
    raw = lines(path)
    assert raw[-1] == b"" and len(raw) == 1 + len(ref) + 1  # header, runs, final newline
    head = json.loads(raw[0])
    assert (head["format"], head["version"]) == ("sftc-campaign-results", 1)
    assert head["campaign"] == rs.campaign_description(c)
    assert head["campaign"]["t_final"] == 0.3 and head["campaign"]["seeds"] == [0, 1, 2, 3]
    json.loads(raw[1], parse_constant=lambda x: pytest.fail(f"non-strict JSON {x}"))
    header, runs = rs.read_results(path)
    assert header == head
    order = {cp.run_key(r): r for r in runs}
    same([order[cp.run_key(r)] for r in ref], ref)  # NaN, bools, ints restored exactly
    with pytest.raises(FileExistsError, match="exists; resume it"):
        cp.run_campaign(c, progress=False, results=path)


def test_truncated_last_line_is_ignored_and_resumed(reference, tmp_path):
    c, ref = reference
    path = tmp_path / "r.jsonl"
    cp.run_campaign(c, progress=False, results=path)
    raw = lines(path)
    # keep the header, the first task (2 runs) and the first run of the second task, and
    # half of the next line: a torn write
    cut = b"\n".join(raw[:4]) + b"\n" + raw[4][: len(raw[4]) // 2]
    path.write_bytes(cut)
    with pytest.warns(rs.ResultsFileWarning, match="line 5 ignored: truncated last line"):
        header, runs = rs.read_results(path)
    assert len(runs) == 3
    with pytest.warns(rs.ResultsFileWarning, match="truncated"):
        res = cp.run_campaign(c, progress=False, results=path, resume=True)
    same(res, ref)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, runs = rs.read_results(path)  # the torn line was cut off before appending
    assert sorted(map(cp.run_key, runs)) == sorted(map(cp.run_key, ref))
    # the half-recorded task was re-run whole: same batch, same numbers
    by = {cp.run_key(r): r for r in runs}
    assert [by[cp.run_key(r)]["batch_size"] for r in ref] == [r["batch_size"] for r in ref]


def test_duplicates_count_once_and_corrupt_lines_are_skipped(reference, tmp_path):
    c, ref = reference
    path = tmp_path / "r.jsonl"
    cp.run_campaign(c, progress=False, results=path)
    raw = lines(path)
    path.write_bytes(b"\n".join(raw[:3] + [raw[1], b"{not json"] + raw[3:]))
    with pytest.warns(rs.ResultsFileWarning, match="line 5 ignored: not valid JSON"):
        _, runs = rs.read_results(path)
    assert len(runs) == len(ref)
    (tmp_path / "x.jsonl").write_text('{"format": "other"}\n')
    with pytest.raises(rs.ResultsFileError, match="not an sftc results file"):
        rs.read_results(tmp_path / "x.jsonl")


def test_resume_refuses_other_parameters(reference, tmp_path):
    c, _ = reference
    path = tmp_path / "r.jsonl"
    cp.run_campaign(tiny(seeds=2), progress=False, results=path)
    with pytest.raises(rs.ResultsMismatchError,
                       match=r"t_final: file 0.3, campaign 0.4; threshold: file 0.05, "
                             r"campaign 0.1"):
        cp.run_campaign(tiny(seeds=2, t_final=0.4, threshold=0.1), progress=False,
                        results=path, resume=True)
    with pytest.raises(rs.ResultsMismatchError, match="seeds: file 2 seeds"):
        cp.run_campaign(c, progress=False, results=path, resume=True)
    with pytest.raises(rs.ResultsMismatchError, match="fault 'bias': file"):
        cp.run_campaign(tiny(seeds=2, faults=(cp.FaultSpec("bias", "bias", {"magnitude": 1.0}),
                                              "stuck_at")),
                        progress=False, results=path, resume=True)
    with pytest.raises(ValueError, match="resume=True needs a results file"):
        cp.run_campaign(c, progress=False, resume=True)


def bench(*args, timeout=120):
    cmd = [sys.executable, "-m", "sftc.cli", "benchmark", *map(str, args)]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


KILL_CAMPAIGN = ["--configs", "paper", "--estimators", "uio,none", "--faults",
                 "bias,stuck_at", "--runs", "40", "--batch-size", "2", "--t-final", "0.5",
                 "--noise", "0.001"]


def test_killed_campaign_resumes_to_the_uninterrupted_result(tmp_path):
    res_file = tmp_path / "runs.jsonl"
    cmd = [sys.executable, "-m", "sftc.cli", "benchmark", *KILL_CAMPAIGN, "--results",
           str(res_file), "--no-plots", "--out", str(tmp_path / "o1")]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if res_file.exists() and len(lines(res_file)) >= 12:  # header + >= 10 runs
                break
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    total = 2 * 2 * 40
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rs.ResultsFileWarning)
        _, before = rs.read_results(res_file)
    assert 10 <= len(before) < total, "the campaign was not killed part-way"
    js = tmp_path / "resumed.json"
    done = bench(*KILL_CAMPAIGN, "--results", res_file, "--resume", "--json", js,
                 "--no-plots", "--out", tmp_path / "o2")
    assert done.returncode == 0, done.stderr
    _, after = rs.read_results(res_file)
    assert len(after) == total and len(lines(res_file)) == total + 2  # no duplicates
    # the same campaign, uninterrupted
    js2 = tmp_path / "straight.json"
    straight = bench(*KILL_CAMPAIGN, "--json", js2, "--no-plots", "--out", tmp_path / "o3")
    assert straight.returncode == 0, straight.stderr
    assert drop_timing(json.loads(js.read_text())) == drop_timing(json.loads(js2.read_text()))
    md = [table((tmp_path / d / "benchmark.md").read_text()) for d in ("o2", "o3")]
    assert md[0] == md[1] and len(md[0]) == 4


def test_cli_refuses_unusable_results_files(tmp_path):
    path = tmp_path / "r.jsonl"
    cp.run_campaign(tiny(seeds=2, t_final=0.5, measurement_noise=0.002), progress=False,
                    results=path)
    base = ["--configs", "paper", "--estimators", "uio,none", "--faults", "bias,stuck_at",
            "--runs", "2", "--t-final", "0.5", "--batch-size", "2", "--no-plots", "--out",
            tmp_path / "o"]
    again = bench(*base, "--results", path)
    assert again.returncode == 2 and "exists; resume it (--resume)" in again.stderr
    other = bench(*base[:8], "--runs", "3", *base[10:], "--results", path, "--resume")
    assert other.returncode == 2 and "seeds: file 2 seeds [0, 1], campaign 3 seeds" \
        in other.stderr
    nofile = bench(*base, "--resume")
    assert nofile.returncode == 2 and "--resume needs --results FILE" in nofile.stderr


# --------------------------------------------------------------------------- campaign files
def test_example_campaign_file_loads():
    c = load_campaign(os.path.join(ROOT, "examples", "campaign.toml"))
    assert c.configs == ("paper",) and c.seeds == tuple(range(10))
    assert [f.name for f in c.faults] == ["bias", "big-bias", "stuck_at", "slow-drift"]
    assert c.fault_spec("big-bias") == cp.FaultSpec("big-bias", "bias", {"magnitude": 2.0})
    assert c.t_final == 0.5 and c.batch_size == 5


@pytest.mark.parametrize("text, match", [
    ('seed = 3', r"unknown key 'seed'; allowed keys: configs, estimators, faults, "
     r"seeds"),
    ('configs = ["papr"]', r"configs\[0\]: must be one of 'paper', 'paper-mismatch', "
     r"'dual-sensor'(, '[a-z-]+')*; found 'papr'"),
    ('estimators = ["uio", "kf"]', r"estimators\[1\]: must be one of 'uio', 'ekf', 'ukf'"),
    ('t_final = "1"', r"t_final: must be a number; found a string '1'"),
    ('disturbance = 1', r"disturbance: must be true or false; found an integer 1"),
    ('batch_size = 2.5', r"batch_size: must be an integer; found a float"),
    ('seeds = 0', r"seeds: must be a positive number of seeds"),
    ('seeds = [0, -1]', r"seeds\[1\]: must be a non-negative integer; found -1"),
    ('seeds = [1, 1]', r"seeds must be unique"),
    ('t_final = 0.0105', r"t_final must be a multiple of dt"),
    ('gap = "linear"', r"gap must be one of 'zero', 'hold', 'interp'"),
    ('faults = ["drift"]', r"faults\[0\].kind: must be one of 'paper', 'bias'.*'drift'"),
    ('faults = [3]', r"faults\[0\]: must be a fault kind"),
    ('faults = []', r"faults: must hold at least one fault"),
    ('faults = ["bias", "bias"]', r"fault names must be unique"),
    ('[[faults]]\nname = "b"', r"faults\[0\].kind: missing; one of 'paper'"),
    ('[[faults]]\nkind = "bias"\nsize = 1', r"faults\[0\]: unknown key 'size'; allowed "
     r"keys: 'name', 'kind', 'params'"),
    ('[[faults]]\nkind = "bias"\nparams = { magnitud = 1.0 }',
     r"faults\[0\].params.magnitud: unknown parameter of the 'bias' fault; allowed: "
     r"t_on, magnitude, t_off"),
    ('[[faults]]\nkind = "bias"\nparams = { magnitude = [1] }',
     r"faults\[0\].params.magnitude: must be a finite number"),
    ('configs = [paper]', r"not valid TOML: .*line 1"),
])
def test_campaign_file_mistakes_name_the_field(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text + "\n")
    with pytest.raises(CampaignFileError, match=match) as info:
        load_campaign(path)
    assert str(info.value).startswith(str(path))


def test_cli_campaign_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('configs = ["paper"]\nestimators = ["uio", "none"]\nseeds = 2\n'
                    't_final = 0.3\nbatch_size = 2\nfaults = ["bias", {name = "big", '
                    'kind = "bias", params = {magnitude = 2.0}}]\n')
    js = tmp_path / "b.json"
    ok = bench("--campaign", path, "--json", js, "--no-plots", "--out", tmp_path / "o")
    assert ok.returncode == 0, ok.stderr
    assert "| paper | big | uio | 2 | 0 |" in ok.stdout
    assert json.loads(js.read_text())["campaign"]["faults"][1] == {
        "name": "big", "kind": "bias", "params": {"magnitude": 2.0}}
    both = bench("--campaign", path, "--runs", "3", "--no-plots", "--out", tmp_path / "o")
    assert both.returncode == 2 and "cannot be combined with --runs" in both.stderr
    path.write_text("threshold = -1\n")
    bad = bench("--campaign", path, "--no-plots", "--out", tmp_path / "o")
    assert bad.returncode == 2 and "threshold must be a finite non-negative" in bad.stderr


def test_campaign_from_dict_is_the_dataclass():
    doc = {"configs": ["paper"], "estimators": ["uio"], "seeds": [3, 5], "t_final": 0.3,
           "faults": ["bias", {"kind": "ramp", "params": {"slope": 0.5}}]}
    assert campaign_from_dict(doc) == cp.Campaign(
        configs=("paper",), estimators=("uio",), seeds=(3, 5), t_final=0.3,
        faults=("bias", cp.FaultSpec("ramp", "ramp", {"slope": 0.5})))


# --------------------------------------------------------------------------- failures
class Exploding:
    """The configuration's UIO raising after a few steps (internal to the tests)."""

    def __init__(self, obs):
        self._obs, self._n = obs, 0

    def __getattr__(self, name):
        return getattr(self._obs, name)

    def batch_correct(self, Z, y):
        self._n += 1
        if self._n > 5:
            raise RuntimeError("estimator exploded")
        return self._obs.batch_correct(Z, y)


class VirtualClock:
    """The campaign's clock, advanced only by :class:`Sleepy` (internal to the tests).

    Time budgets are then tested in virtual time: the outcome does not depend on how
    fast or how loaded the machine is.
    """

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        return self.now

    def __getattr__(self, name):
        return getattr(time, name)


@pytest.fixture
def clock(monkeypatch):
    import sftc.campaign._evaluate as ev
    import sftc.campaign._guard as gd

    c = VirtualClock()
    monkeypatch.setattr(ev, "time", c)
    monkeypatch.setattr(gd, "time", c)
    Sleepy.clock = c
    return c


class Sleepy(Exploding):
    """Takes 3 ms of the (virtual) campaign clock per step; the other estimators none."""

    clock = None

    def batch_correct(self, Z, y):
        self.clock.now += 0.003
        return self._obs.batch_correct(Z, y)


def test_failed_and_timed_out_runs_are_recorded_and_not_rerun(tmp_path, clock):
    cp.register_estimator("exploding", lambda cfg, c: Exploding(cfg.observer))
    cp.register_estimator("sleepy", lambda cfg, c: Sleepy(cfg.observer))
    c = tiny(estimators=("exploding", "sleepy", "uio"), faults=("bias",), seeds=2,
             batch_size=1)
    path = tmp_path / "r.jsonl"
    res = cp.run_campaign(c, progress=False, results=path, run_timeout=0.05)
    st = {(r["estimator"], r["seed"]): (r["status"], r["error"]) for r in res}
    for s in (0, 1):
        assert st[("exploding", s)] == ("failed", "RuntimeError: estimator exploded")
        assert st[("sleepy", s)][0] == "timeout"
        # 3 ms a correction against 0.05 s: 17 corrections (steps 0-16) spend it, and
        # the plant's step 16 finds it spent
        assert st[("sleepy", s)][1].startswith("RunTimeout: time budget exceeded at step 16 ")
        assert "0.05 s per run x 1 runs" in st[("sleepy", s)][1]
        assert st[("uio", s)] == ("ok", "")
    _, runs = rs.read_results(path)
    assert {(r["estimator"], r["seed"], r["status"]) for r in runs} == {
        (e, s, st[(e, s)][0]) for e, s in st}
    summ = {r["estimator"]: r for r in res.summary()}
    assert summ["sleepy"]["failed"] == 2 and summ["uio"]["failed"] == 0
    # resume runs nothing: failures and time-outs are outcomes, recorded once
    before = path.read_bytes()
    again = cp.run_campaign(c, progress=False, results=path, resume=True, run_timeout=0.05)
    assert path.read_bytes() == before
    same(again, res)
    with pytest.raises(ValueError, match="run_timeout must be a finite positive"):
        cp.run_campaign(c, progress=False, run_timeout=0)


def test_budget_scales_with_the_batch(clock):
    cp.register_estimator("sleepy", lambda cfg, c: Sleepy(cfg.observer))
    c = tiny(estimators=("sleepy",), faults=("bias",), seeds=2, batch_size=2)
    # 301 steps x 3 ms = 0.9 s per batch: within 2 x 0.5 s, beyond 2 x 0.1 s
    assert [r["status"] for r in cp.run_campaign(c, progress=False, run_timeout=0.5)] \
        == ["ok", "ok"]
    out = cp.run_campaign(c, progress=False, run_timeout=0.1)
    assert [r["status"] for r in out] == ["timeout", "timeout"]
    assert "0.1 s per run x 2 runs" in out[0]["error"]


def test_lost_tasks_are_not_written_so_resume_retries_them(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    class LosesFirst(ThreadPoolExecutor):
        n = 0

        def submit(self, fn, *args, **kwargs):
            LosesFirst.n += 1
            if LosesFirst.n == 1:
                return super().submit(_raise_lost)
            return super().submit(fn, *args, **kwargs)

    c = tiny(estimators=("none",), faults=("bias",), seeds=4, batch_size=2)
    path = tmp_path / "r.jsonl"
    with LosesFirst(1) as ex:
        res = cp.run_campaign(c, executor=ex, progress=False, results=path)
    assert [r["status"] for r in res] == ["failed", "failed", "ok", "ok"]
    assert len(rs.read_results(path)[1]) == 2
    again = cp.run_campaign(c, progress=False, results=path, resume=True)
    assert [r["status"] for r in again] == ["ok"] * 4
    same(again, cp.run_campaign(c, progress=False))


def _raise_lost():
    raise ConnectionError("worker lost")


# --------------------------------------------------------------------------- Dask
def slow_bias(timepts, seed, magnitude=0.5):
    """A bias fault whose generation takes 0.25 s (keeps the tasks in flight)."""
    time.sleep(0.25)
    return bias(timepts, t_on=0.1, magnitude=magnitude)


def test_dask_worker_restarted_mid_campaign(tmp_path):
    distributed = pytest.importorskip("distributed")
    cloudpickle = pytest.importorskip("cloudpickle")
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers lack tests/
    c = tiny(estimators=("uio", "none"), faults=(cp.FaultSpec("slow", slow_bias),), seeds=12,
             batch_size=1)
    path = tmp_path / "r.jsonl"
    out = {}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        def run():
            out["res"] = cp.run_campaign(c, executor=client.get_executor(), progress=False,
                                         results=path)

        th = threading.Thread(target=run)
        th.start()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (path.exists() and len(lines(path)) >= 5):
            time.sleep(0.01)
        worker = sorted(client.scheduler_info()["workers"])[0]
        client.restart_workers([worker])
        th.join(120)
    assert not th.is_alive()
    res = out["res"]
    assert len(res) == len(c.runs()) and [r["status"] for r in res] == ["ok"] * len(res)
    _, runs = rs.read_results(path)
    assert sorted(map(cp.run_key, runs)) == sorted(map(cp.run_key, res))
    assert len(lines(path)) == len(res) + 2  # exactly one line per run
