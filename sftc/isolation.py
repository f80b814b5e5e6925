"""Sensor fault isolation: isolability diagnosis and a bank of certified UIOs.

Generalised observer scheme: for hypotheses :math:`F_{s,1}, \\dots, F_{s,h}` (p x q_i
each; by default one per sensor, :math:`F_{s,i} = e_i`) the bank holds one certified UIO
(19) per hypothesis, member i designed by :func:`sftc.design_uio` with ``Fs = Fs_i``. Its
residual (55) :math:`r_i = y - \\bar C_i\\hat{\\bar x}_i` is decoupled *exactly* from every
fault of hypothesis i (any signal, not only constants: :math:`(I - \\bar C_i H_i)F_{s,i} = 0`
and :math:`L_i F_{s,i} = 0`, see :mod:`sftc.residual_tests`), and responds to the others.
Fault on hypothesis j: member j stays quiet, the others fire. The decision per sample:

- ``alarm``: some member's test statistic is above its threshold;
- ``isolated = j`` when member j is the *only* quiet one; while the alarm stays on and the
  last isolated member stays the least inconsistent one (smallest statistic over
  threshold), the decision is held; otherwise -1 (none).

The isolated hypothesis' fault estimate :math:`F_{s,j}\\hat s_j` is what the closed loop
subtracts from y (the compensation (56) with the isolated Fs).

Isolability (:func:`isolability`) is a property of the plant and the hypotheses, derived
from structure: member i's residual settles to zero under a constant fault :math:`F_{s,j}f`
iff that measurement offset is what the plant could show in steady state with the same
known input, together with some constant fault of hypothesis i, i.e. iff

.. math::

    F_{s,j} f \\in \\mathrm{range}\\,[C X_1,\\; F_{s,i}], \\qquad
    X_1 = \\{\\delta x : (A - I)\\delta x + D_d\\delta d = 0\\},

the steady offsets of the state (along modes of A at z = 1, or held by a constant
disturbance). This is the rank drop of the Rosenbrock matrix of the fault-j-to-residual-i
transfer at z = 1, i.e. an invariant zero at 1 (a zero DC gain). For a designed bank the
DC gains :math:`T_i(1)F_{s,j}`, :math:`T_i(z) = I - \\bar C_i(zI - F_i)^{-1}(L_{1,i} + zH_i)`,
give the same matrix (:meth:`UIOBank.dc_gains`).

Two identical sensors on an integrating state: a bias b on sensor 1 reads as the state
having moved by b plus a bias -b on sensor 0, so the constant faults cannot be told apart.
With three, a bias on one sensor makes it disagree with the two others, which no common
state offset explains: isolable.
"""

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from ._validate import as_matrix, check_choice, positive_scalar
from .descriptor import _check_sys, check_Dd
from .exceptions import InfeasibleDesignError, NotFittedError, UIODesignError, \
    UIOExistenceError
from . import residual_tests as rt

__all__ = ["isolability", "IsolabilityReport", "design_uio_bank", "UIOBank",
           "IsolationResult", "decide"]


def check_hypotheses(Fs_list, p):
    """Validate ``Fs_list`` (default one hypothesis per sensor); return p x q_i arrays."""
    if Fs_list is None:
        return [np.eye(p)[:, [j]] for j in range(p)]
    if isinstance(Fs_list, np.ndarray) and Fs_list.ndim == 2:
        raise TypeError("Fs_list must be a list of p x q_i matrices (one per hypothesis); "
                        f"found a single {Fs_list.shape[0]} x {Fs_list.shape[1]} array "
                        "(wrap it in a list)")
    try:
        items = list(Fs_list)
    except TypeError:
        raise TypeError("Fs_list must be a list of p x q_i matrices; found "
                        f"{type(Fs_list).__name__}") from None
    if not items:
        raise ValueError("Fs_list must hold at least one hypothesis; found an empty list")
    out = []
    for i, Fs in enumerate(items):
        F = as_matrix(f"Fs_list[{i}]", Fs)
        if F.shape[0] != p:
            raise ValueError(f"Fs_list[{i}] must have p = {p} rows (one per measurement); "
                             f"found {F.shape[0]} x {F.shape[1]}")
        if F.shape[1] > p:
            raise ValueError(f"Fs_list[{i}] must have q_i <= p = {p} columns; found "
                             f"q_i = {F.shape[1]}")
        if np.linalg.matrix_rank(F) < F.shape[1]:
            raise ValueError(f"Fs_list[{i}] must have full column rank {F.shape[1]}; found "
                             f"rank {np.linalg.matrix_rank(F)}")
        out.append(F)
    return out


def _null(M, rtol):
    if M.size == 0:
        return np.zeros((M.shape[1], M.shape[1] if M.shape[0] == 0 else 0))
    U, s, Vt = np.linalg.svd(M)
    tol = rtol * max(1.0, s[0] if s.size else 0.0)
    rank = int(np.sum(s > tol))
    return Vt[rank:].T


def _rank(M, tol):
    if M.size == 0:
        return 0
    return int(np.sum(np.linalg.svd(M, compute_uv=False) > tol))


def _fmt(v):
    return np.array2string(np.asarray(v), precision=4, suppress_small=True)


