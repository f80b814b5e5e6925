"""The MMP case study: the paper's scenario on four configurations, with and without SFTC.

Configurations (:doc:`/casestudy`):

``paper``
    The paper's printed model A_k (with the input in the position row, B = [Ts K_v, 0,
    0]^T, K_v = 20; :ref:`casestudy-departures`), one position sensor, the paper's printed gain L1 through
    :func:`sftc.observer_from_gain` (not certified: F keeps the eigenvalue 1), the exact
    model and a known initial state. This is what the paper simulated.
``paper-mismatch``
    The physical actuator of :mod:`sftc.plants.mmp` simulated, the paper's observer and
    PID. The one-sensor observer runs open loop on a model that is not the plant.
``dual-sensor``
    The physical actuator with dual-redundant position sensors (common on safety-critical
    actuators), the paper's fault on sensor 0, sensor 1 healthy. The observer is designed
    and certified by :func:`sftc.design_uio` on a reduced linearisation of the physical
    model at x_p = 1.5 mm (see :func:`dual_sensor_model`).
``triplex``
    The physical actuator with three position sensors and 2 um noise; the paper's fault
    lands on a sensor drawn with the seed, which the bank of :mod:`sftc.triplex` isolates
    and compensates (:func:`sftc.isolability`: two sensors cannot be told apart, three
    can).

Units and conventions shared by all (departures from the paper, which gives none):

- position in mm (the paper's tables are in mm; the reference (57) is 0.5-2.5 mm);
- the controller output is the paper model's input u; on the physical plant it drives the
  pump at ``omega = K_u u`` with ``K_u = K_v A_h / (1000 D_p)`` (46.7 rad/s per unit), so
  that the loop gain matches the paper model's (piston speed K_v u mm/s) and the paper's
  PID gains apply unchanged;
- the disturbance: the paper's d_k = 0.0045 U[0,1) enters the paper model through
  Dd = [0 0 1]^T; on the physical plant it is applied as a force of 1000 d_k newtons
  (0 to 4.5 N, about 6 % of the Coulomb friction);
- the initial state is at rest on the reference, x_p = 1.5 mm, and the observer starts at
  the true (model) state with zero fault estimate, as in the paper;
- the threshold of (56) is :data:`THRESHOLD` (0.05 mm) and the switch is
  driven by the fault-sensitive residual ``y - C xhat`` (the literal residual (55) is
  blind for the paper's observer, see :mod:`sftc.detection`).
"""

import numbers
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import metrics
from ._validate import as_int
from .pid import PAPER_GAINS
from .scenario import PAPER_WINDOWS, paper_scenario
from .simulate import LinearPlant, simulate_closed_loop

__all__ = ["CONFIGURATIONS", "build_configuration", "run_configuration", "run_case_study",
           "PAPER_VALUES", "MMPPlant", "dual_sensor_model", "K_V", "DISTURBANCE_FORCE",
           "THRESHOLD", "position_estimate"]

K_V = 20.0
X0_MM = 1.5

#: Threshold k of (56) of the case study, in mm: above the drift of the open-loop paper
#: observer under the paper's disturbance over 15 s (about 0.04 mm), below the smallest
#: nonzero value of the fault (58) (0.25 mm). A property of this plant and scenario, not a
#: default for others (:func:`sftc.simulate_closed_loop` requires a threshold).
THRESHOLD = 0.05
DISTURBANCE_FORCE = 1000.0  # N per unit of the paper's d
#: Names of the case-study configurations, in the order of the documentation.
CONFIGURATIONS = ("paper", "paper-mismatch", "dual-sensor", "triplex")

#: The paper's Tables 2 and 3, as printed: e_ckmax [mm] and performance [%] per
#: window [0.2,5], [5,9], [0.2,9], [9,15].
PAPER_VALUES = {
    (False, False): {"e_ckmax": [1.194, 0.6074, 1.194, 0.7511], "performance": [20.67, 34.9, 27.79, 24.89]},
    (True, False): {"e_ckmax": [0.0194, 0.0149, 0.0194, 0.7515], "performance": [98.06, 98.51, 98.26, 24.50]},
    (False, True): {"e_ckmax": [1.1181, 0.7154, 1.1181, 1.1188], "performance": [25.46, 28.46, 26.96, -11.88]},
    (True, True): {"e_ckmax": [0.3961, 0.3003, 0.3961, 0.8654], "performance": [73.60, 69.97, 71.76, 13.46]},
}


