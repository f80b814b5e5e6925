"""The design of a UIO bank, one certified member per hypothesis: see :mod:`sftc.bank`.

:func:`design_uio_bank` designs every member by :func:`sftc.design_uio` at one region, or,
with ``objective="isolation"``, at each candidate region (fast to slow disks) and, within
each, over the LMIs' gain and the regional Riccati gains of :mod:`sftc.bank._gains`, and
keeps the certified bank whose worst pair's fault-to-noise gap (:mod:`sftc.bank._gap`) is
the largest. The gap of pair (i, j) depends on member i alone, so the gain is chosen per
member and the region for the bank (see the Notes of :func:`design_uio_bank`).
"""

from dataclasses import dataclass

import numpy as np

from ..descriptor import check_sys
from ..exceptions import InfeasibleDesignError, UIODesignError, UIOExistenceError
from ..isolation import check_hypotheses, structural_isolability
from ..regions import Disk, check_region
from ._gains import GAIN_WEIGHTS, check_weights, fixed_gain_reason, riccati_members
from ._gap import fault_to_noise_gap
from ._uiobank import UIOBank

__all__ = ["design_uio_bank", "DesignCandidate", "DesignSearch", "ISOLATION_CANDIDATES",
           "GAIN_WEIGHTS"]

#: the default candidates of objective="isolation": Disk(1 - s, 0.9 s), from the fast
#: Disk(0.5, 0.45) (poles in [0.05, 0.95]) to the slow Disk(0.998, 0.0018) (poles in
#: [0.9962, 0.9998]): for plants whose own time constants span 1 to 5000 samples
ISOLATION_CANDIDATES = tuple(Disk(round(1.0 - s, 6), round(0.9 * s, 7)) for s in
                             (0.5, 0.3, 0.2, 0.1, 0.05, 0.03, 0.02, 0.01, 0.005, 0.002))
OBJECTIVES = (None, "isolation")
# gaps within this relative distance of the best count as equal (the gap is accurate to
# about 1e-9; gaps equal in exact arithmetic, e.g. where a member's ratio saturates over
# several regions, differ by rounding): the first, fastest, candidate of them is chosen
_TIE_RTOL = 1e-6


def _fmt(v):
    return np.array2string(np.asarray(v), precision=4, suppress_small=True)


@dataclass(frozen=True)
class DesignCandidate:
    """One region tried by ``objective="isolation"``: its gap, or why it was skipped.

    Attributes
    ----------
    region : Region
    certified : bool
        Every member designed and its certificate verified.
    gap : float
        The worst pair's gap (``FaultToNoiseGap.overall``; nan when not certified) with
        each member's best certified gain.
    reason : str
        Why the candidate was skipped ("" when certified).
    lmi_gap : float
        The worst pair's gap with the LMIs' gains (nan when not certified).
    gains : tuple of str
        Each member's chosen gain: ``"lmi"`` or ``"riccati(w)"``
        (``sftc.bank._gains``); empty when not certified.
    gain_note : str
        Why the gain was not searched (a disturbance, a Lipschitz design, a region not
        a disk), or which Riccati gains could not be certified; "" otherwise.
    """

    region: object
    certified: bool
    gap: float
    reason: str = ""
    lmi_gap: float = float("nan")
    gains: tuple = ()
    gain_note: str = ""