@dataclass
class IsolabilityReport:
    """Which sensor-fault hypotheses a UIO bank can tell apart for constant faults.

    Attributes
    ----------
    isolable : bool
        Every pair of hypotheses can be told apart in steady state.
    matrix : ndarray of bool
        h x h. Entry (i, j): the residual of the observer decoupled from hypothesis i settles to
        a nonzero value under every nonzero constant fault of hypothesis j (diagonal:
        False, decoupled).
    not_isolable : list of dict
        One entry per ordered pair (i, j), i != j, with ``matrix[i, j]`` False: keys
        ``pair`` (i, j), ``reason`` (words), ``fault`` (a fault of hypothesis j that member
        i does not see in steady state, in sensor coordinates), ``state_offset`` (the
        plant offset that explains it) and ``disturbance``.
    advice : str
        What to do (which sensor to add), in plain words.
    hypotheses : list of ndarray
        The Fs_i.
    steady_offsets : ndarray
        Basis of the steady state offsets ``X_1`` (n x r): modes of A at z = 1 (or held by
        a constant disturbance).
    sensors_on_offsets : list of int
        The sensors that see those offsets.

    Examples
    --------
    >>> import control as ct, sftc
    >>> A = [[1.0, 0.001], [0.0, 0.9]]
    >>> rep = sftc.isolability(ct.ss(A, [[0], [1]], [[1, 0]] * 3, 0, dt=1e-3))
    >>> rep.isolable, int(rep.matrix.sum())
    (True, 6)
    """

    isolable: bool
    matrix: np.ndarray
    not_isolable: list
    advice: str
    hypotheses: list
    steady_offsets: np.ndarray
    sensors_on_offsets: list = field(default_factory=list)

    def __str__(self):
        lines = [f"isolability: {'ISOLABLE' if self.isolable else 'NOT ISOLABLE'} "
                 f"({len(self.hypotheses)} hypotheses, constant faults)"]
        for item in self.not_isolable:
            lines.append(f"  {item['pair']}: {item['reason']}")
        lines.append("  advice: " + self.advice)
        return "\n".join(lines)


def isolability(sys, Fs_list=None, Dd=None, *, tol=1e-6):
    """Diagnose which sensor-fault hypotheses can be isolated (constant faults).

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time plant (17).
    Fs_list : list of array_like, optional
        Hypotheses, each p x q_i (q_i <= p, full column rank); default one per sensor,
        ``Fs_i = e_i``.
    Dd : array_like, optional
        Disturbance matrix n x d: a constant disturbance can hold the state at an offset
        and so help a fault hide.
    tol : float
        Relative rank tolerance. A mode of A within about ``tol * ||A - I||`` of z = 1
        counts as at 1: its time constant exceeds ~1/tol samples, longer than any
        practical horizon (the reduced MMP model's position mode is at 1 - 2e-7).

    Returns
    -------
    IsolabilityReport

    Raises
    ------
    ValueError, TypeError
        A hypothesis with q_i > p, the wrong number of rows, rank deficient; a bad sys.

    Notes
    -----
    Structural, no simulation. With :math:`X_1` a basis of the steady offsets
    :math:`\\{\\delta x: \\exists\\,\\delta d,\\ (A - I)\\delta x + D_d\\delta d = 0\\}`, member i
    responds in steady state to every constant fault of hypothesis j iff

    .. math::

        \\mathrm{rank}\\,[C X_1,\\ F_{s,i},\\ F_{s,j}] = \\mathrm{rank}\\,[C X_1,\\ F_{s,i}] + q_j,

    i.e. z = 1 is not an invariant zero of the transfer from fault j to residual i. The
    pair (i, j) is isolable iff this holds both ways. (The UIO's residual obeys
    :math:`r_i = T_i(z)(v + F_{s,j} f)`; a constant measurement offset produces no steady
    residual exactly when a constant plant offset and a constant fault of hypothesis i
    explain it -- for a stable member with H = G_bar Fs^+.)

    Examples
    --------
    Two identical position sensors on an integrating plant are not isolable for constant
    biases, three are:

    >>> import control as ct, sftc
    >>> A = [[1.0, 0.001], [0.0, 0.9]]           # position integrates velocity
    >>> two = ct.ss(A, [[0], [1]], [[1, 0], [1, 0]], 0, dt=1e-3)
    >>> rep = sftc.isolability(two)
    >>> rep.isolable, rep.matrix.tolist()
    (False, [[False, False], [False, False]])
    >>> rep.not_isolable[0]["reason"][:60]
    'a constant fault [0. 1.] of hypothesis 1 reads as the fault '
    >>> sftc.isolability(ct.ss(A, [[0], [1]], [[1, 0]] * 3, 0, dt=1e-3)).isolable
    True
    """
    sys = _check_sys(sys)
    A = np.asarray(sys.A, float)
    C = np.asarray(sys.C, float)
    n, p = A.shape[0], C.shape[0]
    tol = positive_scalar("tol", tol)
    hyps = check_hypotheses(Fs_list, p)
    Dd = check_Dd(Dd, n)
    K = np.hstack([A - np.eye(n), Dd])
    Nk = _null(K, tol)
    X1 = Nk[:n]
    d1 = Nk[n:]
    M1 = C @ X1
    scale = max(1.0, np.linalg.norm(C, 2))
    atol = tol * scale * 10
    h = len(hyps)
    matrix = np.zeros((h, h), bool)
    items = []
    for i, Fi in enumerate(hyps):
        base = np.hstack([M1, Fi])
        r0 = _rank(base, atol)
        for j, Fj in enumerate(hyps):
            if i == j:
                continue
            full = _rank(np.hstack([base, Fj]), atol)
            matrix[i, j] = full - r0 == Fj.shape[1]
            if matrix[i, j]:
                continue
            # a fault of j that member i explains: M1 a + Fi b = Fj c; prefer the
            # explanation by the modes of A at 1 alone (no disturbance) when it suffices
            Xa = _null(A - np.eye(n), tol)
            use_a = _rank(np.hstack([C @ Xa, Fi, Fj]), atol) - _rank(
                np.hstack([C @ Xa, Fi]), atol) < Fj.shape[1]
            Xs, ds = (Xa, np.zeros((Dd.shape[1], Xa.shape[1]))) if use_a else (X1, d1)
            Ms = C @ Xs
            ns = _null(np.hstack([Ms, Fi, -Fj]), tol)
            sol = ns[:, -1]
            r = Ms.shape[1]
            a, b, c = sol[:r], sol[r:r + Fi.shape[1]], sol[r + Fi.shape[1]:]
            f = Fj @ c
            k = np.argmax(np.abs(f))
            s = 1.0 / f[k] if f[k] != 0 else 1.0
            f, a, b = f * s, a * s, b * s
            dx, dd = Xs @ a, ds @ a if ds.size else np.zeros(0)
            M1a = Ms
            fi = Fi @ b
            if np.linalg.norm(M1a @ a) > atol:
                held = (f", held by a constant disturbance {_fmt(dd)}"
                        if dd.size and np.linalg.norm(dd) > atol else
                        ", a mode of A at z = 1")
                reason = (f"a constant fault {_fmt(f)} of hypothesis {j} reads as the fault "
                          f"{_fmt(fi)} of hypothesis {i} plus a steady offset "
                          f"{_fmt(dx)} of the plant state{held}: member {i}'s residual "
                          "settles to zero")
            else:
                reason = (f"the fault directions overlap: the fault {_fmt(f)} of hypothesis "
                          f"{j} is a fault of hypothesis {i}")
            items.append({"pair": (i, j), "reason": reason, "fault": f, "state_offset": dx,
                          "disturbance": dd})
    isolable = bool(all(matrix[i, j] for i in range(h) for j in range(h) if i != j))
    seen = [k for k in range(p) if M1.shape[1] and np.linalg.norm(M1[k]) > atol]
    advice = _advice(isolable, items, X1, seen, p)
    if h == 1:
        advice = ("A single hypothesis: there is nothing to tell apart (isolation needs "
                  "two or more; the default is one per sensor).")
    blind = [i for i, F in enumerate(hyps) if F.shape[1] == p]
    if blind:
        advice += (f" Hypotheses {blind} cover every sensor (q_i = p): their observers have "
                   "no fault-free measurement, their residuals are identically zero, and "
                   "design_uio refuses them.")
    return IsolabilityReport(isolable, matrix, items, advice, hyps, X1, seen)


