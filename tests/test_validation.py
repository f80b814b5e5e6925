"""Campaign validation before the first run (Campaign, TOML files, CLI) and exit status."""

import json
import math
import os

import pytest

from sftc import campaign as cp
from sftc.campaign import CampaignFileError, campaign_from_dict, load_campaign
from sftc.cli import main

BASE = dict(configs=("paper",), estimators=("uio",), faults=("bias",), seeds=2,
            t_final=0.3)


def campaign(**kw):
    return cp.Campaign(**{**BASE, **kw})


# --------------------------------------------------------------------------- Campaign
@pytest.mark.parametrize("kw, exc, match", [
    # samples per run and memory per task, against stated limits, naming t_final / dt
    (dict(t_final=1e9), ValueError,
     r"^t_final / dt = 1e\+09 s / 0\.001 s gives 1,000,000,000,001 samples per run, "
     r"above the limit of 10,000,000 \(sftc\.campaign\.MAX_STEPS\); shorten t_final$"),
    (dict(seeds=100, batch_size=100, t_final=200.0), ValueError,
     r"^a task of 100 runs x 200,001 samples \(t_final / dt = 200 s / 0\.001 s\) needs about "
     r"9\.54 GiB at 512 bytes per run and sample, above the limit of 4 GiB "
     r"\(sftc\.campaign\.MAX_TASK_MEMORY\); lower batch_size or t_final$"),
    # dt against the configurations and the scenario
    (dict(dt=2e-3, t_final=0.4), ValueError,
     r"^dt must be 0\.001 s, the sampling time of the case-study configurations .*; "
     r"found dt=0\.002$"),
    (dict(dt=0.4, t_final=0.4), ValueError, r"^dt must be 0\.001 s, .*found dt=0\.4$"),
    (dict(t_final=0.3005), ValueError,
     r"^t_final must be a multiple of dt=0\.001; found t_final=0\.3005"),
    # substeps
    (dict(substeps=0), ValueError,
     r"^substeps must be None \(the plant's default\) or an int >= 1; found 0$"),
    (dict(substeps=2.5), ValueError, r"^substeps must be .*; found 2\.5$"),
    (dict(substeps=True), ValueError, r"^substeps must be .*; found True$"),
    (dict(filter_substeps=0), ValueError,
     r"^filter_substeps must be None \(the plant's substeps\) or an int >= 1; found 0$"),
    (dict(filter_substeps=1.5), ValueError, r"^filter_substeps must be .*; found 1\.5$"),
    # every numeric field finite and in range
    (dict(t_final=math.inf), ValueError, r"^t_final must be finite; found inf$"),
    (dict(t_final=math.nan), ValueError, r"^t_final must be finite; found nan$"),
    (dict(t_final=0.0), ValueError, r"^t_final must be positive; found 0\.0$"),
    (dict(dt=-1e-3), ValueError, r"^dt must be positive; found -0\.001$"),
    (dict(threshold=math.nan), ValueError,
     r"^threshold must be a finite non-negative number; found nan$"),
    (dict(grace=-1.0), ValueError, r"^grace must be a finite non-negative number; found -1"),
    (dict(fault_rate=0.0), ValueError, r"^fault_rate must be a finite positive number"),
    (dict(disturbance_amplitude=math.inf), ValueError,
     r"^disturbance_amplitude must be finite; found inf$"),
    (dict(measurement_noise=-0.1), ValueError,
     r"^measurement_noise must be non-negative; found -0\.1$"),
    (dict(batch_size=0), ValueError, r"^batch_size must be a positive int; found 0$"),
    (dict(seeds=(0, -1)), ValueError, r"^seeds must be non-negative ints; found -1$"),
    (dict(gap="x"), ValueError, r"^gap must be one of 'zero', 'hold', 'interp'; found 'x'$"),
    # the fault windows (and parameters) against the grid, before any run
    (dict(faults=(cp.FaultSpec("b", "bias", {"t_on": 0.1002, "t_off": 0.1008}),)), ValueError,
     r"^faults\[0\] \('b', kind 'bias'\) on the campaign's grid \(t_final = 0\.3 s, "
     r"dt = 0\.001 s\): the interval \[t_on, t_off\) = \[0\.1002, 0\.1008\) contains no "
     r"sample of timepts$"),
    (dict(faults=(cp.FaultSpec("b", "bias", {"t_on": 5.0, "t_off": 6.0}),)), ValueError,
     r"^faults\[0\] .*: t_on must not be after the last sample 0\.3"),
    (dict(t_final=0.002), ValueError,
     r"^faults\[0\] \('bias', kind 'bias'\) .*: the randomised fault windows are as short "
     r"as 0\.35 t_final = 0\.0007 s, less than dt; lengthen t_final or set t_on and t_off"),
    (dict(faults=("intermittent",), t_final=0.02), ValueError,
     r"^faults\[0\] \('intermittent', kind 'intermittent'\) .*: the pulse width "
     r"duty\*period = .* must be at least the sample step"),
    (dict(faults=(cp.FaultSpec("b", "bias", {"magnitud": 1.0}),)), TypeError,
     r"^faults\[0\] .*: make_fault\('bias'\) got unexpected parameter\(s\): magnitud; "
     r"allowed: t_on, magnitude, t_off$"),
    (dict(faults=(cp.FaultSpec("b", "bias", {"magnitude": math.inf}),)), ValueError,
     r"^faults\[0\] .*: magnitude must be finite; found inf$"),
    (dict(faults=(cp.FaultSpec("g", "gain", {"factor": 1.0}),)), ValueError,
     r"^faults\[0\] .*: factor must differ from 1"),
])
def test_campaign_refuses_bad_parameters_up_front(kw, exc, match):
    with pytest.raises(exc, match=match):
        campaign(**kw)


