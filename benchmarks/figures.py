"""The README's figures, generated from the results files of ``benchmarks/results/``.

The README has blocks between the markers ``<!-- figures:NAME ... -->`` and
``<!-- /figures:NAME -->``; each block is the text :data:`BLOCKS` ``[NAME]`` renders from
the results files (and from ``docs/results/*.json`` for the campaigns), so that every
number in it is the measured one at the precision printed. ``python
benchmarks/figures.py`` rewrites the blocks of README.md after a benchmark has run;
``--check`` only compares and exits with 1 (printing a diff) when a block differs -- the
test ``tests/test_figures.py`` does the same, so a number edited by hand, or a results
file changed without regenerating the README, fails the tests. To change the prose of a
block, edit its template here and regenerate.

Which file backs which block:

- ``setup``, ``casestudy``: ``first_run.json`` (``benchmarks/first_run.py``: install,
  first and second run of ``sftc reproduce`` in a fresh venv) and ``reproduce.json``
  (that first run's ``--json`` output: the case study and the certificates);
- ``campaign``, ``campaign-cost``: ``campaign.json`` (``benchmarks/campaign.py``: runs,
  failures, date) with the metrics of ``docs/results/benchmark_default.json`` that it
  wrote, and ``triplex_campaign.json`` with ``docs/results/triplex_campaign.json``
  (``benchmarks/triplex_campaign.py``);
- ``performance``: ``speed.json`` (every run of ``benchmarks/speed.py``: ranges are
  min-max over its runs), ``design.json`` (``benchmarks/design.py``), ``campaign_cost.json``,
  ``backends.json``, ``design_random.json`` (``benchmarks/design.py --random 300``) and
  ``estimator_ratios.json`` (every repeat of ``benchmarks/estimator_ratios.py``).

A few numbers in the templates are not measurements but properties of the models or of
the paper, which no benchmark run changes: the dual-sensor position mode at 1 - 2e-7, the
e_smax of 0.93-1.65 mm that the paper's percentages imply against the 1.75-2.09 mm of
(58), the flexible-joint arm's zeta of 3.3e-3 at 1 ms, the paper observer's gain of
about 625 on the first sample's noise; they stay in the templates.

The comparison of the UIO bank and the bank of Kalman filters (``isolation-comparison``:
``isolation_comparison.json``, ``benchmarks/isolation_comparison.py``) is a block of the
docs page ``docs/results/isolation_comparison.md`` (:data:`PAGES`), which
docs/benchmarks.rst includes.

Usage: python benchmarks/figures.py [--check] [--readme FILE]
"""

import argparse
import difflib
import json
import math
import re
import sys
import textwrap
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
README = ROOT / "README.md"

_BLOCK = re.compile(r"(<!-- figures:(?P<name>[a-z-]+)[^>]*-->\n)(?P<body>.*?)"
                    r"(<!-- /figures:(?P=name) -->)", re.S)


def load(name, folder=RESULTS):
    """The results file ``<folder>/<name>.json``."""
    with open(Path(folder) / f"{name}.json") as fh:
        return json.load(fh)


def date(doc):
    """The date (YYYY-MM-DD) of a results file's measurement."""
    return doc["machine"]["date"][:10]


def span(values, fmt, sep="-"):
    """``min-max`` of ``values`` formatted with ``fmt`` (one value when both print the
    same)."""
    values = [float(v) for v in values]
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return lo if lo == hi else f"{lo}{sep}{hi}"


def sci(x, digits=3):
    """``x`` in ``digits`` significant digits, exponent without padding: -1.62e-8, 5.2e12."""
    text = format(float(x), f".{digits}g")
    mant, _, exp = text.partition("e")
    return mant if not exp else f"{mant}e{int(exp)}"


def _runs(speed, key, scale=1.0):
    return [r[key] * scale for r in speed["runs"]]


def _nested(speed, key, sub):
    return [r[key][sub] for r in speed["runs"]]


# ------------------------------------------------------------------ the blocks
def setup_block(res):
    fr = res["first_run"]
    return (
        "Install and run the main job, the MMP case study (the paper's scenario reproduced "
        "beside\nthe paper's tables, figures and a report in `sftc-reproduce/`; it also "
        "runs the\nthree-sensor isolation case and the Theorem-2 analysis of the plant). "
        f"Measured on\n{date(fr)} on {fr['machine']['cpu_count']} cores of a shared machine "
        "(`python benchmarks/first_run.py`, in a fresh venv, with pip's cache\nwarm): "
        f"the install {fr['install_s']:.0f} s, the first run {fr['first_run_s']:.0f} s "
        "(numba compiles the kernels of\nthe `fast` extra, which `all` includes, and "
        f"caches them), a second run {fr['second_run_s']:.0f} s:\n")


CONFIG_ROWS = (
    ("paper", "`paper`: printed A_k, one sensor, printed L1, exact model"),
    ("paper-mismatch", "`paper-mismatch`: physical plant, paper's observer"),
    ("dual-sensor", "`dual-sensor`: physical plant, two position sensors"),
    ("triplex", "`triplex`: physical plant, three sensors, fault on one the loop does "
                "not know"),
)


