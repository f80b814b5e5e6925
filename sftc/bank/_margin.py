"""Quantitative isolability: how large a fault must be for the bank's joint GLR to tell
two hypotheses apart (:func:`isolability`)."""

import numpy as np

from ..isolation import check_hypotheses, structural_isolability
from .joint import JointGLR, JointLaw

__all__ = ["isolability", "margins"]

#: a pair whose margin exceeds this many noise standard deviations of the faulty sensor is
#: named in the advice as poor
POOR_MARGIN_STD = 10.0


def _gen_min(Q, G):
    """min over c != 0 of c^T Q c / c^T G c (G positive definite)."""
    from scipy.linalg import eigh

    return float(max(eigh((Q + Q.T) / 2, (G + G.T) / 2, eigvals_only=True)[0], 0.0))


def margins(det):
    """``(margin (h x h), detectable (h,))`` of a joint GLR (:class:`JointGLR`).

    ``margin[i, j]``: the smallest size ``||F_{s,j} f||`` (in y's units) of a constant
    fault of hypothesis j at which, in steady state, the mean of ``lambda_j - lambda_i``
    beyond its fault-free value, ``||(I - Pi_i) W A_j f||^2``, reaches the separation
    c_iso; over the fault's directions the worst one. ``detectable[j]``: the same for
    ``||W A_j f||^2`` against the detection threshold c_j. ``inf`` on the diagonal and
    where the noncentrality is zero.
    """
    law = det.law
    h = len(law.bases)
    margin = np.full((h, h), np.inf)
    detect = np.full(h, np.inf)
    for j, (B, Fj) in enumerate(zip(law.whitened, law.Fs_list)):
        G = Fj.T @ Fj
        mu = _gen_min(B.T @ B, G)
        if mu > 0:
            detect[j] = np.sqrt(det.thresholds[j] / mu)
        for i, U in enumerate(law.bases):
            if i == j:
                continue
            E = B - U @ (U.T @ B)
            mu = _gen_min(E.T @ E, G)
            if mu > 0:
                margin[i, j] = np.sqrt(det.separation / mu)
    return margin, detect