def test_limits_are_boundaries_not_guesses():
    assert cp.MAX_STEPS == 10_000_000 and cp.MAX_TASK_MEMORY == 4 * 2**30
    # the default campaign: 7 faults x 100 seeds in 4 tasks of 175 runs (batch_size 200)
    # x 4001 samples x 512 B = 342 MiB per task
    default = cp.Campaign()
    assert default.n_steps == 4001 and [len(t[2]) for t in default.tasks()[:4]] == [175] * 4
    assert default.task_memory() == 175 * 4001 * cp.TASK_BYTES_PER_STEP
    # one run of 8 388 608 samples needs exactly 4 GiB: accepted; one sample more is not
    ok = campaign(seeds=1, t_final=8388.607, randomize_faults=False,
                  faults=(cp.FaultSpec("b", "bias", {"t_on": 1.0, "magnitude": 0.5}),))
    assert ok.task_memory() == cp.MAX_TASK_MEMORY
    with pytest.raises(ValueError, match="needs about 4 GiB"):
        campaign(seeds=1, t_final=8388.608, randomize_faults=False,
                 faults=(cp.FaultSpec("b", "bias", {"t_on": 1.0, "magnitude": 0.5}),))
    # the task is the batch, not the campaign: more seeds in smaller tasks pass
    campaign(seeds=400, batch_size=50, t_final=100.0)
    # accepted edge values
    for kw in (dict(substeps=None), dict(substeps=1), dict(filter_substeps=None),
               dict(filter_substeps=4), dict(threshold=0.0, grace=0.0),
               dict(t_final=0.003, faults=("paper",))):
        campaign(**kw)


def test_randomised_windows_are_drawn_for_every_seed_when_the_first_passes():
    """The up-front rule covers the other seeds: at the shortest t_final it accepts, the
    fault of every seed can be drawn."""
    c = campaign(t_final=0.003, seeds=200)
    t = c.scenario(0).timepts
    for s in c.seeds:
        assert cp._draw_fault(c, c.fault_spec("bias"), s, t).values.shape == t.shape


# --------------------------------------------------------------------------- TOML files
@pytest.mark.parametrize("doc, match", [
    ({"t_final": 1e9}, r"^campaign: t_final / dt = 1e\+09 s / 0\.001 s gives .*\(sftc\.campaign\.MAX_STEPS\)"),
    ({"seeds": 100, "t_final": 200.0}, r"^campaign: a task of 100 runs x 200,001 samples"),
    ({"dt": 0.002, "t_final": 0.4}, r"^campaign: dt must be 0\.001 s"),
    ({"substeps": 0}, r"^campaign: substeps must be None \(the plant's default\) or an int"),
    ({"filter_substeps": 0}, r"^campaign: filter_substeps must be None \(the plant's "),
    ({"t_final": math.inf}, r"^campaign: t_final must be finite; found inf$"),
    ({"threshold": math.nan}, r"^campaign: threshold must be a finite non-negative"),
    ({"faults": [{"kind": "bias", "params": {"t_on": 5.0, "t_off": 6.0}}]},
     r"^campaign: faults\[0\] \('bias', kind 'bias'\) on the campaign's grid .*t_on must "
     r"not be after the last sample"),
])
def test_campaign_file_refuses_bad_parameters(doc, match):
    with pytest.raises(CampaignFileError, match=match):
        campaign_from_dict({"configs": ["paper"], "estimators": ["uio"], "faults": ["bias"],
                            "seeds": 2, "t_final": 0.3, **doc})