@dataclass(frozen=True)
class DesignSearch:
    """What ``design_uio_bank(objective="isolation")`` tried, and what it chose.

    Attributes
    ----------
    candidates : tuple of DesignCandidate
    chosen : int
        Index of the chosen candidate: the largest gap; of gaps equal to 1e-6 relative
        (equal but for rounding), the first, i.e. the fastest of the default candidates.

    Examples
    --------
    >>> import control as ct, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0]] * 3, 0, dt=0.1)
    >>> bank = sftc.design_uio_bank(sys, objective="isolation", noise_cov=0.01,
    ...                             candidates=[sftc.Disk(0.0, 0.5), sftc.Disk(0.5, 0.3)])
    >>> s = bank.design_search
    >>> len(s.candidates), s.region == s.candidates[s.chosen].region
    (2, True)
    """

    candidates: tuple
    chosen: int

    @property
    def region(self):
        """The chosen region."""
        return self.candidates[self.chosen].region

    def __str__(self):
        lines = ["design search (objective='isolation'): worst-pair fault-to-noise gap"]
        for k, c in enumerate(self.candidates):
            mark = "*" if k == self.chosen else " "
            if c.certified:
                kinds = sorted(set(c.gains), key=c.gains.index)
                per = ", ".join(f"{g} x{c.gains.count(g)}" for g in kinds)
                val = f"{c.gap:.4g} (LMI gains {c.lmi_gap:.4g}; gains {per})"
            else:
                val = f"skipped: {c.reason}"
            lines.append(f" {mark} {c.region}: {val}")
        return "\n".join(lines)


def _design_members(sys, hyps, Dd, region, report, options):
    """Every member by design_uio at ``region``; errors name the hypothesis."""
    from ..design import design_uio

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
    return members


def _check_candidates(candidates):
    if candidates is None:
        return ISOLATION_CANDIDATES
    if isinstance(candidates, (str, bytes)) or not hasattr(candidates, "__iter__"):
        raise TypeError("candidates must be a list of regions (sftc.Disk, ...); found "
                        f"{type(candidates).__name__}")
    out = tuple(check_region(c) for c in candidates)
    if not out:
        raise ValueError("candidates must hold at least one region; found none")
    return out


def _best_gains(sys, hyps, Dd, members, lmi_member_gaps, region, report, options, gap_args,
                weights):
    """Each member's gain of largest worst gap: the LMIs' or a regional Riccati gain.

    Returns ``(members, gains, note)``. The gap of pair (i, j) depends on member i alone
    (F4), so the members are chosen one by one; of gaps equal to 1e-6 relative the
    LMIs' gain, then the weight given first, is kept.
    """
    from ..residuals import check_noise_cov

    note = fixed_gain_reason(region, Dd, options)
    gains = ["lmi"] * len(members)
    if note or not weights:
        return members, tuple(gains), note
    R = check_noise_cov(gap_args["noise_cov"], sys.noutputs)
    best = list(members)
    score = np.array(lmi_member_gaps, float)
    dropped = []
    for w in weights:
        obs, reasons = riccati_members(sys, hyps, members, region, R, w, options)
        dropped += [f"w={w:g} {r}" for r in reasons if r]
        trial = [o if o is not None else m for o, m in zip(obs, members)]
        g = fault_to_noise_gap(UIOBank(trial, hyps, report), **gap_args).member
        for i, o in enumerate(obs):
            if o is not None and g[i] > score[i] * (1 + _TIE_RTOL):
                best[i], score[i], gains[i] = o, g[i], f"riccati({w:g})"
    return best, tuple(gains), "; ".join(dropped)


def _search(sys, hyps, Dd, report, options, candidates, gap_args, operating_point,
            weights=GAIN_WEIGHTS):
    """The certified bank of largest worst-pair gap over ``candidates`` and the gains."""
    tried, best = [], None
    for region in candidates:
        try:
            members = _design_members(sys, hyps, Dd, region, report, options)
        except UIODesignError as exc:
            tried.append(DesignCandidate(region, False, float("nan"),
                                         f"{type(exc).__name__}: {str(exc).splitlines()[0]}"))
            continue
        failed = [i for i, m in enumerate(members) if not m.certificate.ok]
        if failed:  # pragma: no cover - design_uio returns certified observers only
            tried.append(DesignCandidate(region, False, float("nan"),
                                         f"certificate of members {failed} fails"))
            continue
        gap = fault_to_noise_gap(UIOBank(members, hyps, report), **gap_args)
        lmi_gap = gap.overall
        members, gains, note = _best_gains(sys, hyps, Dd, members, gap.member, region,
                                           report, options, gap_args, weights)
        if any(g != "lmi" for g in gains):
            gap = fault_to_noise_gap(UIOBank(members, hyps, report), **gap_args)
        tried.append(DesignCandidate(region, True, gap.overall, lmi_gap=lmi_gap,
                                     gains=gains, gain_note=note))
        if best is None or gap.overall > best[1].overall * (1 + _TIE_RTOL):
            best = (len(tried) - 1, gap, members)
    if best is None:
        lines = "\n".join(f"  {c.region}: {c.reason}" for c in tried)
        raise InfeasibleDesignError(
            "objective='isolation': no candidate region gives a certified bank:\n" + lines
            + "\ngive candidates= with regions that contain the plant's fixed modes",
            solver=None, status=None, checks={})
    return best[2], best[1], DesignSearch(tuple(tried), best[0])