def _cases(rep):
    """{(config, disturbance, sftc): case} of reproduce.json."""
    return {(c["config"], c["disturbance"], c["sftc"]): c for c in rep["cases"]}


def reproduced_windows(rep, tolerance=0.25):
    """(within, total): window values of max |y_r - x| within ``tolerance`` of the
    paper's printed e_ckmax (the verdict of the case-study page), over the paper's
    three configurations."""
    cases, paper = _cases(rep), rep["paper"]
    good = total = 0
    for name in ("paper", "paper-mismatch", "dual-sensor"):
        for dd in (False, True):
            for on in (False, True):
                ref = paper[("with_sftc" if on else "without_sftc") + ("_d" if dd else "_d0")]
                for w, r in zip(cases[(name, dd, on)]["windows"], ref["e_ckmax"]):
                    x = w["max_abs_error"]
                    good += bool(math.isfinite(x) and abs(x - r) <= tolerance * abs(r))
                    total += 1
    return good, total


def casestudy_block(res):
    rep, fr = res["reproduce"], res["first_run"]
    cases = _cases(rep)
    lines = [
        f"Measured on {date(fr)} (`benchmarks/results/reproduce.json`, the `--json` of the "
        "first run above).", "",
        "| configuration | observer | d | max \\|y_r - x\\| with SFTC (mm) | "
        "fault_rejection with / without SFTC |", "|---|---|---|---|---|"]
    for name, label in CONFIG_ROWS:
        for dd in (False, True):
            on, off = cases[(name, dd, True)], cases[(name, dd, False)]
            cert = ("**certified bank**" if name == "triplex" else "**certified**") \
                if on["certified"] else "not certified"
            errs = ", ".join(f"{w['max_abs_error']:.3g}" for w in on["windows"])
            fr_txt = f"{on['fault_rejection']:.4f} / {off['fault_rejection']:.3f}"
            if on["certified"]:
                fr_txt = f"**{fr_txt}**"
            lines.append(f"| {label if not dd else f'`{name}`'} | {cert} | "
                         f"{'on' if dd else '0'} | {errs} | {fr_txt} |")
    paper_d, mism = cases[("paper", True, True)], cases[("paper-mismatch", False, True)]
    dual = cases[("dual-sensor", False, True)]
    cert = rep["certificates"]["dual-sensor"]
    tri = [cases[("triplex", dd, True)] for dd in (False, True)]
    th2 = rep["theorem2"]
    verdict = th2["verdict"]
    good, total = reproduced_windows(rep)
    fa = span([c["false_alarm_rate"] for c in tri], ".4f")
    isolate = span([c["time_to_isolate"] for c in tri], ".3f")
    sensors = sorted({c["faulty_sensor"] for c in tri})
    eig31 = cert["lmi_max_eig_equilibrated"]["(31)"]
    lines += [
        "", "What this shows, honestly:", "",
        "- The paper's observer is an open-loop copy of the model (`F` keeps the "
        "eigenvalue 1,\n  `L = 0`). On the exact model with a known initial state it "
        "reproduces the fault exactly,\n  which is what the paper simulated; it never "
        "corrects an error. With the disturbance its\n  estimate drifts (fault-estimate "
        f"RMSE {paper_d['fault_estimate_rmse']:.2g} mm), and on the physical plant\n  "
        f"(`paper-mismatch`) it drifts by {mism['fault_estimate_rmse']:.1f} mm RMS and the "
        f"tracking error reaches {max(w['max_abs_error'] for w in mism['windows']):.1f} mm.",
        "- With a second, healthy position sensor the problem is well-posed: `design_uio` "
        "certifies\n  an observer on a reduced linearisation of the physical actuator, and "
        "compensation removes\n  the fault from the piston position "
        f"({100 * dual['fault_rejection']:.2f} % of the fault remains) on the nonlinear "
        "plant.\n  The certificate holds with little room: CLARABEL's status is "
        f"`{cert['status']}`, the\n  equilibrated (31) eigenvalue is {sci(eig31)} (the "
        f"margin is {sci(cert['margin'], 1)}) and cond(P) = {sci(cert['cond_P'], 2)}; the\n  "
        "case-study page gives these numbers from each build. `sftc.isolability` says the "
        "two\n  sensors cannot be told apart for constant faults (the position mode sits "
        "at 1 - 2e-7: a\n  bias on one sensor reads as a position offset plus the opposite "
        "bias on the other), so\n  this configuration keeps its known-sensor design.",
        "- With three sensors (`triplex`) they can: the fault (58) lands on sensor "
        f"{', '.join(str(s) for s in sensors)} (drawn with\n  seed 0), the UIO bank "
        f"isolates it {'on the fault' + chr(39) + 's first sample' if isolate == '0.000' else 'after ' + isolate + ' s'} "
        f"(time to isolate {isolate} s,\n  goal 0.1 s) and the loop compensates the "
        "isolated sensor; the bank's fault-free alarm\n  rate on the physical plant is "
        f"{fa} per sample against its target {tri[0]['false_alarm_target']:g} (95 % "
        "Clopper-Pearson\n  intervals "
        + ", ".join(f"[{c['false_alarm_interval'][0]:.4f}, {c['false_alarm_interval'][1]:.4f}]"
                    for c in tri)
        + "; thresholds calibrated on other fault-free runs of the physical plant).",
        "- The paper's numbers are not reproduced, and the case-study page says where, "
        f"window by\n  window: {good} of the {total} window values of Tables 2 and 3 are "
        "within 25 % of ours (our loop\n  tracks the 9-15 s window as well as the others; "
        "the paper's percentages do not follow\n  (61): they imply `e_smax` of 0.93-1.65 "
        "mm where (58) gives 1.75-2.09 mm).",
        "- **Theorem 2 does not apply to the MMP**: the remainder of the physical 1-ms map "
        "against\n  the reduced linear model has an estimated Lipschitz constant of "
        f"{verdict['measured_zeta']:.1f} (the net-force row\n  dominates), "
        f"{verdict['ratio_unstructured']:.0f}x the largest zeta that Theorem 2 certifies "
        f"unstructured ({th2['largest_certifiable']['unstructured']:.2g}) and\n  "
        f"{verdict['ratio']:.0f}x the best structured one "
        f"({verdict['largest_zeta']:.2g} with `{th2['best_structure']}`). On a plant where "
        "it does apply\n  (a flexible-joint arm, zeta = 3.3e-3 at 1 ms), the structured "
        "design certifies and the\n  unstructured one cannot (gallery example).", ""]
    return "\n".join(lines)


