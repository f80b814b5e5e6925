"""The ``triplex`` case-study configuration: isolate an unknown faulty sensor, compensate it.

The physical MMP (:class:`sftc.plants.mmp.MMPPlant`) with three position sensors, each
with white measurement noise of :data:`NOISE_STD` (2 um). The paper's fault (58) lands on
one sensor drawn with the seed -- the one the PID feeds back, so that the fault matters to
the loop -- and neither the observers nor the compensation are told which. A
:class:`sftc.UIOBank` of three certified UIOs (one per sensor, each designed like the
dual-sensor observer on the reduced linearisation, :func:`sftc.casestudy.dual_sensor_model`,
region D(0.5, 0.45)) runs the chi2 test at a bank false-alarm rate of
:data:`FALSE_ALARM` per sample on the noise model; the closed loop subtracts the
isolated hypothesis' fault estimate (56).

The chi2 test, not CUSUM or GLR: on the physical plant the members' residuals carry the
model error of the linearisation during fast motion and the paper's disturbance, whose
mean is not zero (0.00225); the sequential tests accumulate these small biases into
alarms, the per-sample test does not (the fault, 0.25 mm and more, is over 100 noise std).

Why three sensors: :func:`sftc.isolability` says of the dual-sensor configuration that its
two sensors cannot be told apart for constant faults (a bias on one equals a position
offset -- the integrator of A -- plus an opposite bias on the other), and that three can.
"""

import numpy as np

from .._validate import check_substeps

__all__ = ["NOISE_STD", "FALSE_ALARM", "triplex_model", "build_triplex", "run_triplex"]

#: Measurement noise of each position sensor, mm (white, Gaussian).
NOISE_STD = 2e-3
#: Bank-level false-alarm probability per sample of the chi2 test.
FALSE_ALARM = 1e-3
#: Goals of the configuration.
GOALS = {"fault_rejection": 0.05, "time_to_isolate": 0.1}


def triplex_model(params=None):
    """The reduced linear model of :func:`sftc.casestudy.dual_sensor_model` with three
    position outputs; returns ``(sys, Dd)``.

    Examples
    --------
    >>> sys, Dd = triplex_model()
    >>> sys.noutputs, Dd.shape
    (3, (3, 1))
    """
    import control as ct

    from .models import dual_sensor_model

    sys2, Dd = dual_sensor_model(params)
    sys = ct.ss(sys2.A, sys2.B, np.repeat(np.asarray(sys2.C)[:1], 3, axis=0), 0,
                dt=sys2.dt, states=sys2.state_labels, inputs=sys2.input_labels,
                outputs=["y[0]", "y[1]", "y[2]"], name="mmp_reduced_triplex")
    return sys, Dd


def build_triplex(*, substeps=None):
    """The triplex configuration (a ``sftc.casestudy.Configuration`` whose ``observer``
    is the configured bank).

    Examples
    --------
    >>> cfg = build_triplex()
    >>> cfg.name, cfg.observer.nmembers, cfg.certified
    ('triplex', 3, True)
    """
    from ..bank import design_uio_bank
    from ..regions import Disk
    from .models import DUAL_REGION, Configuration, MMPPlant

    check_substeps(substeps)
    sys, Dd = triplex_model()
    bank = design_uio_bank(sys, Dd=Dd, region=Disk(*DUAL_REGION))
    bank.configure(noise_cov=NOISE_STD ** 2, false_alarm=FALSE_ALARM, test="chi2")
    plant = MMPPlant(nsensors=3, model="reduced", substeps=substeps)
    plant.initial = plant.initial_state()
    certified = all(m.certificate.ok for m in bank.members)
    notes = [f"isolability: {bank.report.advice}", bank.note_,
             f"noise {NOISE_STD * 1e3:g} um per sensor"]
    # the fault matrix campaigns apply (sensor 0, the PID's default feedback);
    # run_triplex draws the faulty sensor with the seed instead
    return Configuration("triplex", plant, bank, np.eye(3)[:, [0]], certified, notes)


