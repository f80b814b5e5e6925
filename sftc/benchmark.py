"""``sftc benchmark``: UIO against EKF/UKF and no compensation, on a fault campaign.

Runs a :class:`sftc.campaign.Campaign` (configurations x estimators x faults x seeds),
prints a Markdown table (per configuration, estimator and fault: mean +- std of each
metric, the false-alarm rate pooled over the runs with its 95 % Clopper-Pearson interval,
runs, failures) and the estimators' compute cost per step, writes the per-run
results (``results.csv``) and plots (``fault_rmse.png``, ``detection_delay.png``,
``trajectories.png``, and with the ``uio-bank`` estimator ``roc.png``, the ROC of the
bank's test, :func:`bank_roc`) to ``--out``, and optionally the JSON summary to ``--json``.
With ``--configs triplex --estimators uio-bank none`` the output adds a table of the
isolation metrics (:func:`sftc.campaign.isolation_run_metrics`).

The default campaign is the one of ``docs/results/benchmark.md``: both configurations
(``dual-sensor``, ``paper``), the six estimators (``uio``, ``ekf``, ``ukf``, ``ekf-nl``,
``ukf-nl``, ``none``), the seven faults of the library,
100 seeds, 4-s scenarios with the paper's disturbance and 2 um measurement noise.
Execution: in-process by default, ``--workers N`` processes, or ``--dask ADDRESS``
(``--dask local`` starts a ``distributed.LocalCluster``); the numbers are the same. The
worker processes of ``--workers`` and ``--dask local`` run numba's kernels on one thread
each (the workers share the cores already).

Durable campaigns: ``--campaign FILE.toml`` reads the campaign from a file
(:func:`sftc.campaign.load_campaign`; it replaces ``--runs``, ``--faults``, ``--estimators``,
``--configs``, ``--t-final``, ``--noise``, ``--batch-size`` and ``--kalman``); ``--results FILE``
streams every finished run to a JSON Lines file (:mod:`sftc.results`);
``--resume`` continues such a file after a crash, running only what is missing;
``--run-timeout S`` records runs over budget as timed out
(:func:`sftc.campaign.run_campaign`).

Exit status: 0 when every run completed; 1 when some run failed or timed out (after
everything is written, with the count on stderr); 2 for invalid options, an invalid
campaign (:class:`sftc.campaign.Campaign` checks every field before the first run) or
an output path (``--out``, ``--json``, ``--results``) that cannot be written, with a
one-line message and before any work.
"""

import argparse
import json
import os
import sys
import time

__all__ = ["register", "main", "DEFAULTS", "campaign_from_args", "write_plots",
           "example_runs", "plot_trajectories", "cost_table", "bank_roc", "plot_roc",
           "write_roc"]

#: the default campaign of ``sftc benchmark`` (and of docs/results/benchmark.md)
DEFAULTS = {
    "runs": 100,
    "configs": "dual-sensor,paper",
    "faults": "paper,bias,ramp,intermittent,stuck_at,gain,noise_burst",
    "estimators": "uio,ekf,ukf,ekf-nl,ukf-nl,none",
    "kalman": "batched",
    "t_final": 4.0,
    "noise": 0.002,
    "batch_size": 200,
}


def _names(values):
    out = []
    for v in values if isinstance(values, (list, tuple)) else [values]:
        out += [x.strip() for x in str(v).split(",") if x.strip()]
    return out