class MMPPlant:
    """The physical MMP (:func:`sftc.plants.mmp.mmp_step`) as a batched closed-loop plant.

    Input: the paper model's u (pump speed ``omega = K_u u``); disturbance: the paper's d
    (force ``DISTURBANCE_FORCE * d``); outputs: ``nsensors`` position sensors in mm.

    Parameters
    ----------
    params : MMPParameters, optional
    nsensors : int
        Number of (redundant) position sensors.
    model : {"paper", "reduced"}
        Coordinates of the observer's model: the paper's (x [mm], v [mm/s], 0) in
        absolute terms, or the reduced linearisation's deviations (x [mm], v [mm/s],
        F_net [N]) from the operating point (see :func:`dual_sensor_model`).
    substeps : int
        Sub-steps of the physical integrator per 1-ms sample.

    Attributes
    ----------
    retries : int
        Sub-steps halved by the integrator's step-size control so far, over all
        runs and calls (see :func:`sftc.plants.mmp.mmp_step`).

    Examples
    --------
    >>> plant = MMPPlant(nsensors=2)
    >>> plant.nstates, plant.noutputs
    (4, 2)
    >>> x0 = plant.initial_state()[None]          # a batch of one run
    >>> plant.output(x0).round(3)
    array([[1.5, 1.5]])
    >>> plant.model_state(x0).round(3)
    array([[1.5, 0. , 0. ]])
    """

    def __init__(self, params=None, nsensors=1, model="paper", substeps=None):
        from .plants import mmp
        from .plants.mmp._parameters import _check_params

        self._mmp = mmp
        self.params = _check_params(params)
        self.substeps = _check_substeps(substeps) or mmp.DEFAULT_SUBSTEPS
        nsensors = as_int("nsensors", nsensors)
        self.retries = 0
        self._checked = None  # (params, substeps) whose options have been checked
        self.nstates = 4
        self.noutputs = int(nsensors)
        self.K_u = K_V * self.params.A_h / (1e3 * self.params.D_p)
        self.x_op, ueq = mmp.mmp_equilibrium(self.params, position=X0_MM * 1e-3)
        self.model = model
        if model == "paper":
            self.y_op = np.zeros(self.noutputs)
            self.u_op = 0.0
        elif model == "reduced":
            self.y_op = np.full(self.noutputs, X0_MM)
            self.u_op = float(ueq[0]) / self.K_u
        else:
            raise ValueError(f"model must be 'paper' or 'reduced'; found {model!r}")
        A_h, A_r = self.params.A_h, self.params.A_r
        # (x [mm], v [mm/s], F_net [N], P_sum [N]) from (x_p, v_p, P_h, P_r) in SI
        self.T = np.array([[1e3, 0, 0, 0], [0, 1e3, 0, 0], [0, 0, A_h, -A_r], [0, 0, A_r, A_h]])

    def initial_state(self):
        """Physical state (x_p, v_p, P_h, P_r) at rest at the operating point (SI units).

        Examples
        --------
        >>> plant = MMPPlant()
        >>> x0 = plant.initial_state()
        >>> x0.shape, round(float(x0[0]) * 1e3, 3), float(x0[1])
        ((4,), 1.5, 0.0)
        """
        return self.x_op.copy()

    def step(self, x, u, d):
        """Advance a batch of physical states by one 1-ms sample (u: paper input, d: disturbance).

        Examples
        --------
        >>> import numpy as np
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> x1 = plant.step(x0, np.zeros(1), np.zeros(1))
        >>> x1.shape, bool(np.allclose(x1[:, 0], x0[:, 0], atol=1e-6))
        ((1, 4), True)
        """
        mmp = self._mmp
        self._check_options()
        y, retries = mmp._stepping._step_batch(
            x, self.K_u * u, DISTURBANCE_FORCE * d, self.params, 1e-3, self.substeps,
            mmp.DEFAULT_METHOD, mmp.DEFAULT_MAX_HALVINGS)
        self.retries += int(retries.sum())
        return y

    def _check_options(self):
        # the options mmp_step checks, once per (params, substeps) in use
        if self._checked is None or self._checked[0] is not self.params \
                or self._checked[1] != self.substeps:
            self._mmp._parameters._check_params(self.params)
            self._mmp._stepping._check_step_options(1e-3, self.substeps,
                                                    self._mmp.DEFAULT_METHOD)
            self._checked = (self.params, self.substeps)

    def step_and_jacobian(self, x, u, d, backend="auto"):
        """:meth:`step` and its Jacobians in the state, ``J[i] = d x1[i] / d x[i]``.

        The tangent of the stepper's SDIRK2 sub-steps (those it took, halvings
        included): per stage ``dY = (I - g h J_f(Y))^-1 dc`` with ``J_f`` the
        Jacobian of the right-hand side at the converged stage by central differences
        of relative step 1e-6 (the Newton iteration's own matrix, forward differences
        of step sqrt(eps), would carry 1e-7 of rounding noise into the Jacobian). The
        compiled stepper and the numpy reference (``backend``, as for
        :func:`sftc.plants.mmp.mmp_step`) compute the same states (bitwise those of
        :meth:`step`) and the same Jacobians to the rounding of those differences
        (which amplify the backends' few-ulp differences by 1e6: 1e-10 relative per
        column typically, at most 1e-7 in the tests).

        Parameters
        ----------
        x : ndarray, shape (N, 4)
            Physical states.
        u, d : ndarray, shape (N,)
            The paper model's input and disturbance, as for :meth:`step`.
        backend : {"auto", "numba", "numpy"}

        Returns
        -------
        x1 : ndarray, shape (N, 4)
            The states one sample later (:meth:`step`'s).
        J : ndarray, shape (N, 4, 4)
            Their Jacobians with respect to x (SI units).

        Examples
        --------
        >>> import numpy as np
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> x1, J = plant.step_and_jacobian(x0, np.zeros(1), np.zeros(1))
        >>> bool(np.array_equal(x1, plant.step(x0, np.zeros(1), np.zeros(1))))
        True
        >>> J.shape, round(float(J[0, 0, 0]), 3), bool(0 < J[0, 0, 1] < 1e-3)
        ((1, 4, 4), 1.0, True)
        """
        mmp = self._mmp
        self._check_options()
        compiled = mmp._stepping._use_compiled(backend)
        x = mmp._physics._as_states(x)
        if x.ndim != 2:
            raise ValueError(f"x must have shape (N, 4); found shape {x.shape}")
        w = mmp._physics._as_inputs(self.K_u * np.asarray(u, float), "u", x)
        dd = mmp._physics._as_inputs(DISTURBANCE_FORCE * np.asarray(d, float), "d", x)
        y, J, retries = mmp._stepping._step_jacobian(
            np.ascontiguousarray(x), w, dd, self.params, 1e-3, self.substeps,
            mmp.DEFAULT_MAX_HALVINGS, compiled)
        self.retries += int(retries.sum())
        return y, J

    def output(self, x):
        """Readings of the ``nsensors`` position sensors in mm, shape (N, nsensors).

        Examples
        --------
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> plant.output(x0).round(3)
        array([[1.5, 1.5]])
        """
        return (x[:, :1] * 1e3).repeat(self.noutputs, axis=1)

    def position(self, x):
        """True piston position in mm, shape (N,).

        Examples
        --------
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> plant.position(x0).round(3)
        array([1.5])
        """
        return x[:, 0] * 1e3

    def model_state(self, x):
        """States in the observer model's coordinates (see ``model``), shape (N, 3).

        Examples
        --------
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> plant.model_state(x0).round(3)
        array([[1.5, 0. , 0. ]])
        >>> MMPPlant(model="reduced").model_state(x0).round(3)
        array([[0., 0., 0.]])
        """
        if self.model == "paper":
            return np.column_stack([x[:, 0] * 1e3, x[:, 1] * 1e3, np.zeros(len(x))])
        return ((x - self.x_op) @ self.T.T)[:, :3]