def run_triplex(*, gap="zero", seed=0, substeps=None):
    """Simulate the triplex configuration (the runs ``sftc.casestudy.RUNS``).

    Returns the dict of :func:`sftc.casestudy.run_configuration`; the cases carry in
    addition ``faulty_sensor``, ``isolated_correctly``, ``time_to_isolate`` (s after the
    onset of (58)), ``isolation_accuracy`` (share of the faulty samples isolated
    correctly), ``wrong_isolation``, the measured ``false_alarm_rate`` of the bank on the
    fault-free run (after 0.2 s) next to ``false_alarm_target``, and ``goals``.

    Examples
    --------
    Takes about a minute (six 15-s runs of the physical plant with the bank):

    >>> res = run_triplex()                                  # doctest: +SKIP
    >>> [c["isolated_correctly"] for c in res["cases"]]      # doctest: +SKIP
    [True, True, True, True]
    """
    from .. import metrics
    from ..metrics import PAPER_WINDOWS, isolation_metrics
    from ..pid import PAPER_GAINS
    from ..simulate import simulate_closed_loop
    from .models import RUNS
    from .scenario import paper_scenario

    cfg = build_triplex(substeps=substeps)
    bank = cfg.observer
    sc = paper_scenario(disturbance=True, gap=gap, seed=seed)
    t, ref, s, d = sc.timepts, sc.reference(), sc.fault(), sc.disturbance_signal()
    rng = np.random.default_rng(seed)
    faulty = int(rng.integers(3))
    noise = NOISE_STD * rng.standard_normal((len(RUNS), 3, t.size))
    Fs = np.eye(3)[:, [faulty]]
    cfg.notes.insert(0, f"fault (58) on sensor {faulty} (drawn with seed {seed}), the "
                        "one the PID feeds back; the bank is not told")
    fault = np.stack([s[None] if faulty_run else np.zeros((1, t.size))
                      for _, _, faulty_run in RUNS])
    dist = np.stack([d if dd else np.zeros_like(d) for _, dd, _ in RUNS])
    sig = simulate_closed_loop(
        cfg.plant, bank, PAPER_GAINS, timepts=t, reference=ref, fault=fault, Fs=Fs,
        disturbance=dist, noise=noise, sftc=[on for on, _, _ in RUNS], threshold=0.0,
        feedback=faulty, initial_state=cfg.plant.initial)
    # the loop's decisions: the bank's fault estimate is nonzero exactly on the isolated
    # sensor (zero while none is isolated)
    nz = np.abs(sig.shat) > 0
    isolated = np.where(nz.any(axis=1), np.argmax(nz, axis=1), -1)
    onset = float(t[np.flatnonzero(s)[0]])
    late = t >= 0.2
    fa = {k: float(np.mean(_bank_alarms(bank, sig, k, cfg.plant)[late]))
          for k, (_, _, faulty_run) in enumerate(RUNS) if not faulty_run}
    cases = []
    for i, (on, dd, faulty_run) in enumerate(RUNS):
        if not faulty_run:
            continue
        free = RUNS.index((True, dd, False))
        shat = sig.shat[i, faulty]
        wins = metrics.window_metrics(t, ref, sig.position[i], sig.feedback[i], s, shat,
                                      PAPER_WINDOWS)
        rej = metrics.fault_rejection(t, sig.position[i], sig.position[free], s, t0=0.2)
        mask = metrics.window_mask(t, 0.2, 15.0)
        rmse = float(np.sqrt(np.mean((shat[mask] - s[mask]) ** 2)))
        iso = isolation_metrics(t, isolated[i], s, faulty, onset)
        case = {
            "config": "triplex", "disturbance": dd, "sftc": on, "certified": cfg.certified,
            "windows": [{k: w[k] for k in ("t0", "t1", "e_ckmax", "performance",
                                            "max_abs_error", "rms_error")} for w in wins],
            "fault_rejection": float(rej), "fault_estimate_rmse": rmse, "run": i,
            **iso, "false_alarm_rate": fa[free], "false_alarm_target": FALSE_ALARM,
            # a hypothesis named on the fault-free run
            "false_isolation_rate": float(np.mean(isolated[free][late] >= 0)),
        }
        if on:
            case["goals"] = {"fault_rejection": GOALS["fault_rejection"],
                             "time_to_isolate": GOALS["time_to_isolate"],
                             "met": bool(rej <= GOALS["fault_rejection"]
                                         and iso["time_to_isolate"] <= GOALS["time_to_isolate"])}
        cases.append(case)
    return {"config": cfg, "signals": sig, "cases": cases, "timepts": t, "fault": s,
            "reference": ref, "faulty_sensor": faulty}


def _bank_alarms(bank, sig, run, plant):
    """The bank's alarms over one recorded run (its test re-run on the loop's record)."""
    y = sig.measured[run] - np.asarray(plant.y_op)[:, None]
    u = (sig.control[run] - plant.u_op)[None]
    return bank.isolate(y, u, noise_cov=NOISE_STD ** 2, false_alarm=FALSE_ALARM,
                        test="chi2").alarm
