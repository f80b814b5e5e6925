"""``sftc reproduce``: the paper's scenario, honestly, beside the paper's numbers."""

import json
import os
import time

import numpy as np

WINDOW_NAMES = ("0.2-5 s", "5-9 s", "0.2-9 s", "9-15 s")


from .models import CONFIGURATIONS


def paper_inconsistency():
    """The e_smax that the paper's percentages (61) imply, and the largest fault of (58)
    per window: ``((min, max) implied, (min, max) of max|s|)``, in mm.

    Examples
    --------
    >>> implied, fault = paper_inconsistency()
    >>> [round(v, 2) for v in implied + fault], implied[1] < fault[0]
    ([0.93, 1.65, 1.75, 2.09], True)
    """
    from .models import PAPER_VALUES
    from ..faults import paper_fault

    implied = [e / (1 - perf / 100) for v in PAPER_VALUES.values()
               for e, perf in zip(v["e_ckmax"], v["performance"]) if abs(100 - perf) > 1e-9]
    t = np.arange(0.0, 15.0 + 5e-4, 1e-3)
    s = np.abs(paper_fault(t))
    fault = [s[(t >= a) & (t <= b)].max() for a, b in ((0.2, 5), (5, 9), (0.2, 9), (9, 15))]
    return (float(min(implied)), float(max(implied))), (float(min(fault)), float(max(fault)))


def register(sub):
    """Add the ``reproduce`` subcommand to sftc's subparsers.

    Examples
    --------
    >>> import argparse
    >>> parser = argparse.ArgumentParser(prog="sftc")
    >>> register(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["reproduce", "--quick", "--configs", "paper"])
    >>> args.command, args.quick, args.configs, args.func is main
    ('reproduce', True, 'paper', True)
    """
    p = sub.add_parser("reproduce", help="run the MMP case study (paper, paper-mismatch, "
                       "dual-sensor, triplex) with and without SFTC, print Tables 2 and 3 beside "
                       "the paper's, write figures, JSON and a Markdown report")
    p.add_argument("--out", metavar="DIR", default="sftc-reproduce",
                   help="directory for figures and report.md (default ./sftc-reproduce)")
    p.add_argument("--json", metavar="FILE", help="write the results as JSON")
    p.add_argument("--quick", action="store_true", help="skip the figures")
    p.add_argument("--configs", default=",".join(CONFIGURATIONS),
                   help=f"comma-separated configurations (default {','.join(CONFIGURATIONS)})")
    p.add_argument("--gap", default="zero", choices=("zero", "hold", "interp"),
                   help="policy for the undefined interval (7.75, 8.75) s of (58)")
    p.add_argument("--seed", type=int, default=0, help="seed of the disturbance")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--no-theorem2", dest="theorem2", action="store_false",
                   help="skip the Theorem-2 analysis of the MMP (sftc.casestudy.theorem2; "
                        "it steps the physical model for every Jacobian: about 20 s)")
    p.set_defaults(func=main)


def _fmt(x, nd=4):
    return "nan" if x is None or not np.isfinite(x) else f"{x:.{nd}f}"


def tables(results):
    """Markdown tables in the paper's layout (Tables 2 and 3) for every configuration.

    Examples
    --------
    >>> from sftc.casestudy import run_case_study
    >>> print(tables(run_case_study(("paper",))).splitlines()[1])
    ### paper (NOT certified observer), d = 0 (paper: Table 2)
    """
    from .models import PAPER_VALUES

    lines = []
    for name, res in results.items():
        cert = "certified" if res["config"]["certified"] else "NOT certified"
        for dd in (False, True):
            lines.append(f"\n### {name} ({cert} observer), d {'on' if dd else '= 0'}"
                         f" (paper: Table {'3' if dd else '2'})\n")
            lines.append("| window | without SFTC e_ckmax (60) | paper | perf (61) % | paper "
                         "| max abs err | rms err | with SFTC e_ckmax (60) | paper | perf (61) % "
                         "| paper | max abs err | rms err |")
            lines.append("|" + "---|" * 13)
            by = {c["sftc"]: c for c in res["cases"] if c["disturbance"] == dd}
            for w, wname in enumerate(WINDOW_NAMES):
                row = [wname]
                for on in (False, True):
                    win = by[on]["windows"][w]
                    pv = PAPER_VALUES[(on, dd)]
                    row += [_fmt(win["e_ckmax"]), f"{pv['e_ckmax'][w]}", _fmt(win["performance"], 2),
                            f"{pv['performance'][w]}", _fmt(win["max_abs_error"]),
                            _fmt(win["rms_error"])]
                lines.append("| " + " | ".join(row) + " |")
            fr = {on: by[on]["fault_rejection"] for on in (False, True)}
            fe = {on: by[on]["fault_estimate_rmse"] for on in (False, True)}
            lines.append(f"\nfault_rejection: without SFTC {fr[False]:.4f}, with SFTC "
                         f"{fr[True]:.4f}; fault-estimate RMSE on [0.2, 15] s: "
                         f"{fe[False]:.4f} / {fe[True]:.4f} mm")
            if "isolated_correctly" in by[True]:  # the triplex bank (sftc.casestudy.triplex)
                c = by[True]
                lines.append(
                    f"isolation: fault on sensor {c['faulty_sensor']}, isolated correctly "
                    f"{c['isolated_correctly']}, time to isolate {c['time_to_isolate']:.3f} s "
                    f"(goal <= 0.1), accuracy {c['isolation_accuracy']:.4f}; bank false-alarm "
                    f"rate {c['false_alarm_rate']:.2g} per sample{_interval(c)} (target "
                    f"{c['false_alarm_target']:g}), goals met: {c['goals']['met']}")
    return "\n".join(lines)