def test_campaign_file_with_non_finite_toml_float(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('configs = ["paper"]\nfaults = ["bias"]\nseeds = 1\nt_final = inf\n')
    with pytest.raises(CampaignFileError, match=r"c\.toml: t_final must be finite; found inf$"):
        load_campaign(path)


# --------------------------------------------------------------------------- CLI
SMALL = ["benchmark", "--configs", "paper", "--runs", "1", "--faults", "bias",
         "--t-final", "0.3", "--no-plots"]


def one_line_error(capsys, code, args, match):
    assert main(args) == code
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("sftc benchmark: "), err
    assert match in err, err
    return err


def test_cli_refuses_a_bad_campaign_before_any_work(tmp_path, capsys):
    out = tmp_path / "out"
    one_line_error(capsys, 2, SMALL + ["--t-final", "1e9", "--out", str(out)],
                   "gives 1,000,000,000,001 samples per run, above the limit of 10,000,000 "
                   "(sftc.campaign.MAX_STEPS)")
    one_line_error(capsys, 2, SMALL + ["--runs", "100", "--t-final", "200", "--out", str(out)],
                   "needs about 9.54 GiB")
    one_line_error(capsys, 2, SMALL + ["--workers", "0", "--out", str(out)],
                   "--workers must be a positive int; found 0")
    one_line_error(capsys, 2, SMALL + ["--run-timeout", "inf", "--out", str(out)],
                   "--run-timeout must be a finite positive number of seconds; found inf")
    toml = tmp_path / "c.toml"
    toml.write_text('configs = ["paper"]\nfaults = ["bias"]\nseeds = 1\nsubsteps = 0\n')
    one_line_error(capsys, 2, ["benchmark", "--campaign", str(toml), "--out", str(out)],
                   "c.toml: substeps must be None (the plant's default) or an int >= 1")
    assert not out.exists()  # nothing was written


def test_cli_refuses_unwritable_outputs_before_any_work(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    out = tmp_path / "out"
    one_line_error(capsys, 2, SMALL + ["--out", str(blocker / "sub")],
                   f"--out {blocker / 'sub'}: cannot write there")
    one_line_error(capsys, 2, SMALL + ["--out", str(blocker)],
                   f"--out {blocker}: exists and is not a directory")
    one_line_error(capsys, 2, SMALL + ["--out", str(out), "--json",
                                       str(tmp_path / "missing" / "x.json")],
                   "--json " + str(tmp_path / "missing" / "x.json")
                   + f": the directory {tmp_path / 'missing'} does not exist")
    one_line_error(capsys, 2, SMALL + ["--out", str(out), "--json", str(tmp_path)],
                   f"--json {tmp_path}: is a directory, not a file")
    one_line_error(capsys, 2, SMALL + ["--out", str(out), "--results",
                                       str(blocker / "r.jsonl")],
                   f"--results {blocker / 'r.jsonl'}: the directory {blocker} does not exist")
    assert blocker.read_text() == "x" and sorted(os.listdir(tmp_path)) == ["file", "out"]
    assert os.listdir(out) == []  # --out was created (writable), nothing else was written


def test_reproduce_refuses_unwritable_outputs_before_any_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(SystemExit, match=r"^sftc reproduce: --out .*: cannot write there"):
        main(["reproduce", "--quick", "--configs", "paper", "--out", str(blocker / "d")])
    with pytest.raises(SystemExit, match=r"^sftc reproduce: --json .*: the directory .* does "
                                         r"not exist$"):
        main(["reproduce", "--quick", "--configs", "paper", "--out", str(tmp_path / "o"),
              "--json", str(blocker / "r.json")])


def test_design_example_refuses_an_unwritable_json(tmp_path, capsys):
    assert main(["design-example", "--json", str(tmp_path / "no" / "c.json")]) == 2
    assert "sftc design-example: --json" in capsys.readouterr().err


class Exploding:
    def __init__(self, obs):
        self._obs = obs

    def __getattr__(self, name):
        return getattr(self._obs, name)

    def batch_correct(self, Z, y):
        raise RuntimeError("estimator exploded")


def test_benchmark_exits_nonzero_after_writing_everything(tmp_path, capsys):
    cp.register_estimator("exploding-cli", lambda cfg, c: Exploding(cfg.observer))
    out = tmp_path / "out"
    args = SMALL + ["--estimators", "uio,exploding-cli", "--out", str(out),
                    "--json", str(tmp_path / "r.json"), "--results", str(tmp_path / "r.jsonl")]
    assert main(args) == 1
    cap = capsys.readouterr()
    assert cap.err.strip().splitlines()[-1].startswith(
        f"sftc benchmark: 1 of 2 runs did not complete (1 failed, 0 timed out); the "
        f"results are written in {out}")
    assert "# sftc benchmark: 2 runs (1 failed)" in cap.out
    assert "| paper | exploding-cli | failed: RuntimeError: estimator exploded | - |" in cap.out
    assert sorted(os.listdir(out)) == ["benchmark.md", "results.csv"]
    doc = json.loads((tmp_path / "r.json").read_text())
    assert sorted(r["status"] for r in doc["runs"]) == ["failed", "ok"]
    assert len((tmp_path / "r.jsonl").read_text().splitlines()) == 3  # header + 2 runs
    # timed-out runs count as well; a campaign whose runs all complete exits 0
    assert main(SMALL + ["--estimators", "uio", "--out", str(tmp_path / "t"),
                         "--run-timeout", "1e-9"]) == 1
    assert "(0 failed, 1 timed out)" in capsys.readouterr().err
    assert main(SMALL + ["--out", str(tmp_path / "ok")]) == 0
    assert capsys.readouterr().err == ""