LIBRARY = ("paper", "bias", "ramp", "intermittent", "stuck_at", "gain", "noise_burst")
FILTERS = ("ekf", "ukf", "ekf-nl", "ukf-nl")


def _summary(doc):
    """{(config, estimator, fault): summary row} of a campaign's JSON summary."""
    return {(r["config"], r["estimator"], r["fault"]): r for r in doc["results"]}


def _mean(row, key):
    return row[key]["mean"]


def _pooled_rate(row, scale=100, fmt=".2f"):
    """A row's false-alarm rate as printed: pooled over the runs with its 95 % Clopper-
    Pearson interval, ``0.10 [0.08, 0.12] %`` (scaled; the bounds rounded outwards); the
    mean over runs, marked, for a results file written before the counts."""
    import math

    pooled = row.get("false_alarm_pooled", math.nan)
    if not isinstance(pooled, (int, float)) or not math.isfinite(pooled):
        return f"{format(scale * _mean(row, 'false_alarm_rate'), fmt)} % (mean over runs)"
    lo, hi = row["false_alarm_ci"]
    digits = int(fmt.strip(".f"))
    q = 10.0 ** digits
    return (f"{format(scale * pooled, fmt)} [{math.floor(scale * lo * q) / q:.{digits}f}, "
            f"{math.ceil(scale * hi * q) / q:.{digits}f}] %")


def _pooled_span(rows, scale=100, fmt=".0f"):
    """The false-alarm rates of several rows: ``96 % (pooled per fault; every 95 %
    Clopper-Pearson interval within [95, 97] %)``; the means over runs, marked, for a
    results file written before the counts."""
    import math

    if not all(math.isfinite(r.get("false_alarm_pooled", math.nan)) for r in rows):
        means = [scale * _mean(r, "false_alarm_rate") for r in rows]
        return f"{span(means, fmt)} % (mean over runs)"
    digits = int(fmt.strip(".f"))
    q = 10.0 ** digits
    lo = math.floor(scale * min(r["false_alarm_ci"][0] for r in rows) * q) / q
    hi = math.ceil(scale * max(r["false_alarm_ci"][1] for r in rows) * q) / q
    return (f"{span([scale * r['false_alarm_pooled'] for r in rows], fmt)} % (pooled per "
            f"fault; every 95 % Clopper-Pearson interval within [{lo:.{digits}f}, "
            f"{hi:.{digits}f}] %)")


def _grouped(items, fmt):
    """``a and b (1.1x), c (1.3x)``: names grouped by their printed value, in order."""
    groups = {}
    for name, v in items:
        groups.setdefault(format(v, fmt), []).append(name)
    parts = [f"{' and '.join(names)} ({v}x)" for v, names in groups.items()]
    return ", ".join(parts[:-1]) + (" and " if len(parts) > 1 else "") + parts[-1]