def register(subparsers):
    """Add the ``benchmark`` subcommand to sftc's subparsers.

    Examples
    --------
    >>> import argparse
    >>> parser = argparse.ArgumentParser(prog="sftc")
    >>> _ = register(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["benchmark", "--runs", "2", "--faults", "bias"])
    >>> args.command, args.runs, args.faults, args.func is main
    ('benchmark', 2, ['bias'], True)
    """
    p = subparsers.add_parser(
        "benchmark", help="compare the UIO with EKF/UKF baselines and no compensation on a "
        "fault campaign (Monte Carlo); Markdown table, plots, CSV/JSON",
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--runs", type=int, default=None, metavar="N",
                   help=f"seeds per fault (default {DEFAULTS['runs']})")
    p.add_argument("--faults", nargs="+", default=None, metavar="FAULT",
                   help=f"fault kinds, comma- or space-separated (default {DEFAULTS['faults']})")
    p.add_argument("--estimators", nargs="+", default=None,
                   metavar="EST", help=f"estimators (default {DEFAULTS['estimators']})")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1, metavar="N",
                       help="worker processes (default 1: in-process)")
    where.add_argument("--dask", metavar="ADDRESS|local",
                       help="run on a Dask scheduler at ADDRESS, or on a local cluster")
    p.add_argument("--json", metavar="FILE", help="write the summary and every run as JSON")
    p.add_argument("--out", metavar="DIR", default="sftc-benchmark",
                   help="directory for results.csv and the plots (default ./sftc-benchmark)")
    durable = p.add_argument_group("durable campaigns")
    durable.add_argument("--campaign", metavar="FILE.toml",
                         help="read the campaign from a TOML file (replaces --runs, "
                         "--faults, --estimators and the campaign parameters)")
    durable.add_argument("--results", metavar="FILE",
                         help="append every finished run to this JSON Lines file "
                         "(fsync'ed per task)")
    durable.add_argument("--resume", action="store_true",
                         help="continue --results FILE: skip the runs it holds")
    durable.add_argument("--run-timeout", type=float, default=None, metavar="S",
                         help="time budget per run in s (per task: S x its seeds, checked "
                         "between steps); runs over it are recorded as timed out")
    extra = p.add_argument_group("campaign parameters")
    extra.add_argument("--configs", default=None,
                       help=f"configurations (default {DEFAULTS['configs']})")
    extra.add_argument("--t-final", type=float, default=None, metavar="S",
                       help=f"length of each run in s (default {DEFAULTS['t_final']})")
    extra.add_argument("--noise", type=float, default=None, metavar="STD",
                       help=f"measurement noise std, mm (default {DEFAULTS['noise']})")
    extra.add_argument("--batch-size", type=int, default=None, metavar="B",
                       help="runs per task, simulated in lock-step (default "
                       f"{DEFAULTS['batch_size']})")
    extra.add_argument("--kalman", choices=("batched", "filterpy"), default=None,
                       help="Kalman baselines as sftc's batched equations or as filterpy's "
                       f"own objects, one per run (same metrics; default {DEFAULTS['kalman']})")
    extra.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.set_defaults(func=main)
    return p


#: options that describe the campaign (replaced by ``--campaign FILE``)
_CAMPAIGN_OPTIONS = {"runs": "--runs", "faults": "--faults", "estimators": "--estimators",
                     "configs": "--configs", "t_final": "--t-final", "noise": "--noise",
                     "batch_size": "--batch-size", "kalman": "--kalman"}


def campaign_from_args(args):
    """The :class:`~sftc.campaign.Campaign` of parsed arguments.

    From ``--campaign FILE`` (:func:`sftc.campaign.load_campaign`) when given,
    else from the campaign options, :data:`DEFAULTS` for those not given.

    Examples
    --------
    >>> from sftc.cli import build_parser
    >>> args = build_parser().parse_args(["benchmark", "--runs", "2", "--faults", "bias",
    ...                                   "--t-final", "0.3"])
    >>> c = campaign_from_args(args)
    >>> c.seeds, c.t_final, [f.name for f in c.faults]
    ((0, 1), 0.3, ['bias'])
    """
    from .campaign import Campaign

    given = [opt for name, opt in _CAMPAIGN_OPTIONS.items()
             if getattr(args, name, None) is not None]
    if getattr(args, "campaign", None):
        if given:
            raise ValueError(f"--campaign FILE describes the whole campaign; it cannot be "
                             f"combined with {', '.join(given)}")
        from .campaign import load_campaign

        return load_campaign(args.campaign)
    opt = {name: DEFAULTS[name] if getattr(args, name, None) is None else getattr(args, name)
           for name in _CAMPAIGN_OPTIONS}
    if opt["runs"] < 1:
        raise ValueError(f"--runs must be a positive int; found {opt['runs']}")
    return Campaign(configs=tuple(_names(opt["configs"])),
                    estimators=tuple(_names(opt["estimators"])),
                    faults=tuple(_names(opt["faults"])), seeds=tuple(range(opt["runs"])),
                    t_final=opt["t_final"], measurement_noise=opt["noise"],
                    batch_size=opt["batch_size"], kalman=opt["kalman"])