def dual_sensor_model(params=None):
    """Reduced linear model of the physical MMP for the dual-sensor observer.

    Linearisation (:func:`sftc.plants.mmp.linearize_mmp`, ZOH at 1 ms) at rest at
    x_p = 1.5 mm, in the coordinates (x [mm], v [mm/s], F_net = A_h P_h - A_r P_r [N],
    P_sum = A_r P_h + A_h P_r [N]). The P_sum mode (z = 0.99998) is nearly unobservable
    from position and its couplings into the other three rows are below 1e-4; placing it
    in a disk would need huge gains and a P with condition number ~1e7 (the SDP then
    fails), so it is truncated: the observer model is (x, v, F_net). Input: the paper's u
    (scaled by K_u); Dd: the force disturbance per unit of the paper's d.

    Returns
    -------
    (control.StateSpace, ndarray)
        The model with two position outputs, and Dd (3 x 1).

    Examples
    --------
    >>> sys, Dd = dual_sensor_model()
    >>> sys.nstates, sys.ninputs, sys.noutputs, sys.dt, Dd.shape
    (3, 1, 2, 0.001, (3, 1))
    """
    import control as ct

    from .plants import mmp

    plant = MMPPlant(params, nsensors=2, model="reduced")
    lin = mmp.linearize_mmp(plant.params, plant.x_op, plant.u_op * plant.K_u,
                            outputs=("position",))
    T = plant.T
    A = T @ np.asarray(lin.A) @ np.linalg.inv(T)
    B = T @ np.asarray(lin.B)
    A3, Bu, Bd = A[:3, :3], B[:3, :1] * plant.K_u, B[:3, 1:] * DISTURBANCE_FORCE
    C = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    sys = ct.ss(A3, Bu, C, 0, dt=1e-3, states=["x_mm", "v_mms", "F_N"], inputs=["u"],
                outputs=["y[0]", "y[1]"], name="mmp_reduced")
    return sys, Bd