def campaign_block(res):
    camp, default = res["campaign"], res["benchmark_default"]
    tri_run, tri = res["triplex_campaign"], res["triplex_summary"]
    c = default["campaign"]
    d = camp["campaigns"]["default"]
    S = _summary(default)
    rm = lambda cfg, est, f: _mean(S[(cfg, est, f)], "fault_rmse")  # noqa: E731
    mx = lambda cfg, est, f: _mean(S[(cfg, est, f)], "fault_max_error")  # noqa: E731
    faults = [f["name"] for f in c["faults"]]
    nl_ratio = [rm("dual-sensor", nl, f) / rm("dual-sensor", lin, f)
                for f in faults for nl, lin in (("ekf-nl", "ekf"), ("ukf-nl", "ukf"))]
    best = {f: min(rm("dual-sensor", e, f) for e in FILTERS) for f in faults}
    best_max = {f: min(mx("dual-sensor", e, f) for e in FILTERS) for f in faults}
    uio = {f: rm("dual-sensor", "uio", f) for f in faults}
    uio_max = {f: mx("dual-sensor", "uio", f) for f in faults}
    lose = [f for f in faults if best[f] < uio[f]]
    win = sorted((f for f in faults if f not in lose), key=lambda f: best[f] / uio[f])
    names = {"stuck_at": "stuck-at", "noise_burst": "noise bursts", "paper": "the paper fault"}
    nm = lambda f: names.get(f, f)  # noqa: E731
    clean = all(_mean(r, "false_alarm_rate") == 0 and r["missed_detection_rate"] == 0
                for (cfg, est, _), r in S.items() if cfg == "dual-sensor" and est != "none")
    lose_txt = (
        f"They beat the UIO\n  by {span([100 * (1 - best[f] / uio[f]) for f in lose], '.0f')} % "
        f"on {' and '.join(nm(f) for f in lose)} ({span([best[f] for f in lose], '.2g')} vs "
        f"{span([uio[f] for f in lose], '.2g')} mm), with "
        f"{span([best_max[f] / uio_max[f] for f in lose], '.1f')}x larger max\n  errors; "
        if lose else "The UIO wins on every fault: ")
    paper_filters = [rm("paper", e, f) for e in FILTERS for f in faults]
    paper_uio = [rm("paper", "uio", f) for f in faults]
    paper_fa = [S[("paper", "uio", f)] for f in faults]
    T = _summary(tri)
    lib = [T[("triplex", "uio-bank", f)] for f in LIBRARY]
    small, free = T[("triplex", "uio-bank", "small-bias")], T[("triplex", "uio-bank", "none")]
    runs_txt = f"{d['runs']:,}".replace(",", " ")
    return (
        f"The default campaign ([docs/results/benchmark.md](docs/results/benchmark.md), "
        f"`python\nbenchmarks/campaign.py`, {date(camp)}): {runs_txt} closed-loop runs, "
        f"{len(c['configs'])} configurations x {len(c['estimators'])}\nestimators x "
        f"{len(faults)} faults x {len(c['seeds'])} seeds, {c['t_final']:g}-s scenarios "
        "with the paper's disturbance and\n"
        f"{c['measurement_noise'] * 1e3:g} um measurement noise, **{d['failed']} failed "
        "runs**. Estimators: the UIO; filterpy's EKF/UKF on\nthe UIO's own linear model "
        "(`ekf`, `ukf`); the same filters on the *nonlinear physical\nplant* (`ekf-nl`, "
        "`ukf-nl`: the MMP's own stepper over one sample as transition, at "
        f"{c['filter_substeps']}\nSDIRK2 sub-step where the simulated plant takes "
        f"{c['substeps']}, Jacobian the tangent of its sub-steps,\nchecked against "
        "Richardson-extrapolated differences); `none`. One tuning rule for every\nfilter; "
        "campaigns run sftc's batched filters, equal to filterpy's per step to 1e-9 times\n"
        "max(1, the largest value), states and covariances (what "
        "`tests/test_batched_kalman.py`\nrequires; `--kalman filterpy` runs filterpy's own "
        "objects).\n\n"
        "- **dual-sensor (well-posed)**: the certified UIO's fault-estimate RMSE is "
        f"{span(uio.values(), '.2g')} mm for\n  every fault (max error "
        f"{max(uio_max.values()):.1g} mm). The filters on the nonlinear plant give the "
        f"linear\n  filters' numbers (RMSE ratio {span(nl_ratio, '.3f')}): with two sensors "
        "the fault shows in the\n  difference of the two readings, and knowing the plant "
        f"buys nothing. {lose_txt}the UIO wins on "
        f"{_grouped([(nm(f), best[f] / uio[f]) for f in win], '.2g')}, with max\n  errors "
        f"{span([best_max[f] / uio_max[f] for f in win], '.0f')}x smaller (a random-walk "
        "fault model lags every jump).\n"
        + ("  No false alarms or missed detections for any estimator.\n" if clean else
           "  Some estimators alarm falsely or miss a fault: see the table.\n")
        + "- **paper (one sensor) with measurement noise: every Kalman filter wins by far** "
        f"(fault\n  RMSE {span(paper_filters, '.2g')} mm against {span(paper_uio, '.2g')} "
        "mm for the paper's observer, which alarms on "
        f"{_pooled_span(paper_fa)} of\n  the fault-free time): the "
        "paper's observer never corrects an error (L = 0), and its\n  first estimate "
        "multiplies the first sample's noise by about 625. Without noise (the\n  paper's "
        "own setting) UIO and EKF are equivalent.\n"
        "- **triplex with the UIO bank** ([docs/results/triplex_campaign.md]"
        "(docs/results/triplex_campaign.md),\n"
        f"  `python benchmarks/triplex_campaign.py`, {date(tri_run)}, {tri_run['seeds']} "
        f"seeds, {tri_run['runs']} runs, {tri_run['failed']} failed): the\n  faulty sensor "
        "is isolated correctly in "
        f"{span([100 * r['isolated_correctly_rate'] for r in lib], '.0f')} % of the runs "
        f"for all {len(lib)} library faults (time\n  to isolate "
        f"{span([1e3 * _mean(r, 'time_to_isolate') for r in lib], '.2g')} ms, accuracy "
        f"{span([100 * _mean(r, 'isolation_accuracy') for r in lib], '.1f')} %); false "
        "alarms "
        f"{_pooled_rate(free)} per sample on\n  fault-free runs (pooled, 95 % Clopper-Pearson) "
        f"against a {100 * free['false_alarm_target']:g} % target. A 2-std bias is detected "
        "but rarely isolated\n  (accuracy "
        f"{100 * _mean(small, 'isolation_accuracy'):.1f} %). The ROC of the bank's chi2 "
        "test is on the benchmark page.\n")