#: the batch of the cost table (:func:`cost_table`): a fixed size, so that tables of
#: campaigns batched differently compare
COST_BATCH = 100


def cost_table(campaign, steps=2000, batch=COST_BATCH):
    """Markdown table of each estimator's cost per step.

    Alone (N = 1) and per run in a batch of ``batch`` runs (default
    :data:`COST_BATCH`, whatever the campaign's ``batch_size``).

    Returns ``(markdown, {config: {estimator: {"N=1": us, "N=<batch>": us}}})``.

    Examples
    --------
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
    ...              seeds=1, t_final=0.3)
    >>> md, cost = cost_table(c, steps=20, batch=2)
    >>> sorted(cost["paper"]["uio"]), cost["paper"]["uio"]["N=1"] > 0
    (['N=1', 'N=2'], True)
    """
    from ._validate import as_int
    from .campaign import configuration, estimator_cost, make_estimator

    rows, data = [], {}
    N = as_int("batch", batch)
    for c in campaign.configs:
        cfg = configuration(c, campaign.substeps)
        data[c] = {}
        for e in campaign.estimators:
            try:
                est = make_estimator(e, cfg, campaign)
                if est is None:
                    continue
                one = estimator_cost(est, N=1, steps=steps)
                many = estimator_cost(est, N=N, steps=max(steps // N, 20))
            except Exception as exc:  # reported in the table, not fatal
                rows.append(f"| {c} | {e} | failed: {type(exc).__name__}: {exc} | - |")
                continue
            data[c][e] = {"N=1": one, f"N={N}": many}
            rows.append(f"| {c} | {e} | {one:.2f} | {many:.3f} |")
    if not rows:
        return "", data
    md = ["| config | estimator | us/step, one run | us/step per run, batch of "
          f"{N} |", "|---|---|---|---|"] + rows
    for c, d in data.items():
        if "uio" in d:
            for e in ("ekf", "ukf", "ekf-nl", "ukf-nl"):
                if e in d:
                    md.append(f"\n{c}: {e} / uio = {d[e]['N=1'] / d['uio']['N=1']:.1f}x "
                              f"alone, {d[e][f'N={N}'] / d['uio'][f'N={N}']:.0f}x batched")
    return "\n".join(md), data


def _one_numba_thread():
    """Run numba's parallel kernels on one thread in this process (when numba is there;
    internal).

    The initializer of the worker processes of ``sftc benchmark --workers N`` and of
    ``--dask local``: the workers already share the cores, and a parallel kernel in each
    (the MMP stepper's, from :data:`sftc.plants.mmp._kernels.PARALLEL_MIN_RUNS` rows: the
    ``ukf-nl`` filter model's sigma points) would put more threads than cores on them,
    whose barrier waits make it slower than the serial kernel.
    """
    try:
        import numba
    except ImportError:
        return
    numba.set_num_threads(1)


def _executor(args):
    """(executor, closer) for the parsed arguments (internal)."""
    if args.dask:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            from .exceptions import BackendUnavailableError

            raise BackendUnavailableError("--dask needs dask.distributed; install it with: "
                                          "pip install 'sftc[dask]'") from None
        if args.dask == "local":
            cluster = LocalCluster(n_workers=args.workers if args.workers > 1 else None,
                                   threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
            client.run(_one_numba_thread)
        else:
            cluster, client = None, Client(args.dask)

        def close():
            client.close()
            if cluster is not None:
                cluster.close()
        return client.get_executor(), close
    if args.workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        ex = ProcessPoolExecutor(max_workers=args.workers, initializer=_one_numba_thread)
        return ex, ex.shutdown
    return None, lambda: None


_COLORS = {"uio": "C0", "ekf": "C1", "ukf": "C2", "none": "C7"}


def example_runs(campaign, example_seed=0):
    """The runs of the trajectories figure (:func:`plot_trajectories`).

    Every configuration and estimator on the fault ``paper`` (else the campaign's
    first), seed ``example_seed``: ``[(config, estimator, fault, seed), ...]``, for
    ``keep_signals`` of :func:`sftc.campaign.run_campaign`.

    Examples
    --------
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("paper",), estimators=("uio", "none"),
    ...              faults=("bias", "paper"), seeds=2)
    >>> example_runs(c)
    [('paper', 'uio', 'paper', 0), ('paper', 'none', 'paper', 0)]
    """
    faults = [f.name for f in campaign.faults]
    fault = "paper" if "paper" in faults else faults[0]
    return [(c, e, fault, example_seed) for c in campaign.configs
            for e in campaign.estimators]


def _example_signals(results, campaign, run):
    """The signals of one example run: those the campaign kept
    (``results.signals``), else the run simulated again (:func:`sftc.campaign.simulate_run`).
    Adds ``faulty``, the sensor whose fault estimate is drawn (triplex; else 0)."""
    kept = getattr(results, "signals", {}).get(run)
    if kept is not None:
        row = next((r for r in results
                    if (r["config"], r["estimator"], r["fault"], r["seed"]) == run), {})
        faulty = row.get("faulty_sensor")
        ok = isinstance(faulty, (int, float)) and faulty == faulty  # not NaN
        return dict(kept, faulty=int(faulty) if ok else 0)
    from .campaign import simulate_run

    out = simulate_run(campaign, *run)
    sig = out["signals"]
    return {"timepts": out["timepts"], "reference": sig.reference[0],
            "position": sig.position[0], "shat": sig.shat[0],
            "true_fault": out["true_fault"], "faulty": out["metrics"].get("faulty_sensor", 0)}


def plot_trajectories(results, campaign, example_seed=0):
    """The figure of example trajectories (:func:`example_runs`); returns it.

    Per configuration, the fault estimate of every estimator against the true fault
    (top) and the true position of every loop against the reference (bottom). The runs
    are those the campaign kept (``keep_signals`` of
    :func:`sftc.campaign.run_campaign`), as it simulated them; a run it did not keep is
    simulated again (:func:`sftc.campaign.simulate_run`, the same run).

    Examples
    --------
    >>> from sftc.campaign import Campaign, run_campaign
    >>> c = Campaign(configs=("paper",), estimators=("uio", "none"), faults=("bias",),
    ...              seeds=1, t_final=0.3, measurement_noise=0.0)
    >>> res = run_campaign(c, progress=False, keep_signals=example_runs(c))
    >>> fig = plot_trajectories(res, c)
    >>> [len(ax.get_lines()) for ax in fig.axes]  # true fault + uio; reference + 2 loops
    [2, 3]
    """
    from .exceptions import require

    mpl = require("matplotlib", "plot")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    colors = _COLORS
    runs = example_runs(campaign, example_seed)
    fault = runs[0][2]
    fig, axes = plt.subplots(2, len(campaign.configs), squeeze=False, sharex=True,
                             figsize=(6.5 * len(campaign.configs), 6))
    for col, cfg in enumerate(campaign.configs):
        ax_s, ax_x = axes[0, col], axes[1, col]
        for e in campaign.estimators:
            try:
                run = _example_signals(results, campaign, (cfg, e, fault, example_seed))
            except Exception as exc:  # an example that fails is reported, not fatal
                ax_s.text(0.02, 0.9, f"{e}: {exc}", transform=ax_s.transAxes, fontsize=7)
                continue
            t = run["timepts"]
            if e == campaign.estimators[0]:
                ax_s.plot(t, run["true_fault"][0], "k", lw=2, alpha=0.4, label="true fault")
                ax_x.plot(t, run["reference"], "k", lw=2, alpha=0.4, label="reference")
            if e != "none":  # on triplex: the estimate on the faulty sensor
                ax_s.plot(t, run["shat"][run["faulty"]], color=colors.get(e, "C3"), lw=0.8,
                          label=e)
            ax_x.plot(t, run["position"], color=colors.get(e, "C3"), lw=0.8,
                      label=f"{e}" if e != "none" else "no compensation")
        ax_s.set_title(f"{cfg}: fault '{fault}', seed {example_seed}")
        ax_s.set_ylabel("fault estimate [mm]")
        ax_x.set_ylabel("true position [mm]")
        ax_x.set_xlabel("t [s]")
        for ax in (ax_s, ax_x):
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7, loc="upper left")
    return fig


def _boxes(ax, data, positions, colors, width=0.7):
    """Box plots of ``data`` (a list of samples) at ``positions`` on ``ax`` (internal).

    Those of ``ax.boxplot(data, positions=positions, widths=width, patch_artist=True,
    flierprops={"markersize": 2})`` with the box faces in ``colors`` at alpha 0.6: its
    statistics (:func:`matplotlib.cbook.boxplot_stats`, whiskers at 1.5 IQR), its
    styles (rcParams ``boxplot.*``) and x range, drawn as one collection per kind (boxes,
    whiskers and caps, medians, fliers) instead of six artists per box: with 70 boxes
    a figure, the artists' creation and drawing were most of the plots' time. A sample
    without a finite value draws no box (as ``boxplot`` draws NaN lines).
    """
    import matplotlib as mpl
    import numpy as np
    from matplotlib import cbook
    from matplotlib.collections import LineCollection, PolyCollection

    rc = mpl.rcParams
    boxes, faces, whiskers, medians, fx, fy = [], [], [], [], [], []
    for st, x, c in zip(cbook.boxplot_stats(data), positions, colors):
        if not np.isfinite(st["med"]):
            continue
        lo, hi, cap = x - width / 2, x + width / 2, width / 4  # caps: half the box
        boxes.append([(lo, st["q1"]), (hi, st["q1"]), (hi, st["q3"]), (lo, st["q3"])])
        faces.append(c)
        whiskers += [[(x, st["q1"]), (x, st["whislo"])], [(x, st["q3"]), (x, st["whishi"])],
                     [(x - cap, st["whislo"]), (x + cap, st["whislo"])],
                     [(x - cap, st["whishi"]), (x + cap, st["whishi"])]]
        medians.append([(lo, st["med"]), (hi, st["med"])])
        fx += [x] * len(st["fliers"])
        fy += list(st["fliers"])
    z = mpl.lines.Line2D.zorder  # boxplot's: boxes at the lines' zorder, the rest above
    ax.add_collection(PolyCollection(
        boxes, facecolors=faces, edgecolors=rc["boxplot.boxprops.color"],
        linewidths=rc["boxplot.boxprops.linewidth"], alpha=0.6, zorder=z))
    ax.add_collection(LineCollection(
        whiskers, colors=rc["boxplot.whiskerprops.color"],
        linewidths=rc["boxplot.whiskerprops.linewidth"], zorder=z + 0.1))
    ax.add_collection(LineCollection(
        medians, colors=rc["boxplot.medianprops.color"],
        linewidths=rc["boxplot.medianprops.linewidth"], zorder=z + 0.1))
    ax.plot(fx, fy, linestyle="none", marker=rc["boxplot.flierprops.marker"],
            markersize=2, markerfacecolor=rc["boxplot.flierprops.markerfacecolor"],
            markeredgecolor=rc["boxplot.flierprops.markeredgecolor"], zorder=z + 0.1)
    ax.set_xlim(min(positions) - 0.5, max(positions) + 0.5)  # boxplot's x range
    ax.autoscale_view(scalex=False)


def write_plots(results, campaign, outdir, example_seed=0):
    """Box plots of fault RMSE and delay; example trajectories.

    Writes ``fault_rmse.png``, ``detection_delay.png`` and ``trajectories.png``
    (:func:`plot_trajectories`: from the signals the campaign kept, ``keep_signals=``
    :func:`example_runs`, else simulated again) to ``outdir`` (and ``roc.png``,
    :func:`write_roc`, when the campaign runs ``uio-bank``) and returns their paths.

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign, run_campaign
    >>> c = Campaign(configs=("paper",), estimators=("uio",), faults=("bias",),
    ...              seeds=1, t_final=0.3, measurement_noise=0.0)
    >>> paths = write_plots(run_campaign(c, progress=False), c, tempfile.mkdtemp())
    >>> [os.path.basename(p) for p in paths]
    ['fault_rmse.png', 'detection_delay.png', 'trajectories.png']
    """
    from .exceptions import require

    mpl = require("matplotlib", "plot")
    mpl.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    os.makedirs(outdir, exist_ok=True)
    ests = [e for e in campaign.estimators if e != "none"]
    faults = [f.name for f in campaign.faults]
    colors = _COLORS
    paths = []
    # the box plots compare estimators; a campaign of the plant alone ("none") has no
    # fault estimate and no detection to draw, only the trajectories
    for metric, label, scale, name in (
            ("fault_rmse", "fault-estimate RMSE [mm]", 1.0, "fault_rmse.png"),
            ("detection_delay", "detection delay [ms]", 1e3, "detection_delay.png"))[
                :2 if ests else 0]:
        nbox = len(faults) * (len(ests) + 1)
        fig, axes = plt.subplots(len(campaign.configs), 1, squeeze=False,
                                 figsize=(min(13.0, 3.0 + 0.4 * nbox),
                                          3.4 * len(campaign.configs)))
        by = {}  # (config, estimator, fault) -> the finite values of its ok runs
        for r in results:
            if r["status"] == "ok" and np.isfinite(r[metric]):
                by.setdefault((r["config"], r["estimator"], r["fault"]), []).append(
                    r[metric] * scale)
        for ax, cfg in zip(axes[:, 0], campaign.configs):
            data, pos, cols = [], [], []
            for i, f in enumerate(faults):
                for j, e in enumerate(ests):
                    data.append(by.get((cfg, e, f)) or [np.nan])
                    pos.append(i * (len(ests) + 1) + j)
                    cols.append(colors.get(e, "C3"))
            _boxes(ax, data, pos, cols)
            centers = [i * (len(ests) + 1) + (len(ests) - 1) / 2 for i in range(len(faults))]
            ax.set_xticks(centers, faults, fontsize=8)
            if metric == "detection_delay":  # many detections within the first sample
                ax.set_yscale("symlog", linthresh=1.0)
            else:
                ax.set_yscale("log")
            ax.set_ylabel(label)
            ax.set_title(f"{cfg}: {label} per run ({len(campaign.seeds)} seeds)")
            handles = [plt.Rectangle((0, 0), 1, 1, color=colors.get(e, "C3"), alpha=0.6)
                       for e in ests]
            ax.legend(handles, ests, loc="upper right", fontsize=8)
            ax.grid(True, which="both", axis="y", alpha=0.3)
        path = os.path.join(outdir, name)
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)

    fig = plot_trajectories(results, campaign, example_seed)
    path = os.path.join(outdir, "trajectories.png")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    paths.append(path)
    if "uio-bank" in campaign.estimators:
        paths.append(write_roc(campaign, os.path.join(outdir, "roc.png")))
    return paths


def write_roc(campaign, path, *, config="triplex", fault=None, horizon=0.1):
    """Write the ROC figure of a campaign's ``uio-bank`` runs (:func:`bank_roc`); return
    ``path``. The runs are re-simulated (:func:`sftc.campaign.bank_records`): the same
    runs as the results, their recorded test statistics over thresholds.

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("triplex",), estimators=("uio-bank",), faults=("bias",),
    ...              seeds=2, t_final=1.0)
    >>> os.path.basename(write_roc(c, os.path.join(tempfile.mkdtemp(), "roc.png")))
    'roc.png'
    """
    from .campaign import bank_records
    from .exceptions import require
    from .casestudy.triplex import FALSE_ALARM

    mpl = require("matplotlib", "plot")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    fault = campaign.faults[0].name if fault is None else fault
    import numpy as np

    rec = bank_records(campaign, config, fault)
    # the whole span of the recorded scores: from every sample alarming to none
    lo, hi = max(float(rec["score"].min()), 1e-12), float(rec["score"].max()) * 1.01
    curve = bank_roc(rec, horizon=horizon, grace=campaign.grace,
                     factors=np.geomspace(lo * 0.99, hi, 400))
    fig, ax = plt.subplots(figsize=(6, 4.2))
    plot_roc(curve, ax, target=FALSE_ALARM,
             label=f"chi2 bank, fault '{fault}', detection within {horizon * 1e3:g} ms")
    ax.set_title(f"{config}: ROC of the UIO bank ({len(rec['seeds'])} seeds, "
                 f"{campaign.t_final:g}-s runs)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def bank_roc(records, *, horizon=0.1, grace=0.1, burn_in=0.2, factors=None):
    """ROC of the bank's test from one set of runs (:func:`sftc.campaign.bank_records`).

    Over threshold factors c (the bank alarms when its score ``max_i g_i / h_i``
    exceeds c; c = 1 is the configured test): the false-alarm rate, the share of the
    fault-free samples (after ``burn_in``, outside the fault intervals and ``grace``
    after each) with an alarm, against the detection probability, the share of the
    runs with an alarm within ``horizon`` s after the first onset
    (:func:`sftc.residual_tests.roc`). Both come from the same runs.

    Returns
    -------
    dict
        ``false_alarm``, ``detection``, ``factors`` (K,), and ``at_one``: the point of
        the configured test (c = 1).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(1000) * 1e-3
    >>> rng = np.random.default_rng(0)
    >>> score = rng.random((3, 1000)); score[:, 500:600] += 2.0
    >>> rec = {"timepts": t, "score": score, "intervals": [[(0.5, 0.6)]] * 3}
    >>> curve = bank_roc(rec, factors=[0.5, 3.5])
    >>> curve["detection"].tolist(), curve["false_alarm"].round(1).tolist()
    ([1.0, 0.0], [0.5, 0.0])
    """
    import numpy as np

    from .residual_tests import roc

    t, score = np.asarray(records["timepts"], float), np.asarray(records["score"], float)
    free, fault = [], []
    nh = max(int(round(horizon / float(t[1] - t[0]))), 1)
    for k, ivs in enumerate(records["intervals"]):
        on = t < t[0] + burn_in
        for a, b in ivs:
            on |= (t >= a) & (t < b + grace)
        free.append(score[k, ~on])
        if ivs:
            i0 = int(np.searchsorted(t, ivs[0][0] - 1e-12))
            win = score[k, i0:i0 + nh]
            if win.size == nh:
                fault.append(win)
    if not fault:
        raise ValueError("records must hold runs with a fault onset at least horizon "
                         f"= {horizon:g} s before the end; found none")
    free = np.concatenate(free)[None, :]
    fault = np.stack(fault)
    curve = roc(free, fault, factors)
    one = roc(free, fault, [1.0])
    curve["at_one"] = (float(one["false_alarm"][0]), float(one["detection"][0]))
    return curve


def plot_roc(curve, ax=None, *, label=None, target=None):
    """Plot a ROC (:func:`bank_roc`): detection probability against false-alarm rate.

    The configured test (c = 1) is marked; ``target`` draws its false-alarm target.
    Returns the axes.

    Examples
    --------
    >>> import numpy as np
    >>> ax = plot_roc({"false_alarm": np.array([1.0, 1e-3, 0.0]),
    ...                "detection": np.array([1.0, 0.9, 0.0]), "at_one": (1e-3, 0.9)},
    ...               target=1e-3)
    >>> ax.get_xlabel()
    'false-alarm rate per sample (fault-free samples)'
    """
    from .exceptions import require

    mpl = require("matplotlib", "plot")
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 4))
    fa, det = curve["false_alarm"], curve["detection"]
    ax.step(fa, det, where="post", label=label or "bank test over thresholds")
    if "at_one" in curve:
        ax.plot(*curve["at_one"], "o", color="C3", label="configured threshold (c = 1)")
    if target is not None:
        ax.axvline(target, color="k", ls=":", lw=1, label=f"target {target:g}")
    ax.set_xscale("symlog", linthresh=1e-4)
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("false-alarm rate per sample (fault-free samples)")
    ax.set_ylabel("detection probability")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    del mpl
    return ax