def isolability(sys, Fs_list=None, Dd=None, *, tol=1e-6, noise_cov=None, region=None,
                false_alarm=1e-3, window=50, disturbance_cov=None, ramps=True, bank=None,
                **options):
    """Which sensor-fault hypotheses a bank can tell apart, and how large a fault must be.

    Structure (always): :func:`sftc.isolation.structural_isolability` -- which pairs of
    hypotheses a bank of UIOs tells apart at all for constant faults. Margins (with
    ``noise_cov``): the bank designed at ``region`` (or ``bank`` as given), its joint GLR
    (``test="glr"`` of :meth:`sftc.UIOBank.isolate`) at ``false_alarm`` over ``window``
    samples, and for every pair the smallest constant fault it isolates.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time plant (17).
    Fs_list : list of array_like, optional
        Hypotheses, each p x q_i; default one per sensor.
    Dd : array_like, optional
        Disturbance matrix n x d.
    tol : float
        Rank tolerance of the structural test.
    noise_cov : array_like, optional
        Measurement noise covariance R (p x p, or a variance / one per sensor). Without
        it, only the structure is reported (``margin`` None).
    region : Disk, optional
        Pole region of the bank's members (as :func:`sftc.design_uio_bank`).
    false_alarm : float
        The bank's false-alarm probability per sample.
    window : int
        The joint GLR's window M (samples): a fault is told apart within about M samples
        once the members have settled.
    disturbance_cov : array_like, optional
        White disturbance covariance through the members' Dd.
    ramps : bool
        The joint GLR's hypotheses hold ramps as well (its default; see
        :meth:`sftc.UIOBank.isolate`): the margins are those of that test.
    bank : UIOBank, optional
        Use this bank instead of designing one (``region`` and ``options`` unused).
    **options
        Passed to :func:`sftc.design_uio_bank`.

    Returns
    -------
    IsolabilityReport
        ``isolable`` and ``matrix`` (structure); with ``noise_cov`` also ``margin``
        (h x h: ``margin[i, j]`` is the smallest fault of hypothesis j, in y's units,
        told apart from hypothesis i; ``inf`` where not isolable and on the diagonal),
        ``detectable_fault`` (h,), ``min_isolable_fault`` (h,: the largest of the
        detectable fault and the margins against every other hypothesis) and advice that
        names the poor pairs.

    Notes
    -----
    With ``rho = W zbar`` the whitened window mean of the members' residuals and fault
    estimates and ``A_j`` the steady signature of hypothesis j (:mod:`sftc.bank.joint`),
    a constant fault f of hypothesis j gives ``rho ~ N(W A_j f, I)`` in steady state, and
    ``lambda_j - lambda_i`` has mean ``||(I - Pi_i) W A_j f||^2 + q_j - q_i``. The margin
    is the size at which this noncentrality equals the separation c_iso: there the pair
    is told apart on about half of the samples; at 1.5 times on most (the noncentrality
    is then 2.25 c_iso, several standard deviations of the difference above c_iso); at
    0.8 times on a minority. Exact for the linear model with white Gaussian noise; the
    transient after an onset comes on top (the members' settling time).

    Examples
    --------
    A stable plant, two sensors of its first state and one of its second:

    >>> import control as ct, numpy as np, sftc
    >>> A = [[0.99, 0.01], [0.0, 0.95]]
    >>> sys = ct.ss(A, [[0.0], [0.01]], [[1, 0], [1, 0], [0, 1]], 0, dt=0.01)
    >>> rep = sftc.isolability(sys, noise_cov=1e-4, region=sftc.Disk(0.3, 0.5),
    ...                        window=50)
    >>> rep.isolable, rep.margin.shape, bool(np.all(np.isinf(np.diag(rep.margin))))
    (True, (3, 3), True)
    >>> rep.min_isolable_fault.round(2)                   # noise std 0.01
    array([0.06, 0.06, 0.02])
    """
    report = structural_isolability(sys, Fs_list, Dd, tol=tol)
    if noise_cov is None:
        if bank is not None:
            raise ValueError("bank was given without noise_cov: the margins need the "
                             "noise covariance; found noise_cov=None")
        return report
    if bank is None:
        from ._design import design_uio_bank

        import warnings

        with warnings.catch_warnings():
            # the structure is in the report already; the design would warn again
            warnings.filterwarnings("ignore", "design_uio_bank: the hypotheses are not",
                                    UserWarning)
            bank = design_uio_bank(sys, report.hypotheses, Dd, region=region, **options)
    else:
        hyps = check_hypotheses(Fs_list, bank.noutputs)
        if len(hyps) != bank.nmembers or any(
                F.shape != G.shape or not np.allclose(F, G)
                for F, G in zip(hyps, bank.Fs_list)):
            raise ValueError("bank's hypotheses differ from Fs_list; pass the same "
                             "hypotheses (or none, for one per sensor)")
    law = JointLaw.from_model(bank, noise_cov, window, disturbance_cov, ramps)
    det = JointGLR(law, false_alarm)
    margin, detect = margins(det)
    margin[~report.matrix] = np.inf
    np.fill_diagonal(margin, np.inf)
    h = margin.shape[0]
    worst = np.array([max([detect[j]] + [margin[i, j] for i in range(h) if i != j])
                      for j in range(h)])
    report.margin, report.detectable_fault, report.min_isolable_fault = margin, detect, worst
    report.window, report.false_alarm = law.window, det.false_alarm
    report.advice += _margin_advice(report, bank, noise_cov, disturbance_cov, false_alarm,
                                    ramps)
    return report


def _margin_advice(report, bank, noise_cov, disturbance_cov, false_alarm, ramps):
    """Name the pairs whose margin exceeds POOR_MARGIN_STD noise std and what helps."""
    from .. import residual_tests as rt

    R = rt.check_noise_cov(noise_cov, bank.noutputs)
    M = report.margin
    h = M.shape[0]
    std = [float(np.sqrt(np.max(np.diag(F.T @ R @ F) / np.diag(F.T @ F))))
           for F in bank.Fs_list]
    poor = [(i, j) for i in range(h) for j in range(h)
            if i != j and report.matrix[i, j] and M[i, j] > POOR_MARGIN_STD * std[j]]
    if not poor:
        return (f" Margins: every isolable pair is told apart at a fault of at most "
                f"{POOR_MARGIN_STD:g} noise std (window {report.window}, false alarm "
                f"{report.false_alarm:g}).")
    longer = JointGLR(JointLaw.from_model(bank, R, 4 * report.window, disturbance_cov,
                                          ramps), false_alarm)
    M4 = margins(longer)[0]
    pairs = ", ".join(f"({i}, {j}): {M[i, j]:.3g} ({M[i, j] / std[j]:.0f} std)"
                      for i, j in poor[:6])
    i, j = poor[0]
    return (f" Poor margins (a fault of hypothesis j must exceed this to be told apart "
            f"from i): {pairs}. A window of {4 * report.window} samples gives "
            f"{M4[i, j]:.3g} for ({i}, {j}) (slower isolation); a pole region matched to "
            "the plant's slow modes often gives much more (design_uio_bank(..., "
            "objective='isolation', noise_cov=R) searches the regions and the gains); "
            "a sensor that "
            f"sees the difference between hypotheses {i} and {j} directly (another "
            "quantity, or one not on the same slow mode) removes the confusion.")