def design_uio_bank(sys, Fs_list=None, Dd=None, *, region=None, operating_point=None,
                    objective=None, noise_cov=None, band=None, disturbance_cov=None,
                    candidates=None, gain_weights=None, **options):
    """Design a bank of certified UIOs, one per sensor-fault hypothesis.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time plant (17).
    Fs_list : list of array_like, optional
        Hypotheses (p x q_i each); default one per sensor.
    Dd : array_like, optional
        Disturbance matrix (bounded by gamma in every member, as in :func:`design_uio`).
    region : Region, optional
        Pole region of every member (not with ``objective="isolation"``: see
        ``candidates``).
    operating_point : OperatingPoint, optional
        The point ``sys`` is a deviation model about (:mod:`sftc.operating_point`).
    objective : {None, "isolation"}
        None: design at ``region``. ``"isolation"``: design at every region of
        ``candidates`` and keep the certified bank whose worst pair's fault-to-noise gap
        is the largest (of gaps equal to 1e-6 relative, the first; deterministic).
    noise_cov : array_like, optional
        Covariance R of the measurement noise, for the gap (required with
        ``objective="isolation"``; otherwise default the identity, unit noise).
    band : float, tuple of float or list of tuple, optional
        The faults' frequencies in rad/s (:func:`sftc.bank.fault_to_noise_gap`); default
        DC, constant faults.
    disturbance_cov : array_like, optional
        Covariance of a white disturbance through ``Dd``: counted in the gap's noise.
    candidates : list of Region, optional
        The regions ``objective="isolation"`` tries; default
        ``ISOLATION_CANDIDATES`` (ten disks ``Disk(1 - s, 0.9 s)`` from
        ``Disk(0.5, 0.45)`` to ``Disk(0.998, 0.0018)``).
    gain_weights : sequence of float, optional
        With ``objective="isolation"``: the weights w of the regional Riccati gains
        tried in every region besides the LMIs' (``sftc.bank._gains``); default
        ``GAIN_WEIGHTS``; ``()`` searches the regions only.
    **options
        Passed to :func:`sftc.design_uio` (``gamma``, ``backend``, ``solver``, ``margin``,
        ``max_iters``, ``time_limit``, ...): the solver budgets hold per solve, for
        every candidate.

    Returns
    -------
    UIOBank
        Every member certified; ``bank.report`` is the :func:`isolability` diagnosis (a
        ``UserWarning`` says so when the hypotheses are not isolable);
        ``bank.fault_to_noise_gap`` the :class:`~sftc.bank.FaultToNoiseGap` of the
        design; ``bank.design_search`` the :class:`DesignSearch` of
        ``objective="isolation"`` (None otherwise).

    Raises
    ------
    UIOExistenceError, InfeasibleDesignError
        A member cannot be certified (at ``region``; or at no candidate, then the
        message lists each candidate's reason): the message names the hypothesis and
        carries the design's diagnosis and the isolability report.
    ValueError, TypeError
        Bad hypotheses (q_i > p, wrong rows, rank deficient) or arguments;
        ``objective="isolation"`` without ``noise_cov``, with ``region``, or with one
        hypothesis.

    Notes
    -----
    The search is over the pole region and, within each disk, over the gain. The gap of
    pair (i, j) depends on member i alone, so each member keeps, of the LMIs' gain and
    the regional Riccati gains at ``gain_weights`` (``sftc.bank._gains``: the
    stationary Kalman gains of the disk-shifted error dynamics, weighted by R, each
    certified as :func:`sftc.observer_from_gain` certifies a gain), the one of largest
    worst gap; the bank's region is the candidate of largest worst-pair gap. The gain
    is searched over this family, not optimised: maximising the ``H_-/H_inf`` ratio
    over all gains is not a convex problem (the LMI formulations of ``H_-/H_inf``
    design give sufficient conditions on a bound, not the ratio of the designed
    observer), so no optimum over the gain is claimed. It is not searched where only
    the LMIs' gain carries what the design certifies: with ``Dd`` (the bound gamma of
    (31)), with a Lipschitz design (45), in a region that is not a disk
    (``DesignCandidate.gain_note`` says so). ``region=`` with ``objective="isolation"``
    is refused rather than interpreted: give the regions to compare as
    ``candidates=``.

    Examples
    --------
    >>> import control as ct, sftc
    >>> A = [[1, 0.001, 0], [0, 0.9998, 0.0005], [0, -0.2911, 0.2311]]
    >>> sys = ct.ss(A, [[0.02], [0], [0]], [[1, 0, 0]] * 3, 0, dt=1e-3)
    >>> bank = sftc.design_uio_bank(sys, region=sftc.Disk(0.5, 0.45))
    >>> [m.certificate.ok for m in bank.members], bank.report.isolable
    ([True, True, True], True)

    The three-tank plant: the slow plant needs slow observers to tell its two tank-1
    sensors apart.

    >>> from sftc.plants.three_tank import three_tank_model
    >>> tanks, op = three_tank_model()
    >>> fast = sftc.design_uio_bank(tanks, region=sftc.Disk(0.5, 0.45), noise_cov=1e-6)
    >>> best = sftc.design_uio_bank(tanks, objective="isolation", noise_cov=1e-6)
    >>> best.fault_to_noise_gap.overall > 5 * fast.fault_to_noise_gap.overall
    True
    """
    import warnings

    sys = check_sys(sys)
    hyps = check_hypotheses(Fs_list, sys.noutputs)
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be None or 'isolation'; found {objective!r}")
    gap_args = {"noise_cov": noise_cov, "band": band, "disturbance_cov": disturbance_cov}
    report = structural_isolability(sys, hyps, Dd)
    if objective == "isolation":
        if noise_cov is None:
            raise TypeError("objective='isolation' needs noise_cov, the covariance of the "
                            f"measurement noise ({sys.noutputs} x {sys.noutputs}): the gap "
                            "weighs faults against it; found None")
        if region is not None:
            raise ValueError("objective='isolation' chooses the region itself: give the "
                             "regions to compare as candidates=[...], or drop objective to "
                             f"design at region; found region={region!r}")
        if len(hyps) < 2:
            raise ValueError("objective='isolation' needs at least two hypotheses to tell "
                             f"apart; found {len(hyps)}")
        members, gap, search = _search(sys, hyps, Dd, report, options,
                                       _check_candidates(candidates), gap_args,
                                       operating_point, check_weights(gain_weights))
    else:
        if candidates is not None or gain_weights is not None:
            raise ValueError("candidates and gain_weights belong to objective='isolation'; "
                             "found them without it (give region= for one design)")
        members = _design_members(sys, hyps, Dd, region, report, options)
        gap = fault_to_noise_gap(UIOBank(members, hyps, report), **gap_args)
        search = None
    if not report.isolable:
        warnings.warn("design_uio_bank: the hypotheses are not isolable for constant "
                      f"faults: {report.advice}", UserWarning, stacklevel=2)
    bank = UIOBank(members, hyps, report, operating_point=operating_point,
                   fault_to_noise_gap=gap)
    bank.design_search = search
    return bank