@dataclass
class Configuration:
    """A plant, its observer and the facts about them that the report needs.

    Examples
    --------
    >>> cfg = build_configuration("paper")
    >>> isinstance(cfg, Configuration), cfg.name, isinstance(cfg.notes, list)
    (True, 'paper', True)
    """

    name: str
    plant: object
    observer: object
    Fs: np.ndarray
    certified: bool
    notes: list = field(default_factory=list)


DUAL_REGION = (0.5, 0.45)


def build_configuration(name, *, substeps=None):
    """Build one of :data:`CONFIGURATIONS`.

    Examples
    --------
    >>> cfg = build_configuration("paper")
    >>> cfg.name, cfg.Fs.shape, cfg.plant.initial
    ('paper', (1, 1), array([1.5, 0. , 0. ]))
    >>> cfg.certified                      # the paper's own gain is not certified
    False
    """
    import sftc
    from .plants import mmp

    _check_substeps(substeps)
    if name in ("paper", "paper-mismatch"):
        sys = mmp.mmp_paper_model(K_v=K_V)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            obs = sftc.observer_from_gain(sys, np.reshape(mmp.PAPER_L1, (4, 1)),
                                          region=sftc.Disk(0.1, 0.01))
        notes = [str(w.message) for w in caught]
        if name == "paper":
            plant = LinearPlant(sys, Dd=mmp.mmp_paper_disturbance_matrix())
            plant.initial = np.array([X0_MM, 0.0, 0.0])
        else:
            plant = MMPPlant(nsensors=1, model="paper", substeps=substeps)
            plant.initial = plant.initial_state()
        return Configuration(name, plant, obs, np.array([[1.0]]), obs.certificate.ok, notes)
    if name == "dual-sensor":
        sys, Dd = dual_sensor_model()
        obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], Dd=Dd, region=sftc.Disk(*DUAL_REGION))
        plant = MMPPlant(nsensors=2, model="reduced", substeps=substeps)
        plant.initial = plant.initial_state()
        iso = sftc.isolability(sys, Dd=Dd)
        return Configuration(name, plant, obs, np.array([[1.0], [0.0]]), obs.certificate.ok,
                             [str(obs.certificate), "isolability of its two sensors: "
                              + iso.advice])
    if name == "triplex":  # three sensors, an unknown faulty one: sftc.triplex
        from .triplex import build_triplex

        return build_triplex(substeps=substeps)
    raise ValueError(f"configuration must be one of {', '.join(map(repr, CONFIGURATIONS))}; "
                     f"found {name!r}")


def _check_substeps(substeps):
    """``substeps`` as None (the plant's default) or an int >= 1 (internal)."""
    if substeps is not None and (isinstance(substeps, bool) or not isinstance(
            substeps, numbers.Integral) or substeps < 1):
        raise ValueError("substeps must be None (the plant's default) or an int >= 1; "
                         f"found {substeps!r}")
    return None if substeps is None else int(substeps)


# runs of one batch: (sftc, disturbance, faulty)
RUNS = ((False, False, True), (True, False, True), (False, True, True), (True, True, True),
        (True, False, False), (True, True, False))