def _interval(case):
    """`` (95 % CI [lo, hi])``: the Clopper-Pearson interval of a triplex case's rate."""
    ci = case.get("false_alarm_interval")
    return "" if ci is None else f" (95 % CI [{ci[0]:.2g}, {ci[1]:.2g}])"


def to_json(results):
    """The results of :func:`sftc.casestudy.run_case_study` as JSON-able data, with the
    paper's values and the observers' certificates.

    Examples
    --------
    >>> from sftc.casestudy import run_case_study
    >>> doc = to_json(run_case_study(("paper",)))
    >>> sorted(doc), len(doc["cases"]), list(doc["certificates"])
    (['cases', 'certificates', 'paper'], 4, ['paper'])
    """
    from .models import PAPER_VALUES

    cases = []
    for res in results.values():
        for c in res["cases"]:
            cases.append({k: v for k, v in c.items() if k != "run"})
    paper = {("with_sftc" if on else "without_sftc") + ("_d" if dd else "_d0"): v
             for (on, dd), v in PAPER_VALUES.items()}
    paper["windows"] = [[0.2, 5.0], [5.0, 9.0], [0.2, 9.0], [9.0, 15.0]]
    return {"cases": cases, "paper": paper,
            "certificates": {n: r["config"]["certificate"] for n, r in results.items()}}


#: the configurations whose observer or bank reproduce reruns as compiled C
C_BLOCK_CONFIGS = ("dual-sensor", "triplex")


def _c_block_signals(name, block_of, gap, seed):
    """Rerun ``name``'s batch of :data:`~sftc.casestudy.RUNS` with ``block_of(observer)``
    in the loop (:func:`~sftc.casestudy.run_configuration`'s ``in_loop``)."""
    from .configurations import run_configuration

    return run_configuration(name, gap=gap, seed=seed, in_loop=block_of)["signals"]


def c_block_check(results, *, gap="zero", seed=0, directory=None):
    """Rerun dual-sensor and triplex with the compiled C block as the loop's observer or
    bank (the plant stays the Python physical model) and add to each of their cases
    ``c_block_max_deviation`` (the largest absolute position difference against the Python loop, mm)
    and ``c_block_same_alarms`` (alarms and isolated sensor identical at every sample);
    both None without a C compiler. Returns one line for the report.

    Examples
    --------
    >>> c_block_check({})                  # nothing to rerun
    'C block: no dual-sensor or triplex results to rerun'
    """
    import tempfile

    from ..export import export_c
    from ..export.build import LoopBlock, compile_block, find_compiler

    names = [n for n in C_BLOCK_CONFIGS if results.get(n, {}).get("cases")]
    if not names:
        return "C block: no dual-sensor or triplex results to rerun"
    cc = find_compiler()
    for name in names:
        for case in results[name]["cases"]:
            case["c_block_max_deviation"] = case["c_block_same_alarms"] = None
    if cc is None:
        return ("C block: no C compiler (set CC or install cc); c_block_max_deviation "
                "recorded as null")
    directory = directory or tempfile.mkdtemp(prefix="sftc-c-block-")
    lines = []
    for name in names:
        def block_of(obj, name=name):
            exp = export_c(obj, directory, name=name.replace("-", "_"))
            return LoopBlock(obj, exp, compile_block(exp, cc=cc)[1])

        sig_c = _c_block_signals(name, block_of, gap, seed)
        sig = results[name]["signals"]
        for case in results[name]["cases"]:
            i = case["run"]
            case["c_block_max_deviation"] = float(np.max(np.abs(sig_c.position[i]
                                                                - sig.position[i])))
            case["c_block_same_alarms"] = bool(
                np.array_equal(sig_c.alarm[i], sig.alarm[i])
                and np.array_equal(sig_c.shat[i] != 0, sig.shat[i] != 0))
        dev = max(c["c_block_max_deviation"] for c in results[name]["cases"])
        same = all(c["c_block_same_alarms"] for c in results[name]["cases"])
        lines.append(f"{name} {dev:.3g} mm, same alarms {same}")
    return ("C block in the loop (compiled C observer/bank, Python plant), max position "
            "deviation from the Python loop: " + "; ".join(lines))