def campaign_cost_block(res):
    camp = res["benchmark_default"]
    cost = camp["estimator_cost_us"]["dual-sensor"]
    b = {e: cost[e]["N=100"] for e in cost}
    return (
        "- Cost per run-step in a batch of 100 (the campaign's cost table, dual-sensor, "
        "the\n  estimator's own time): UIO "
        f"{b['uio']:.2f} us, the linear EKF/UKF {b['ekf']:.2f}/{b['ukf']:.2f} us, the "
        f"plant-model filters {b['ekf-nl']:.1f} us\n  (`ekf-nl`: one MMP step with its "
        f"tangent, about three plain steps) and {b['ukf-nl']:.1f} us (`ukf-nl`: nine "
        "MMP\n  steps, one per sigma point), both at one sub-step per sample. The default "
        f"campaign took\n  {camp['wall_s']:.0f} s on {camp['workers']} processes "
        "(`docs/results/benchmark_default.json`).\n")


def estimator_ratio_lines(doc):
    """The per-estimator ``sftc benchmark`` ratios of ``estimator_ratios.json``."""
    runs = doc["runs"]
    n = len(runs)
    runs_txt = {1: "one repeat", 2: "two repeats", 3: "three repeats"}.get(n, f"{n} repeats")
    ests = list(runs[0]["ratio_median"])
    lines = [
        "Each estimator in `sftc benchmark` as a user runs it (`python "
        f"benchmarks/estimator_ratios.py`,\n{date(doc)}): the wall time of `sftc benchmark "
        f"--runs {doc['seeds']} --estimators X --no-plots` over the same command\nwith "
        "`none` (the same runs without an estimator), each command a process of its own. "
        f"After a\nwarm-up, {doc['rounds']} rounds of the six commands in a shuffled "
        f"order; {runs_txt}, every one in\n`benchmarks/results/estimator_ratios.json`. "
        "The median of the rounds' ratios, and the best of\nthem (the estimator's fastest "
        "round over `none`'s fastest: other load only adds time). The ratio of CPU times (user "
        "+ system)\nequals the wall's for a command on one thread; `ukf-nl` steps its "
        "filter model (the runs x 9\nsigma points) on the MMP stepper's two threads and "
        "pays more CPU than wall:", "",
        f"| estimator | median ratio ({runs_txt}) | best-of ratio | CPU-time median ratio | "
        "goal (wall) |", "|---|---|---|---|---|"]
    for e in ests:
        lines.append(f"| {e} | {span([r['ratio_median'][e] for r in runs], '.2f')} | "
                     f"{span([r['ratio_best'][e] for r in runs], '.2f')} | "
                     f"{span([r['cpu_ratio_median'][e] for r in runs], '.2f')} | "
                     f"<= {doc['goals'][e]} |")
    return lines