def _advice(isolable, items, X1, seen, p):
    if isolable:
        return ("Isolable: for every pair of hypotheses, each one's observer sees the "
                "other's constant faults in steady state.")
    offset = [it for it in items if np.linalg.norm(it["state_offset"]) > 0]
    txt = "Not isolable for constant faults. "
    if offset:
        txt += (f"The plant can sit at a steady offset {_fmt(offset[0]['state_offset'])} "
                "(a mode of A at z = 1, e.g. an integrator, or one held by a constant "
                f"disturbance) that sensors {seen} see: a constant bias on one of them equals "
                "that offset plus an opposite bias on another, so the observers cannot say "
                "which sensor failed. ")
        if len(seen) == 2:
            txt += ("Add a third sensor of the same quantity (then a bias on one disagrees "
                    "with the two others, which no common offset explains), or a sensor of "
                    "a state whose steady value the known input fixes.")
        else:
            txt += ("Add a sensor that sees this offset independently of the faulty "
                    "ones (with three sensors of one quantity, a biased one disagrees with "
                    "the two others), or a sensor of a state whose steady value the known "
                    "input fixes.")
    overlap = [it for it in items if np.linalg.norm(it["state_offset"]) == 0]
    if overlap:
        txt += (" Some hypotheses share fault directions "
                f"({', '.join(str(it['pair']) for it in overlap)}): a fault of one is a "
                "fault of the other; merge them or make their Fs independent.")
    return txt


# ----------------------------------------------------------------------------- bank
@dataclass
class IsolationResult:
    """Per-sample detection and isolation over a record (see :meth:`UIOBank.isolate`).

    Attributes
    ----------
    timepts : ndarray, shape (T,)
    alarm : ndarray of bool, shape (T,)
        Some member's statistic above its threshold.
    isolated : ndarray of int, shape (T,)
        Index of the isolated hypothesis, -1 for none.
    statistics : ndarray
        The members' test statistics, h x T.
    thresholds : ndarray
        One per member (h).
    fault_estimate : ndarray, shape (p, T)
        ``Fs_j shat_j`` of the isolated hypothesis j (sensor coordinates), NaN where none.
    shat : list of ndarray
        Every member's fault estimate (q_i, T).
    residuals : ndarray
        The members' residuals (55), h x p x T.
    test : str
    false_alarm : float or None
    calibration : sftc.residual_tests.Calibration or None
        Set when the thresholds were calibrated by simulation.
    note : str
        How the thresholds were set.

    Examples
    --------
    >>> res = IsolationResult(np.arange(3.0), np.array([False, True, True]),
    ...                       np.array([-1, -1, 2]), np.zeros((3, 3)), np.ones(3),
    ...                       np.zeros((3, 3)), [], np.zeros((3, 3, 3)), "chi2", 1e-3)
    >>> res.first_alarm(), res.time_to_isolate(2, t0=0.5)
    (1.0, 1.5)
    """

    timepts: np.ndarray
    alarm: np.ndarray
    isolated: np.ndarray
    statistics: np.ndarray
    thresholds: np.ndarray
    fault_estimate: np.ndarray
    shat: list
    residuals: np.ndarray
    test: str
    false_alarm: float
    calibration: object = None
    note: str = ""

    def first_alarm(self, t0=None):
        """Time of the first alarm at or after ``t0`` (NaN if none).

        Examples
        --------
        >>> res = IsolationResult(np.arange(3.0), np.array([True, False, True]),
        ...                       np.array([-1, -1, 2]), None, None, None, [], None, "chi2",
        ...                       1e-3)
        >>> res.first_alarm(), res.first_alarm(t0=1.0)
        (0.0, 2.0)
        """
        mask = self.alarm if t0 is None else self.alarm & (self.timepts >= _time("t0", t0))
        idx = np.flatnonzero(mask)
        return float(self.timepts[idx[0]]) if idx.size else float("nan")

    def time_to_isolate(self, hypothesis, t0=0.0):
        """Seconds from ``t0`` to the first sample isolating ``hypothesis`` (NaN if never).

        Examples
        --------
        >>> res = IsolationResult(np.arange(3.0), np.ones(3, bool), np.array([1, 0, 0]),
        ...                       None, None, None, [], None, "chi2", 1e-3)
        >>> res.time_to_isolate(0, t0=0.5)
        0.5
        """
        h = None if self.thresholds is None else np.size(self.thresholds)
        if isinstance(hypothesis, bool) or not isinstance(hypothesis, numbers.Integral) \
                or hypothesis < 0 or (h is not None and hypothesis >= h):
            raise ValueError(f"hypothesis must be a member index, an int in "
                             f"[0, {'h' if h is None else h - 1}]; found {hypothesis!r}")
        t0 = _time("t0", t0)
        idx = np.flatnonzero((self.isolated == hypothesis) & (self.timepts >= t0))
        return float(self.timepts[idx[0]] - t0) if idx.size else float("nan")