def main(args):
    """Run ``sftc reproduce`` (the whole case study); return the exit code.

    Examples
    --------
    The arguments come from the ``sftc`` parser (running it takes seconds):

    >>> from sftc.cli import build_parser
    >>> args = build_parser().parse_args(["reproduce", "--quick", "--configs", "paper"])
    >>> args.func is main, args.out, args.workers
    (True, 'sftc-reproduce', 2)
    """
    from .._validate import check_output_path
    from .configurations import run_case_study

    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    bad = [c for c in configs if c not in CONFIGURATIONS]
    if bad:
        raise SystemExit(f"sftc reproduce: unknown configuration(s) {', '.join(bad)}; "
                         f"choose from {', '.join(CONFIGURATIONS)}")
    try:  # unwritable outputs: a one-line error before any work
        check_output_path(args.out, "--out", directory=True)
        if args.json:
            check_output_path(args.json, "--json")
    except OSError as exc:
        raise SystemExit(f"sftc reproduce: {exc}") from None
    t0 = time.perf_counter()
    results = run_case_study(configs, gap=args.gap, seed=args.seed, workers=args.workers)
    elapsed = time.perf_counter() - t0
    implied, fault_max = paper_inconsistency()
    md = [
        "# sftc reproduce: the MMP case study",
        "",
        "e_ckmax and perf are eq (60) and (61) taken literally (e_ckmax goes negative when "
        "the response overshoots; the paper's percentages do not follow (61): the e_smax "
        f"they imply is {implied[0]:.2f} to {implied[1]:.2f} mm, while the largest fault "
        f"|s| of (58) in the four windows is {fault_max[0]:.2f} to {fault_max[1]:.2f} mm; "
        "see 'The evaluation' on the case-study page of the documentation). "
        "'max abs err' and 'rms err' are |y_r - x_true|, the meaningful tracking errors. "
        "fault_rejection = max|x_sftc - x_faultfree| / max|s| on [0.2, 15] s.",
    ]
    for name, res in results.items():
        md.append(f"\n- **{name}**: " + "; ".join(res["config"]["notes"])[:600])
    md.append(tables(results))
    md.append("\n" + c_block_check(results, gap=args.gap, seed=args.seed))
    th2 = None
    if getattr(args, "theorem2", True) and "dual-sensor" in results:
        from .theorem2 import theorem2_analysis, theorem2_markdown

        th2 = theorem2_analysis(results["dual-sensor"].get("signals"))
        md.append("\n" + theorem2_markdown(th2))
    md.append(f"\nSimulated in {time.perf_counter() - t0:.1f} s (case study {elapsed:.1f} s).")
    text = "\n".join(md)
    print(text)
    os.makedirs(args.out, exist_ok=True)
    if not args.quick:
        from ..plot import case_study_figures

        figs = []
        for name in ("paper", "dual-sensor"):
            if name in results:
                figs += case_study_figures(results[name], args.out, name.replace("-", "_"))
        text += "\n\n## Figures\n\n" + "\n".join(
            f"![{os.path.basename(f)}]({os.path.basename(f)})" for f in figs)
    with open(os.path.join(args.out, "report.md"), "w") as fh:
        fh.write(text + "\n")
    if args.json:
        doc = to_json(results)
        if th2 is not None:
            doc["theorem2"] = th2
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=2, default=float)
    return 0