def performance_block(res):
    speed, design, cost = res["speed"], res["design"], res["campaign_cost"]
    backends, rand = res["backends"], res["design_random"]
    n = len(speed["runs"])
    runs_txt = {1: "one run", 2: "two runs", 3: "three runs"}.get(n, f"{n} runs")
    sp = lambda key, fmt, scale=1.0: span(_runs(speed, key, scale), fmt)  # noqa: E731
    rows = [
        ("`closed_loop_vs_python_control`: python-control `input_output_response` of the "
         "`ct.interconnect`ed sftc I/O systems / `simulate_closed_loop`, paper loop, 15 000 "
         "steps, both the best of the same repetitions after a warm-up call",
         f"{sp('closed_loop_vs_python_control', '.0f')}x "
         f"({sp('closed_loop_python_control_s', '.2f')} s vs "
         f"{sp('closed_loop_sftc_s', '.2f', 1e3)} ms)", ">= 1 000"),
        ("`closed_loop_vs_numba_reference`: `simulate_closed_loop` / a hand-written numba "
         "loop of the same closed loop, both recording position and shat",
         f"{sp('closed_loop_vs_numba_reference', '.2f')} "
         f"({sp('closed_loop_sftc_recording_two_signals_s', '.2f', 1e3)} vs "
         f"{sp('closed_loop_numba_reference_s', '.2f', 1e3)} ms)", "<= 1.3"),
        (f"`campaign_ns_per_run_step`: {speed['runs'][0]['campaign_runs']} runs x 15 s, "
         "paper model", f"{sp('campaign_ns_per_run_step', '.0f')} ns", "<= 100"),
        ("`observer_step_vs_filterpy_ekf`: filterpy EKF predict+update / UIO `estimate`, "
         "per step",
         f"{sp('observer_step_vs_filterpy_ekf', '.0f')}x "
         f"({sp('filterpy_ekf_us_per_step', '.0f')} us vs "
         f"{sp('observer_us_per_step', '.2f')} us)", ">= 100"),
        ("`observer_step_vs_filterpy_ekf_per_call`: the same / one `obs.step(y, u)` call",
         f"{sp('observer_step_vs_filterpy_ekf_per_call', '.1f')}x "
         f"({sp('observer_step_us_per_call', '.1f')} us per call)", ">= 8"),
        ("`kalman_batch_vs_filterpy`: filterpy EKF per run-step / sftc's batched EKF, "
         "100 runs",
         f"{sp('kalman_batch_vs_filterpy', '.0f')}x (UKF: "
         f"{sp('kalman_ukf_batch_vs_filterpy', '.0f')}x)", ">= 20"),
        ("`design_vs_bare_cvxpy_refined`: `design_uio` (gamma refined to a 1 % bracket, "
         "the default) / a bare cvxpy+CLARABEL design of the same LMIs refined by the same "
         "search to the same bracket",
         f"{sp('design_vs_bare_cvxpy_refined', '.2f')} "
         f"({sp('design_uio_s', '.0f', 1e3)} vs {sp('bare_cvxpy_refined_s', '.0f', 1e3)} "
         "ms)", "<= 1.5"),
        ("`design_vs_bare_cvxpy_one_solve`: `design_uio(..., gamma_rtol=None)` (the first "
         "certified point) / one bare solve",
         f"{sp('design_vs_bare_cvxpy_one_solve', '.2f')} "
         f"({sp('design_first_solve_s', '.0f', 1e3)} vs {sp('bare_cvxpy_s', '.0f', 1e3)} "
         "ms)", "<= 1.2"),
    ]
    m = speed["machine"]
    lines = [
        f"Measured on this {m['cpu_count']}-core machine on {date(speed)} with `python "
        f"benchmarks/speed.py` ({runs_txt},\nevery one kept in "
        "`benchmarks/results/speed.json`; the script checks that the compared paths\n"
        "agree before timing); every figure is a ratio of two timings taken side by side "
        "in the same\nrun (absolute times drift on shared machines, ratios hold). The "
        "compiled paths need the\n`fast` extra (numba); without it the numpy loops run "
        "and give the same numbers to rounding\n(the tests require 1e-9); the one "
        "exception is the `ekf-nl` Jacobian (the stepper's tangent),\nwhose two builds "
        "the tests require to agree, column by column relative to the column's\nlargest "
        "entry, to 1e-9 at the median state and 1e-6 at every state (near a valve's "
        "switching\npoint the differences amplify the builds' rounding).", "",
        f"| key of `benchmarks/speed.py` | measured {date(speed)} ({runs_txt}) | goal |",
        "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    by_runs = [_nested(speed, "ns_per_run_step_by_runs", k)
               for k in speed["runs"][0]["ns_per_run_step_by_runs"]]
    by_dim = [_nested(speed, "ns_per_step_by_state_dimension", k)
              for k in speed["runs"][0]["ns_per_step_by_state_dimension"]]
    lines += [
        "", f"Growth: {', '.join(span(v, '.0f') for v in by_runs)} ns per run-step for "
        f"{', '.join(speed['runs'][0]['ns_per_run_step_by_runs'])} runs;\n"
        f"{', '.join(span(v, '.0f') for v in by_dim)} ns per step for plant state "
        f"dimensions {', '.join(speed['runs'][0]['ns_per_step_by_state_dimension'])}.\n"
        f"Recording every signal of {speed['runs'][0]['campaign_runs']} runs costs "
        f"{sp('campaign_ns_per_run_step_all_signals', '.0f')} ns per run-step (`record=` "
        "keeps only what is\nneeded)."]
    lines += ["", *estimator_ratio_lines(res["estimator_ratios"])]
    w, nr = cost["wall_s"], cost["n_runs"]
    single = [e for e in ("uio", "ekf", "ukf", "ekf-nl", "ukf-nl") if e in w]
    us = cost["us_per_run_step"]["dual-sensor"]
    lines += [
        "", f"Whole campaigns (`python benchmarks/campaign_cost.py`, `--runs "
        f"{cost['runs_per_fault']}`, best of {cost['reps']}\nalternated repetitions, "
        f"{date(cost)}): all six estimators {w['all']:.1f} s for {nr['all']} runs, "
        f"uio/ekf/ukf/none\n{w['linear']:.1f} s for {nr['linear']} runs, `--estimators "
        f"none` {w['none']:.1f} s for {nr['none']} runs, so "
        f"{cost['ratio_all_vs_none']:.1f}x and {cost['ratio_linear_vs_none']:.1f}x the "
        "plant\nalone (the goal of 3x cannot hold: k estimators simulate k times as many "
        "runs, each with\nthe plant, so 6x is the floor). Each estimator's campaign alone, "
        f"against the plant's (the\nsame {nr['none']} runs): "
        + ", ".join(f"{e} {cost[f'ratio_{e}_vs_none']:.1f}x" for e in single)
        + "; a run with an\nestimator costs "
        f"{cost['s_per_estimated_run_vs_plant']:.1f}x a run of the plant alone on average. "
        "Estimator time per run and step\n(dual-sensor, in the campaign's batches of "
        f"{'/'.join(map(str, cost['batch_runs']))} runs, the faults x seeds of a "
        "configuration, against the cost\ntable's batches of 100): "
        + ", ".join(f"{e} {us[e]:.1f}" for e in single if e in us)
        + " us (`ekf-nl`: its Jacobian is the stepper's\ntangent; `ukf-nl`: nine sigma "
        "points through the stepper)."]
    rows_b = backends["rows"]
    names = {("cvxpy", "CLARABEL"): "CLARABEL", ("cvxpy", "SCS"): "SCS",
             ("cvxpy", "CVXOPT"): "CVXOPT", ("picos", "CVXOPT"): "picos"}
    per = ", ".join(f"{r['certified']}/{r['designs']} on "
                    f"{names.get((r['backend'], r['solver']), r['backend'] + '/' + r['solver'])}"
                    for r in rows_b)
    dates = sorted({(r.get("machine") or {}).get("date", r.get("measured", "?"))[:10]
                    for r in rows_b})
    s = rand["summary"]
    lines += [
        "", "Certification (`python benchmarks/backends.py`, `python benchmarks/design.py "
        f"--random\n{s['designs']}`): random well-posed designs certified {per} "
        f"(measured {', '.join(dates)};\naccepted statuses include "
        "`optimal_inaccurate`, see the Solvers page); "
        f"{s['certified']}/{s['designs']} with\n{s['solver']} and the gamma refinement "
        f"({date(rand)}), which reached its 1 % tolerance in {s['gamma_rtol_reached']} of "
        f"the {s['refined']} designs with a disturbance"
        + (" (the others stopped at its cap of 40 fixed-gamma solves; their certificates "
           "say so and give the bracket)" if s['gamma_rtol_reached'] < s['refined'] else
           " within its cap of 40 fixed-gamma solves")
        + ". The certified gamma of the two-sensor example is "
        f"{sci(design['gamma_sftc'], 4)} against {sci(design['gamma_bare'], 2)} for a bare "
        "unscaled solve, and on the unit "
        "disk it\nbounds the observer's own H-infinity norm from d to the residual and "
        "exceeds it by at\nmost 2 % (`tests/test_gamma.py`, six random problems; what "
        "gamma bounds: the l2 gain from the\ndisturbance to the output error over whole "
        "signals, not per sample and not the state error)."]
    return "\n".join(lines) + "\n"