def _member_thresholds(threshold, h):
    """``threshold`` as one value per member (a scalar is shared), else an error."""
    try:
        thr = np.asarray(threshold, float)
    except (TypeError, ValueError):
        raise TypeError("threshold must be a number or one number per member; found "
                        f"{type(threshold).__name__}") from None
    if thr.ndim > 1 or (thr.ndim == 1 and thr.shape[0] not in (1, h)):
        raise ValueError(f"threshold must be a number or one per member ({h}); found "
                         f"shape {thr.shape}")
    return np.broadcast_to(thr, (h,)).copy()


def _time(name, value):
    """``value`` as a finite float (a time in s), else an error naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a time in s (a real number); found "
                        f"{type(value).__name__}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite; found {value}")
    return float(value)


def decide(score, prev):
    """Bank decision at one sample: score (N, h), prev (N,) int -> (alarm, isolated).

    ``score`` is each member's statistic over its threshold (a member fires when its
    score exceeds 1). ``isolated = j`` when j is the only quiet member; while the alarm
    stays on, the last decision is held as long as that member stays the least
    inconsistent one (smallest score; on the physical plant model error can make every
    member fire during fast motion); -1 otherwise.

    Examples
    --------
    >>> score = np.array([[0.5, 2.0, 3.0],      # only member 0 quiet: hypothesis 0
    ...                   [0.5, 0.2, 3.0],      # two quiet: none
    ...                   [1.5, 1.2, 3.0]])     # all fire, 1 held as the least inconsistent
    >>> decide(score, np.array([-1, -1, 1]))
    (array([ True,  True,  True]), array([ 0, -1,  1]))
    """
    fires = score > 1.0
    alarm = fires.any(axis=1)
    quiet = ~fires
    unique = alarm & (quiet.sum(axis=1) == 1)
    idx = np.argmax(quiet, axis=1)
    held = alarm & (prev >= 0) & (np.argmin(score, axis=1) == prev)
    return alarm, np.where(unique, idx, np.where(held, prev, -1))


class UIOBank:
    """A bank of certified UIOs, one per sensor-fault hypothesis (generalised scheme).

    Built by :func:`design_uio_bank`. Implements the batch interface of
    :func:`sftc.simulate_closed_loop`, so that the closed loop compensates the isolated
    hypothesis: for the simulator the bank's fault matrix is ``I_p`` and its fault
    estimate is ``Fs_j shat_j`` of the isolated hypothesis j (zero while none is
    isolated), so ``y_c = y - Fs_j shat_j``. Configure its test first
    (:meth:`configure`), and run the loop with ``threshold=0`` so that the bank's test
    alone switches the compensation.

    Attributes
    ----------
    members : list of UnknownInputObserver
        Member i is decoupled from hypothesis i.
    Fs_list : list of ndarray
    report : IsolabilityReport
    detector_ : object
        Set by :meth:`configure` (the test used in the closed loop).

    Examples
    --------
    >>> import control as ct, numpy as np, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1)
    >>> bank = sftc.design_uio_bank(sys, region=sftc.Disk(0.0, 0.5))
    >>> bank
    UIOBank(3 members, noutputs=3, isolable=True, all certified)
    >>> y = np.zeros((3, 200)); y[2, 100:] += 1.0     # sensor 2 biased from k = 100
    >>> res = bank.isolate(y, np.zeros((1, 200)), noise_cov=0.01, false_alarm=1e-3)
    >>> int(res.isolated[-1]), bool(res.alarm[:100].any())
    (2, False)
    """

    def __init__(self, members, Fs_list, report=None, name="uio_bank"):
        self.members = list(members)
        if not self.members:
            raise ValueError("members must hold at least one observer; found none")
        for i, m in enumerate(self.members):
            if not hasattr(m, "descriptor") or not hasattr(m, "dt"):
                raise TypeError(f"members[{i}] must be an UnknownInputObserver; found "
                                f"{type(m).__name__}")
        self.Fs_list = [as_matrix(f"Fs_list[{i}]", F) for i, F in enumerate(Fs_list)]
        if len(self.Fs_list) != len(self.members):
            raise ValueError(f"Fs_list must hold one hypothesis per member "
                             f"({len(self.members)}); found {len(self.Fs_list)}")
        self.report = report
        self.name = name
        m0 = self.members[0]
        self.dt = m0.dt
        self._cache = {}
        self.detector_ = None

    # sizes and the simulator's view ---------------------------------------------
    @property
    def nmembers(self):
        """Number of hypotheses h.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.nmembers
        3
        """
        return len(self.members)

    @property
    def noutputs(self):
        """Number of measurements p.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.noutputs
        3
        """
        return self.members[0].noutputs

    @property
    def nmeasurements(self):
        """Number of measurements p the members read (as ``UnknownInputObserver``).

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.nmeasurements, bank.ncontrols
        (3, 1)
        """
        return self.members[0].noutputs

    @property
    def ncontrols(self):
        """Number of known plant inputs m the members read.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.ncontrols
        1
        """
        return self.members[0].ninputs

    @property
    def ninputs(self):
        """Number of known inputs m.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.ninputs
        1
        """
        return self.members[0].ninputs

    @property
    def nplant(self):
        """Plant state dimension n.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.nplant
        1
        """
        return self.members[0].nplant

    @property
    def nfaults(self):
        """p: the simulator sees the isolated fault in sensor coordinates.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.nfaults
        3
        """
        return self.noutputs

    @property
    def Fs(self):
        """``I_p``: the bank's fault estimate is ``Fs_j shat_j``, in sensor coordinates.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 2, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.Fs
        array([[1., 0.],
               [0., 1.]])
        """
        return np.eye(self.noutputs)

    @property
    def plant_C(self):
        """Output matrix of the plant model (p x n).

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 2, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.plant_C
        array([[1.],
               [1.]])
        """
        return self.members[0].plant_C

    def __repr__(self):
        cert = all(m.certificate is not None and m.certificate.ok for m in self.members)
        iso = None if self.report is None else self.report.isolable
        return (f"UIOBank({self.nmembers} members, noutputs={self.noutputs}, "
                f"isolable={iso}, {'all certified' if cert else 'NOT all certified'})")

    def dc_gains(self):
        """Smallest singular value of each member's steady-state fault response.

        Entry (i, j) is :math:`\\sigma_{min}(T_i(1) F_{s,j})` with
        :math:`T_i(1) = I - \\bar C_i (I - F_i)^{-1}(L_{1,i} + H_i)`: zero exactly where
        :func:`isolability`'s matrix is False (up to rounding).

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> G = bank.dc_gains()
        >>> bool(np.all(np.diag(G) < 1e-9)), bool(np.all(G + np.eye(3) > 0.1))
        (True, True)
        """
        h = self.nmembers
        G = np.zeros((h, h))
        for i, m in enumerate(self.members):
            Cb = m.descriptor.C
            T1 = np.eye(self.noutputs) - Cb @ np.linalg.solve(np.eye(m.nstates) - m.F,
                                                               m.L1 + m.H)
            for j, Fj in enumerate(self.Fs_list):
                G[i, j] = np.linalg.svd(T1 @ Fj, compute_uv=False).min()
        return G

    # residuals --------------------------------------------------------------------
    def residuals(self, outputs, inputs=None, timepts=None):
        """Members' residuals (55) and fault estimates over a record.

        Returns ``(timepts, R, shat)`` with R of shape (h, p, T) and shat a list of
        (q_i, T) arrays.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> t, R, shat = bank.residuals(np.zeros((3, 5)), np.zeros((1, 5)))
        >>> R.shape, [s.shape for s in shat]
        ((3, 3, 5), [(1, 5), (1, 5), (1, 5)])
        """
        R, shat = [], []
        for m in self.members:
            res = m.estimate(outputs, inputs, timepts=timepts)
            p, n, q = m.noutputs, m.nplant, m.nfaults
            R.append(res.outputs[n + q + p:])
            shat.append(res.outputs[n:n + q])
            timepts = res.time
        return timepts, np.stack(R), shat

    def _whiteners(self, noise_cov, disturbance_cov=None):
        return self._joint(noise_cov, disturbance_cov)[1]

    def _joint(self, noise_cov, disturbance_cov=None):
        """(joint residual covariance, members' whiteners), cached per covariance."""
        R = rt.check_noise_cov(noise_cov, self.noutputs)
        key = ("W", R.tobytes(), None if disturbance_cov is None
               else np.asarray(disturbance_cov, float).tobytes())
        if key not in self._cache:
            S = rt.residual_covariance(self, R, disturbance_cov)
            p = self.noutputs
            Ws = [rt.whitener(S[i * p:(i + 1) * p, i * p:(i + 1) * p])
                  for i in range(self.nmembers)]
            self._cache[key] = (S, Ws)
        return self._cache[key]

    def detector(self, noise_cov=None, false_alarm=1e-3, test="chi2", *, threshold=None,
                 shift=1.0, window=50, correction="exact", disturbance_cov=None):
        """The statistics and thresholds of ``test`` (see :meth:`isolate`).

        Returns ``(detector, calibration_or_None, note)``.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> det, cal, note = bank.detector(0.01, 1e-3, "chi2", correction="bonferroni")
        >>> det.thresholds.round(2), cal
        (array([16.01, 16.01, 16.01]), None)
        """
        test = check_choice("test", test, rt.TESTS)
        correction = check_choice("correction", correction, ("exact", "bonferroni"))
        h = self.nmembers
        if test == "fixed":
            if threshold is None or isinstance(threshold, (str, rt.Calibration)):
                raise ValueError("test='fixed' needs threshold: the level k of (56) in the "
                                 "units of y (no level suits every plant; the case study's "
                                 f"is 0.05 mm); found {threshold!r}")
            thr = _member_thresholds(threshold, h)
            if np.any(~np.isfinite(thr)) or np.any(thr < 0):
                raise ValueError(f"threshold must be finite and >= 0; found {thr}")
            Ws = [np.eye(self.noutputs)] * h
            return rt.Detector("fixed", Ws, thr, {}), None, \
                f"fixed threshold {thr[0]:g} on max |r| (the logic of (56))"
        false_alarm = rt.check_false_alarm(false_alarm)
        opts = rt._stat_options(test, shift, window)
        S, Ws = self._joint(noise_cov, disturbance_cov)
        df = np.array([w.shape[0] for w in Ws])
        cal = None
        if isinstance(threshold, rt.Calibration):
            if threshold.test != test or threshold.options != opts:
                raise ValueError(f"threshold is a Calibration of test {threshold.test!r} "
                                 f"with {threshold.options}; found test {test!r} with {opts}")
            cal, thr, note = threshold, threshold.thresholds, threshold.note()
        elif isinstance(threshold, str) or threshold is None:
            mode = "auto" if threshold is None else threshold
            check_choice("threshold", mode, ("auto", "approx", "calibrate"))
            thr = rt.approximate_thresholds(test, df, false_alarm, opts)
            note = (f"{test} thresholds from the documented approximation at "
                    f"alpha/h = {false_alarm / h:.3g} per member (Bonferroni)")
            if test == "chi2" and mode == "auto" and correction == "exact":
                key = ("exact", false_alarm, S.tobytes())
                if key not in self._cache:
                    self._cache[key] = rt.exact_chi2_factor(S, Ws, thr, false_alarm)
                c = self._cache[key]
                thr = thr * c
                note = (f"chi2 thresholds exact over the members: Bonferroni thresholds "
                        f"scaled by {c:.4g} so that the bank's rate under the joint "
                        f"Gaussian law of the residuals is {false_alarm:g}")
            elif mode == "calibrate" or (test != "chi2" and mode == "auto"):
                key = ("cal", test, false_alarm, tuple(sorted(opts.items())),
                       rt.check_noise_cov(noise_cov, self.noutputs).tobytes())
                if key not in self._cache:
                    self._cache[key] = rt.calibrate(self, noise_cov, false_alarm, test,
                                                    shift=shift, window=window,
                                                    disturbance_cov=disturbance_cov)
                cal = self._cache[key]
                thr, note = cal.thresholds, cal.note()
        else:
            thr = _member_thresholds(threshold, h)
            if np.any(~np.isfinite(thr)) or np.any(thr <= 0):
                raise ValueError(f"threshold must be positive and finite; found {thr}")
            note = f"{test} thresholds given by the user: {thr}"
        return rt.Detector(test, Ws, thr, opts), cal, note

    def calibrate(self, noise_cov, false_alarm, test="cusum", *, runs=20, length=20_000,
                  seed=0, shift=1.0, window=50, burn_in=None, disturbance_cov=None):
        """Calibrate the thresholds of ``test`` by simulation (:func:`sftc.residual_tests.calibrate`).

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> cal = bank.calibrate(0.01, 1e-2, "glr", runs=4, length=2000, window=20)
        >>> cal.test, cal.thresholds.shape
        ('glr', (3,))
        """
        return rt.calibrate(self, noise_cov, false_alarm, test, runs=runs, length=length,
                            seed=seed, shift=shift, window=window, burn_in=burn_in,
                            disturbance_cov=disturbance_cov)

    def isolate(self, outputs, inputs=None, *, noise_cov=None, false_alarm=1e-3,
                test="chi2", threshold=None, shift=1.0, window=50, correction="exact",
                disturbance_cov=None, timepts=None):
        """Detect and isolate sensor faults over a record.

        Parameters
        ----------
        outputs : array_like, shape (p, T)
            Measurements (in the model's coordinates).
        inputs : array_like, shape (m, T), optional
            Known inputs.
        noise_cov : array_like
            Measurement noise covariance R, p x p positive definite (required except for
            ``test="fixed"``).
        false_alarm : float
            Probability per sample that the *bank* alarms on fault-free data, in (0, 1).
        test : {"chi2", "cusum", "glr", "fixed"}
            See :mod:`sftc.residual_tests`.
        threshold : None, "approx", "calibrate", sftc.residual_tests.Calibration, float or array_like
            None (default): chi2 per ``correction``; CUSUM and GLR calibrated by
            simulation (cached; 20 records of 20 000 samples, seed 0), because their
            approximations assume white residuals. ``"approx"``: the documented
            approximation only (Bonferroni over the members). ``"calibrate"``: by
            simulation for every test (chi2 too). A :class:`~sftc.residual_tests.Calibration` or numbers:
            used as given. For ``"fixed"``: k of (56), required.
        shift : float
            CUSUM design shift (whitened standard deviations).
        window : int
            GLR window (samples).
        correction : {"exact", "bonferroni"}
            How chi2 spreads ``false_alarm`` over the members (see the module).
        disturbance_cov : array_like, optional
            White disturbance covariance through the members' Dd.
        timepts : array_like, optional

        Returns
        -------
        IsolationResult

        Raises
        ------
        ValueError, TypeError
            ``noise_cov`` not positive definite, ``false_alarm`` outside (0, 1), an
            unknown test, bad shapes.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1)
        >>> bank = sftc.design_uio_bank(sys, region=sftc.Disk(0.0, 0.5))
        >>> rng = np.random.default_rng(0)
        >>> y = 0.1 * rng.standard_normal((3, 400)); y[0, 200:] += 0.6   # bias, 6 std
        >>> res = bank.isolate(y, np.zeros((1, 400)), noise_cov=0.01, false_alarm=1e-3)
        >>> res.time_to_isolate(0, t0=20.0) < 1.0
        True
        """
        det, cal, note = self.detector(noise_cov, false_alarm, test, threshold=threshold,
                                       shift=shift, window=window, correction=correction,
                                       disturbance_cov=disturbance_cov)
        t, R, shat = self.residuals(outputs, inputs, timepts)
        G = det.statistics(R[None])[0]
        score = G / det.thresholds[:, None]
        T = G.shape[1]
        alarm = np.zeros(T, bool)
        iso = np.full(T, -1)
        prev = np.array([-1])
        for k in range(T):
            a, prev = decide(score[None, :, k], prev)
            alarm[k], iso[k] = a[0], prev[0]
        est = np.full((self.noutputs, T), np.nan)
        for j, F in enumerate(self.Fs_list):
            mask = iso == j
            est[:, mask] = F @ shat[j][:, mask]
        return IsolationResult(t, alarm, iso, G, det.thresholds, est, shat, R, test,
                               None if test == "fixed" else float(false_alarm), cal, note)

    # closed loop ------------------------------------------------------------------
    def configure(self, noise_cov=None, false_alarm=1e-3, test="chi2", **options):
        """Fix the test used in the closed loop (batch interface, :meth:`to_iosystem`).

        Same arguments as :meth:`isolate`; returns the bank.

        Examples
        --------
        >>> import control as ct, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5))
        >>> bank.configure(noise_cov=0.01, false_alarm=1e-3).detector_.test
        'chi2'
        """
        self.detector_, self.calibration_, self.note_ = self.detector(
            noise_cov, false_alarm, test, **options)
        return self

    def _need_detector(self):
        if self.detector_ is None:
            raise NotFittedError("the bank's test is not configured: call "
                                 "bank.configure(noise_cov=..., false_alarm=..., test=...) "
                                 "before simulating or converting it")
        return self.detector_

    def batch_start(self, N, xbar0, y0):
        """Start N runs: member i from ``xbar0[:, :n]`` and zero fault estimate.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5)).configure(0.01)
        >>> Z = bank.batch_start(2, np.zeros((2, 4)), np.zeros((2, 3)))
        >>> bank.batch_correct(Z, np.zeros((2, 3))).shape       # [xhat, Fs_j shat_j]
        (2, 4)
        """
        det = self._need_detector()
        n = self.nplant
        x0 = np.asarray(xbar0, float)[:, :n]
        Zs = [m.batch_start(N, np.hstack([x0, np.zeros((N, m.nfaults))]), y0)
              for m in self.members]
        return {"z": Zs, "stat": det.start(N), "prev": np.full(N, -1)}

    def _correct(self, Z, y):
        det = self.detector_
        xb = [m.batch_correct(z, y) for m, z in zip(self.members, Z["z"])]
        r = np.stack([y - x @ m.descriptor.C.T for m, x in zip(self.members, xb)], axis=1)
        g, stat = det.step(Z["stat"], r)
        alarm, iso = decide(g / det.thresholds, Z["prev"])
        n, N = self.nplant, y.shape[0]
        xs = np.stack([x[:, :n] for x in xb], axis=1)  # (N, h, n)
        xhat = np.where((iso >= 0)[:, None], xs[np.arange(N), np.maximum(iso, 0)],
                        xs.mean(axis=1))
        fault = np.zeros((N, self.noutputs))
        for j, F in enumerate(self.Fs_list):
            sel = iso == j
            if np.any(sel):
                fault[sel] = xb[j][sel, n:] @ F.T
        return np.hstack([xhat, fault]), {"xb": xb, "stat": stat, "prev": iso,
                                          "alarm": alarm, "g": g}

    def batch_correct(self, Z, y):
        """Estimates ``[xhat, Fs_j shat_j]`` (N, n + p) of the isolated hypothesis j.

        Runs the members' correction (19), the test and the decision at this sample;
        ``xhat`` is the isolated member's (the members' mean while none is isolated) and
        the fault part is zero while none is isolated.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5)).configure(0.01)
        >>> Z = bank.batch_start(1, np.zeros((1, 4)), np.zeros((1, 3)))
        >>> bank.batch_correct(Z, np.zeros((1, 3)))
        array([[0., 0., 0., 0.]])
        """
        out, Z["pending"] = self._correct(Z, y)
        return out

    def batch_advance(self, Z, xhat, y, u):
        """Advance every member (19) and commit the test's state.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5)).configure(0.01)
        >>> y = np.zeros((1, 3))
        >>> Z = bank.batch_start(1, np.zeros((1, 4)), y)
        >>> Z = bank.batch_advance(Z, bank.batch_correct(Z, y), y, np.zeros((1, 1)))
        >>> sorted(Z)
        ['prev', 'stat', 'z']
        """
        pend = Z.get("pending")
        if pend is None:
            _, pend = self._correct(Z, y)
        zs = [m.batch_advance(z, x, y, u) for m, z, x in zip(self.members, Z["z"], pend["xb"])]
        return {"z": zs, "stat": pend["stat"], "prev": pend["prev"]}

    def to_iosystem(self, name=None):
        """The bank with its configured test as a ``control.NonlinearIOSystem``.

        Inputs ``y[k]`` then ``u[j]``; outputs ``xhat[i]`` (n), ``fhat[k]`` (p, the isolated
        hypothesis' fault estimate in sensor coordinates), ``g[i]`` (the members'
        statistics), ``alarm`` and ``isolated`` (-1 for none); states: the members' z,
        the test's memory and the last decision.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> bank = sftc.design_uio_bank(ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1),
        ...                             region=sftc.Disk(0.0, 0.5)).configure(0.01)
        >>> io = bank.to_iosystem()
        >>> io.ninputs, io.noutputs, io.nstates
        (4, 9, 7)
        >>> t = np.arange(50) * 0.1
        >>> y = np.zeros((3, 50)); y[1, 20:] = 1.0
        >>> resp = ct.input_output_response(io, t, np.vstack([y, np.zeros(50)]))
        >>> int(resp.outputs[-1, -1])                         # isolated: sensor 1
        1
        """
        import control as ct

        det = self._need_detector()
        p, m, n, h = self.noutputs, self.ninputs, self.nplant, self.nmembers
        proto = self.batch_start(1, np.zeros((1, n + p)), np.zeros((1, p)))
        zsizes = [z.shape[1] for z in proto["z"]]
        stat0 = proto["stat"]
        stat_shapes = ([] if stat0 is None else
                       [stat0.shape] if isinstance(stat0, np.ndarray) else
                       [s.shape for s in stat0])

        def pack(Z):
            parts = [z.ravel() for z in Z["z"]]
            st = Z["stat"]
            if st is not None:
                parts += [st.ravel()] if isinstance(st, np.ndarray) else [s.ravel() for s in st]
            parts.append(np.asarray(Z["prev"], float).ravel())
            return np.concatenate(parts)

        def unpack(x):
            x = np.asarray(x, float)
            Z, off = {"z": []}, 0
            for s in zsizes:
                Z["z"].append(x[off:off + s][None])
                off += s
            stats = []
            for shp in stat_shapes:
                size = int(np.prod(shp))
                stats.append(x[off:off + size].reshape(shp))
                off += size
            Z["stat"] = (None if stat0 is None else stats[0]
                         if isinstance(stat0, np.ndarray) else stats)
            Z["prev"] = np.array([int(round(x[off]))])
            return Z

        def split(uin):
            uin = np.asarray(uin, float).reshape(-1)
            return uin[None, :p], uin[None, p:]

        def updfcn(t, x, uin, params):
            Z = unpack(x)
            y, u = split(uin)
            xh = self.batch_correct(Z, y)
            return pack(self.batch_advance(Z, xh, y, u))

        def outfcn(t, x, uin, params):
            Z = unpack(x)
            y, _ = split(uin)
            out, pend = self._correct(Z, y)
            return np.concatenate([out[0], pend["g"][0], [float(pend["alarm"][0])],
                                   [float(pend["prev"][0])]])

        nx = pack(proto).size
        return ct.nlsys(updfcn, outfcn, dt=self.dt, name=name or self.name,
                        inputs=[f"y[{k}]" for k in range(p)] + [f"u[{j}]" for j in range(m)],
                        outputs=[f"xhat[{i}]" for i in range(n)]
                        + [f"fhat[{k}]" for k in range(p)] + [f"g[{i}]" for i in range(h)]
                        + ["alarm", "isolated"],
                        states=nx)

    def __getstate__(self):
        # the caches (whiteners, calibrations) are rebuilt on demand, not pickled
        state = dict(self.__dict__)
        state["_cache"] = {}
        return state


def design_uio_bank(sys, Fs_list=None, Dd=None, *, region=None, **options):
    """Design a bank of certified UIOs, one per sensor-fault hypothesis.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time plant (17).
    Fs_list : list of array_like, optional
        Hypotheses (p x q_i each); default one per sensor.
    Dd : array_like, optional
        Disturbance matrix (bounded by gamma in every member, as in :func:`design_uio`).
    region : Disk, optional
        Pole region of every member.
    **options
        Passed to :func:`sftc.design_uio` (``gamma``, ``backend``, ``solver``, ``margin``,
        ``max_iters``, ``time_limit``, ...).

    Returns
    -------
    UIOBank
        Every member certified; ``bank.report`` is the :func:`isolability` diagnosis (a
        ``UserWarning`` says so when the hypotheses are not isolable).

    Raises
    ------
    UIOExistenceError, InfeasibleDesignError
        A member cannot be certified: the message names the hypothesis and carries the
        design's diagnosis and the isolability report.
    ValueError, TypeError
        Bad hypotheses (q_i > p, wrong rows, rank deficient) or arguments.

    Examples
    --------
    >>> import control as ct, sftc
    >>> A = [[1, 0.001, 0], [0, 0.9998, 0.0005], [0, -0.2911, 0.2311]]
    >>> sys = ct.ss(A, [[0.02], [0], [0]], [[1, 0, 0]] * 3, 0, dt=1e-3)
    >>> bank = sftc.design_uio_bank(sys, region=sftc.Disk(0.5, 0.45))
    >>> [m.certificate.ok for m in bank.members], bank.report.isolable
    ([True, True, True], True)
    """
    import warnings

    from .design import design_uio

    sys = _check_sys(sys)
    hyps = check_hypotheses(Fs_list, sys.noutputs)
    report = isolability(sys, hyps, Dd)
    members = []
    for i, Fs in enumerate(hyps):
        try:
            members.append(design_uio(sys, Fs, Dd, region=region, **options))
        except UIOExistenceError as exc:
            raise UIOExistenceError(
                f"bank member {i} (Fs_list[{i}] = {_fmt(Fs.ravel())}) cannot be "
                f"certified: {exc}\n{report}", report=exc.report) from exc
        except InfeasibleDesignError as exc:
            err = InfeasibleDesignError(
                f"bank member {i} (Fs_list[{i}] = {_fmt(Fs.ravel())}) cannot be "
                f"certified: {exc}\n{report}", solver=exc.solver, status=exc.status,
                checks=exc.checks, best_margin=exc.best_margin)
            raise err from exc
        except UIODesignError:  # pragma: no cover - every subclass is handled above
            raise
        members[-1].name = f"uio[{i}]"
    if not report.isolable:
        warnings.warn("design_uio_bank: the hypotheses are not isolable for constant "
                      f"faults: {report.advice}", UserWarning, stacklevel=2)
    return UIOBank(members, hyps, report)