def run_configuration(name, *, gap="zero", seed=0, substeps=None):
    """Simulate one configuration: with/without SFTC, d = 0 / d, plus fault-free runs.

    Returns a dict with the configuration, the batch signals and per-case results.

    Examples
    --------
    The ``paper`` configuration (a linear plant; about 0.1 s with numba):

    >>> res = run_configuration("paper")
    >>> res["signals"].position.shape             # 6 runs of 15 s at 1 ms
    (6, 15001)
    >>> [(c["sftc"], c["disturbance"]) for c in res["cases"]]
    [(False, False), (True, False), (False, True), (True, True)]
    """
    if name == "triplex":
        from .triplex import run_triplex

        return run_triplex(gap=gap, seed=seed, substeps=substeps)
    cfg = build_configuration(name, substeps=substeps)
    sc_d = paper_scenario(disturbance=True, gap=gap, seed=seed)
    t = sc_d.timepts
    ref = sc_d.reference()
    s = sc_d.fault()
    d = sc_d.disturbance_signal()
    q = cfg.Fs.shape[1]
    fault = np.stack([s[None, :] if faulty else np.zeros((q, t.size)) for _, _, faulty in RUNS])
    dist = np.stack([d if dd else np.zeros_like(d) for _, dd, _ in RUNS])
    sig = simulate_closed_loop(
        cfg.plant, cfg.observer, PAPER_GAINS, timepts=t, reference=ref, fault=fault,
        Fs=cfg.Fs, disturbance=dist, sftc=[on for on, _, _ in RUNS], threshold=THRESHOLD,
        initial_state=cfg.plant.initial)
    cases = []
    for i, (on, dd, faulty) in enumerate(RUNS):
        if not faulty:
            continue
        free = RUNS.index((True, dd, False))
        wins = metrics.window_metrics(t, ref, sig.position[i], sig.feedback[i], s,
                                      sig.shat[i, 0], PAPER_WINDOWS)
        rej = metrics.fault_rejection(t, sig.position[i], sig.position[free], s, t0=0.2)
        mask = metrics.window_mask(t, 0.2, 15.0)
        rmse = float(np.sqrt(np.mean((sig.shat[i, 0, mask] - s[mask]) ** 2)))
        cases.append({
            "config": name, "disturbance": dd, "sftc": on, "certified": bool(cfg.certified),
            "windows": [{k: w[k] for k in ("t0", "t1", "e_ckmax", "performance",
                                            "max_abs_error", "rms_error")} for w in wins],
            "fault_rejection": float(rej), "fault_estimate_rmse": rmse,
            "run": i,
        })
    return {"config": cfg, "signals": sig, "cases": cases, "timepts": t, "fault": s,
            "reference": ref, "position_estimate": position_estimate(cfg, sig)}


def position_estimate(cfg, sig):
    """The observer's estimate of the position in absolute coordinates, (N, T), mm.

    The observers of the physical configurations work in deviations from the operating
    point (``xhat`` of the model); the fault-free measurement they predict,
    ``C xhat + y_op`` of sensor 0, is the absolute position estimate.

    Examples
    --------
    >>> res = run_configuration("paper")
    >>> est = res["position_estimate"]
    >>> est.shape, bool(abs(est[1, 0] - res["signals"].position[1, 0]) < 1e-9)
    ((6, 15001), True)
    """
    C0 = np.asarray(cfg.observer.plant_C, float)[0]
    y_op = np.asarray(getattr(cfg.plant, "y_op", np.zeros(1)), float).reshape(-1)
    return np.einsum("j,njt->nt", C0, sig.xhat) + float(y_op[0])


def _run_worker(args):
    name, gap, seed, substeps = args
    res = run_configuration(name, gap=gap, seed=seed, substeps=substeps)
    res["config"] = {"name": res["config"].name, "certified": res["config"].certified,
                     "notes": res["config"].notes,
                     "certificate": _certificates(res["config"].observer)}
    return res


def _certificates(observer):
    members = getattr(observer, "members", None)  # a UIOBank: one certificate a member
    if members is None:
        return observer.certificate.as_dict()
    return {f"member[{i}]": m.certificate.as_dict() for i, m in enumerate(members)}


def run_case_study(configs=CONFIGURATIONS, *, gap="zero", seed=0, substeps=None,
                   workers=None):
    """Run every configuration (the physical ones in parallel processes when
    ``workers`` > 1). Returns ``{name: result}`` with picklable results.

    Examples
    --------
    The ``paper`` configuration only (the physical ones take seconds):

    >>> res = run_case_study(("paper",))
    >>> list(res), res["paper"]["config"]["name"], len(res["paper"]["cases"])
    (['paper'], 'paper', 4)
    """
    if isinstance(configs, (str, bytes)) or not hasattr(configs, "__iter__"):
        raise TypeError("configs must be a sequence of configuration names; found "
                        f"{type(configs).__name__}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(
            workers, numbers.Integral) or workers < 1):
        raise ValueError(f"workers must be None or an int >= 1; found {workers!r}")
    _check_substeps(substeps)
    jobs = [(c, gap, seed, substeps) for c in configs]
    if workers and workers > 1 and len(jobs) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as ex:
            results = list(ex.map(_run_worker, jobs))
    else:
        results = [_run_worker(j) for j in jobs]
    return {c: r for c, r in zip(configs, results)}