def _rate(r):
    lo, hi = r["ci95"]
    return f"{sci(r['rate'], 2)} [{sci(lo, 2)}, {sci(hi, 2)}]"


def _num(x, fmt):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


#: per metric: (key, header, format, better)
_ISO_METRICS = (("detected", "detected", ".2f", max),
                ("detection_delay", "delay (s)", ".3g", min),
                ("isolated_correctly", "isolated correctly", ".2f", max),
                ("isolation_accuracy", "isolation accuracy", ".2f", max),
                ("time_to_isolate", "time to isolate (s)", ".3g", min),
                ("compensation_error", "compensation error", ".3g", min))


def _winners(methods, kind):
    """'metric: method (value)' for the best method of each metric on fault ``kind``."""
    out = []
    for key, head, fmt, better in _ISO_METRICS[1:]:
        vals = {m: d["faults"][kind][key] for m, d in methods.items()
                if not math.isnan(d["faults"][kind][key])}
        if not vals:
            continue
        best = better(vals.values())
        names = sorted(m for m, v in vals.items() if format(v, fmt) == format(best, fmt))
        out.append(f"{head} {'/'.join(names)} ({format(best, fmt)})")
    return "; ".join(out)


def isolation_comparison_block(res):
    doc = res["isolation_comparison"]
    lines = [
        f"Measured {date(doc)} (`python benchmarks/isolation_comparison.py`, "
        f"{doc['wall_s']:.0f} s): every method's thresholds scaled to the same measured "
        f"false-alarm rate of {sci(doc['false_alarm'], 2)} per sample on fault-free runs "
        f"({doc['free_runs']} to match, {doc['free_runs']} others to measure); then "
        f"{doc['runs']} faulty closed-loop runs per fault kind, compensation on. Rates with "
        "their 95 % Clopper-Pearson interval (samples taken as independent: the "
        "statistics are correlated in time, so the true interval is wider). `uio-*`: "
        "the UIO bank and its test; `kalman-*`: the bank of Kalman filters."]
    for name, pl in doc["plants"].items():
        methods = pl["methods"]
        lines += ["", f"**{name}** ({pl['sensors']} sensors, noise {pl['noise_std']:g} "
                  f"{pl['unit']}, {pl['samples_per_run']} samples per run, burn-in "
                  f"{pl['burn_in']}):", "",
                  "| method | rate, own thresholds | rate, matched | factor |",
                  "| --- | --- | --- | --- |"]
        for m, d in methods.items():
            lines.append(f"| `{m}` | {_rate(d['own_rate'])} | {_rate(d['matched_rate'])} "
                         f"| {d['factor']:.3g} |")
        lines += ["", "| fault | method | " + " | ".join(
            h if k != "compensation_error" else f"{h} ({pl['unit']})"
            for k, h, _, _ in _ISO_METRICS) + " |",
            "| --- " * (2 + len(_ISO_METRICS)) + "|"]
        for kind in doc["kinds"]:
            for m, d in methods.items():
                f = d["faults"][kind]
                lines.append(f"| {kind} | `{m}` | " + " | ".join(
                    _num(f[k], fmt) for k, _, fmt, _ in _ISO_METRICS) + " |")
            lines.append(f"| {kind} | no estimator | - | - | - | - | - | "
                         f"{_num(pl['none'][kind]['compensation_error'], '.3g')} |")
        lines += ["", f"Best on {name}, per fault kind (lowest delay, highest isolation, "
                  "lowest time and error):", ""]
        lines += [f"- {kind}: {_winners(methods, kind)}" for kind in doc["kinds"]]
    return "\n".join(lines) + "\n"