def main(args):
    """Run ``sftc benchmark``; return the exit code.

    Examples
    --------
    The arguments come from the ``sftc`` parser (running a campaign takes a while):

    >>> from sftc.cli import build_parser
    >>> args = build_parser().parse_args(["benchmark", "--runs", "1", "--faults", "bias"])
    >>> args.func is main
    True
    """
    import math

    from .campaign import isolation_table, run_campaign
    from ._validate import check_output_path

    try:  # everything is checked before any work: a one-line error, exit status 2
        campaign = campaign_from_args(args)
        if args.resume and not args.results:
            raise ValueError("--resume needs --results FILE")
        if args.run_timeout is not None and not (math.isfinite(args.run_timeout)
                                                 and args.run_timeout > 0):
            raise ValueError(f"--run-timeout must be a finite positive number of seconds; "
                             f"found {args.run_timeout}")
        if args.workers < 1:
            raise ValueError(f"--workers must be a positive int; found {args.workers}")
        check_output_path(args.out, "--out", directory=True)
        if args.json:
            check_output_path(args.json, "--json")
        if args.results:  # refuse an unusable file before starting any worker
            from .results import check_results

            check_output_path(args.results, "--results")
            check_results(args.results, campaign, resume=args.resume)
    except (TypeError, ValueError, OSError) as exc:
        print(f"sftc benchmark: {exc}", file=sys.stderr)
        return 2
    executor, close = _executor(args)
    t0 = time.perf_counter()
    try:
        # the example runs of the plots are kept as simulated, not simulated again
        keep = () if args.no_plots else set(example_runs(campaign)) & set(campaign.runs())
        results = run_campaign(campaign, executor=executor, results=args.results,
                               resume=args.resume, run_timeout=args.run_timeout,
                               keep_signals=keep)
    finally:
        close()
    wall = time.perf_counter() - t0
    n_fail = len(results.failures())
    cost_md, cost = cost_table(campaign)
    where = (f"Dask ({args.dask})" if args.dask else
             f"{args.workers} processes" if args.workers > 1 else "in-process")
    lines = [
        f"# sftc benchmark: {len(results)} runs ({n_fail} failed) in {wall:.1f} s, {where}",
        "",
        f"Configurations {', '.join(campaign.configs)}; {len(campaign.seeds)} seeds per "
        f"fault; {campaign.t_final:g}-s scenarios at dt = {campaign.dt:g} s; "
        f"disturbance {'on' if campaign.disturbance else 'off'} "
        f"(a = {campaign.disturbance_amplitude:g}); measurement noise std "
        f"{campaign.measurement_noise:g} mm; threshold {campaign.threshold:g} mm; "
        f"fault rate for the Kalman tuning {campaign.fault_rate:g} mm/s; "
        f"campaign key of the first fault {campaign.key(campaign.faults[0].name)}.",
        "",
        results.markdown(),
        "",
        "mean ± std over the successful runs; detection delay over the runs with a "
        "detection; false alarms: alarm time per second of fault-free time (excluding "
        f"{campaign.grace:g} s after each fault interval), pooled over the runs, with "
        "its 95 % Clopper-Pearson interval (samples taken as independent: too narrow "
        "where alarms cluster); missed: runs with a fault "
        "interval without any alarm; us/step: estimator time per run per step inside "
        f"the campaign's batches of up to {campaign.batch_size} runs.",
    ]
    iso_md = isolation_table(results.summary())
    if iso_md:
        lines += ["", "## Isolation of the faulty sensor (uio-bank)", "", iso_md, "",
                  "mean ± std over the successful runs (false alarms: pooled, with the "
                  "95 % Clopper-Pearson interval); isolated correctly: runs whose "
                  "hypothesis named most often (among the samples naming one) while the "
                  "fault is nonzero is the faulty sensor; isolation accuracy: share of "
                  "the samples with a nonzero fault, after the onset, naming the faulty "
                  "sensor; time to isolate: from the "
                  "onset to the first sample naming it; false alarms: the bank's alarms "
                  "on the fault-free samples after the first 0.2 s, against the bank's "
                  "false-alarm probability per sample (target)."]
    if cost_md:
        lines += ["", "## Estimator cost per step (estimator alone)", "", cost_md]
    for r in results.failures()[:20]:
        lines.append(f"\nfailed: {r['config']} {r['estimator']} {r['fault']} seed "
                     f"{r['seed']}: {r['error']}")
    text = "\n".join(lines)
    print(text)
    os.makedirs(args.out, exist_ok=True)
    results.to_csv(os.path.join(args.out, "results.csv"))
    if not args.no_plots:
        try:
            for path in write_plots(results, campaign, args.out):
                print(f"wrote {path}")
        except ImportError as exc:
            print(f"sftc benchmark: no plots ({exc})", file=sys.stderr)
    with open(os.path.join(args.out, "benchmark.md"), "w") as fh:
        fh.write(text + "\n")
    if args.json:
        results.to_json(args.json, extra={"wall_s": wall, "executor": where,
                                          "estimator_cost_us": cost})
    if n_fail:  # after writing everything: the count, and a non-zero exit status
        n_timeout = sum(r.get("status") == "timeout" for r in results)
        print(f"sftc benchmark: {n_fail} of {len(results)} runs did not complete "
              f"({n_fail - n_timeout} failed, {n_timeout} timed out); the results are "
              f"written in {args.out}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    parser = argparse.ArgumentParser(prog="sftc")
    register(parser.add_subparsers(dest="command"))
    ns = parser.parse_args(["benchmark"] + sys.argv[1:])
    sys.exit(ns.func(ns))