#: block name -> (renderer, results files it reads)
BLOCKS = {
    "setup": (setup_block, ("first_run",)),
    "casestudy": (casestudy_block, ("reproduce", "first_run")),
    "campaign": (campaign_block, ("campaign", "benchmark_default", "triplex_campaign",
                                  "triplex_summary")),
    "campaign-cost": (campaign_cost_block, ("benchmark_default",)),
    "performance": (performance_block, ("speed", "design", "campaign_cost", "backends",
                                        "design_random", "estimator_ratios")),
    "isolation-comparison": (isolation_comparison_block, ("isolation_comparison",)),
}

#: the files that hold generated blocks (README.md and a docs page of Markdown)
PAGES = (README, ROOT / "docs" / "results" / "isolation_comparison.md")

#: results files that live in docs/results (written by the campaign scripts)
DOCS_RESULTS = {"benchmark_default": ROOT / "docs" / "results" / "benchmark_default.json",
                "triplex_summary": ROOT / "docs" / "results" / "triplex_campaign.json"}


def results(names, overrides=None):
    """{name: results file} for ``names`` (``overrides`` replaces some, for tests)."""
    out = {}
    for n in names:
        if overrides and n in overrides:
            out[n] = overrides[n]
        else:
            path = DOCS_RESULTS.get(n, RESULTS / f"{n}.json")
            with open(path) as fh:
                out[n] = json.load(fh)
    return out


WIDTH = 90


def wrap(text, width=WIDTH):
    """Re-flow ``text`` to ``width`` columns: paragraphs and bullets (``- ``, continued
    with two spaces) are filled; tables (lines starting with ``|``) are kept."""
    out = []
    for para in text.split("\n\n"):
        lines = para.split("\n")
        if any(line.startswith("|") for line in lines):
            out.append(para)
            continue
        items, cur = [], None
        for line in lines:
            if line.startswith("- ") or cur is None:
                cur = [line]
                items.append(cur)
            else:
                cur.append(line.strip())
        filled = []
        for item in items:
            words = _KEEP.sub(lambda m: m.group(0).replace(" ", _NBSP),
                              " ".join(w.strip() for w in item))
            bullet = words.startswith("- ")
            filled.append(textwrap.fill(words, width, subsequent_indent="  " if bullet else "",
                                        break_long_words=False, break_on_hyphens=False))
        out.append("\n".join(filled).replace(_NBSP, " "))
    return "\n\n".join(out).rstrip("\n") + "\n"


# kept on one line by wrap(): code spans and a number with its percent sign
_KEEP = re.compile(r"`[^`]*`|\S+ %")
_NBSP = "\x00"


def render(name, overrides=None):
    """The generated text of block ``name``."""
    fn, files = BLOCKS[name]
    return wrap(fn(results(files, overrides)))


def blocks(text):
    """{name: body} of the generated blocks of ``text``."""
    return {m.group("name"): m.group("body") for m in _BLOCK.finditer(text)}


def regenerate(text, overrides=None):
    """``text`` with every generated block replaced by its rendering."""
    unknown = set(blocks(text)) - set(BLOCKS)
    if unknown:
        raise ValueError(f"unknown figures block(s) {sorted(unknown)}; known: {sorted(BLOCKS)}")
    return _BLOCK.sub(lambda m: m.group(1) + render(m.group("name"), overrides) + m.group(4),
                      text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="compare only; exit 1 with a diff when a block differs")
    ap.add_argument("--readme", default=None,
                    help="the one file to regenerate (default: every file of PAGES)")
    args = ap.parse_args(argv)
    status = 0
    for page in [args.readme] if args.readme else [str(p) for p in PAGES]:
        text = Path(page).read_text()
        new = regenerate(text)
        if new == text:
            print(f"{page}: every generated block is up to date")
        elif args.check:
            sys.stdout.writelines(difflib.unified_diff(
                text.splitlines(True), new.splitlines(True), page, "generated"))
            status = 1
        else:
            Path(page).write_text(new)
            print(f"rewrote the generated blocks of {page}")
    return status


if __name__ == "__main__":
    sys.exit(main())
