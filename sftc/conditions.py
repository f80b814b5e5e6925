"""Existence and detectability diagnosis of the UIO, before any LMI is solved.

Conditions (26)-(28). With :math:`\\Sigma = I - H\\bar C` (eq (21)), the first two
conditions of (26), :math:`\\Sigma\\bar E + H\\bar C = I` and :math:`\\Sigma\\bar G = 0`,
both reduce to

.. math::

    H F_s = \\bar G, \\qquad\\text{i.e. } H = [H_1; H_2],\\; H_1F_s = 0,\\; H_2F_s = I_q,

whose general solution is :math:`H = \\bar G F_s^+ + Z N^T` with ``N`` a basis of the left
null space of ``Fs`` (p x (p - q)) and ``Z`` free. H is unique when p = q; the paper's
(28) is the p = q case. The remaining two conditions define ``F`` and ``L2`` from ``L1``.

Then the error obeys (25), :math:`\\bar e_{k+1} = F\\bar e_k + \\Sigma\\bar D_d d_k` with
:math:`F = \\Sigma\\bar A - L_1\\bar C`: ``L1`` can move only the modes of
:math:`(\\Sigma\\bar A, \\bar C)` that are observable. The unobservable ones are eigenvalues
of every ``F``; the design is well-posed only if they lie inside the requested region.
For :math:`H = \\bar G F_s^+` the unobservable modes are exactly those of the plant pair
:math:`(A, N^TC)`, the fault-free combination of the measurements, which no UIO of this
form can beat. With p = q, :math:`N` is empty, :math:`\\bar C\\Sigma = 0`, and every plant
mode is unobservable: this is why the paper's one-sensor design is ill-posed.

A fixed mode inside the region is accepted, but when it is slow (modulus at least
:data:`SLOW_MODE_RADIUS`) the certified observer only copies the model open loop in that
direction: :func:`sftc.design_uio` then warns (:class:`sftc.OpenLoopModeWarning`,
:func:`warn_open_loop_modes`).

Lemma 1's rank conditions concern exact decoupling of ``d``; the paper's design does not
decouple ``d`` (it bounds its effect by gamma), so they are reported for information and do
not enter ``ok``.
"""

import sys as _sys
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._validate import as_matrix
from .descriptor import augment
from .exceptions import OpenLoopModeWarning
from .regions import Disk, check_region

__all__ = ["UIOConditionsReport", "uio_conditions", "SLOW_MODE_RADIUS",
           "warn_open_loop_modes"]

#: Modulus from which a fixed mode of F (an unobservable mode of (Sigma A_bar, C_bar),
#: which no gain moves) is "slow": the error in its direction then shrinks by less than
#: 1 % per sample (time constant ``-1 / ln|z|`` of about 100 samples or more), i.e. the
#: observer does no better than running the model open loop there.
SLOW_MODE_RADIUS = 0.99


def _orth(M, tol):
    """Orthonormal basis of the range of ``M`` with singular values above ``tol``."""
    if M.size == 0:
        return np.zeros((M.shape[0], 0))
    U, s, _ = np.linalg.svd(M, full_matrices=False)
    return U[:, s > tol]


def observable_subspace(A, C, tol=None):
    """Orthonormal basis of the observable subspace of ``(A, C)``.

    An orthogonalised block Krylov sequence on ``(A^T, C^T)`` (the staircase idea): each
    new direction is kept only when its component orthogonal to the current basis exceeds
    ``tol`` relative to ``max(||A||, ||C||)``. Returns the basis ``V`` (n x r) and the
    tolerance used. The unobservable subspace is the orthogonal complement of ``V``.
    """
    n = A.shape[0]
    scale = max(np.linalg.norm(A, 2), np.linalg.norm(C, 2) if C.size else 0.0, 1e-300)
    if tol is None:
        tol = max(n, 1) * 1e3 * np.finfo(float).eps
    abs_tol = tol * scale
    V = _orth(C.T, abs_tol) if C.size else np.zeros((n, 0))
    block = V
    while block.shape[1] and V.shape[1] < n:
        new = A.T @ block
        new = new - V @ (V.T @ new)
        new = new - V @ (V.T @ new)  # second Gram-Schmidt pass for orthogonality
        block = _orth(new, abs_tol)
        V = np.hstack([V, block])
    return V, tol


def unobservable_modes(A, C, tol=None):
    """Eigenvalues of ``A`` restricted to the unobservable subspace of ``(A, C)``."""
    n = A.shape[0]
    V, _ = observable_subspace(A, C, tol)
    if V.shape[1] >= n:
        return np.zeros(0, dtype=complex)
    U, _, _ = np.linalg.svd(V, full_matrices=True)
    W = U[:, V.shape[1]:]  # orthonormal basis of the unobservable subspace (A-invariant)
    return np.linalg.eigvals(W.T @ A @ W)


def _sort_modes(z):
    z = np.asarray(z, dtype=complex)
    order = np.lexsort((z.imag, -np.abs(z)))
    z = z[order]
    if z.size and np.all(np.abs(z.imag) <= 1e-12 * np.maximum(1.0, np.abs(z))):
        return z.real.copy()
    return z


def fault_free_basis(Fs):
    """Basis ``N`` (p x (p-q)) of the left null space of ``Fs``: ``N^T Fs = 0``."""
    p, q = Fs.shape
    U, _, _ = np.linalg.svd(Fs, full_matrices=True)
    return U[:, q:]


def general_H(aug):
    """Particular solution and free directions of ``H F_s = G_bar``.

    Returns ``(H0, N)`` with ``H0 = G_bar Fs^+`` and every solution ``H0 + Z N^T``.
    """
    H0 = aug.G @ np.linalg.pinv(aug.Fs)
    return H0, fault_free_basis(aug.Fs)


def check_H(H, aug, tol=1e-9):
    """Validate a user-given ``H``: shape (n+q) x p and ``H Fs = G_bar``."""
    nb, p = aug.nstates, aug.noutputs
    H = as_matrix("H", H, (nb, p))
    res = np.linalg.norm(H @ aug.Fs - aug.G) / max(1.0, np.linalg.norm(aug.G))
    if res > tol:
        raise ValueError(
            "H must satisfy H Fs = G_bar (conditions (26)-(27): Sigma E_bar + H C_bar = I "
            f"and Sigma G_bar = 0); found ||H Fs - G_bar|| = {res:.3g}. "
            "Every valid H is G_bar Fs^+ + Z N^T with N^T Fs = 0."
        )
    return H


def _invariant_zeros(A, Dd, C, tol=1e-8):
    """Invariant zeros of ``(A, Dd, C, 0)`` (finite values where the Rosenbrock pencil
    loses rank), for p >= d. Computed on a squared-down pencil, then each candidate is
    confirmed by a rank test on the full pencil (squaring down can only add zeros)."""
    n, d = Dd.shape
    p = C.shape[0]
    if d == 0 or p < d:
        return np.zeros(0, dtype=complex)
    from scipy.linalg import eigvals

    rng = np.random.default_rng(12345)  # fixed: only used to square the pencil down
    S = np.linalg.qr(rng.standard_normal((p, d)))[0].T if p > d else np.eye(d)
    M = np.block([[A, Dd], [S @ C, np.zeros((d, d))]])
    N = np.block([[np.eye(n), np.zeros((n, d))], [np.zeros((d, n + d))]])
    cand = eigvals(M, N)
    cand = cand[np.isfinite(cand)]
    zeros = []
    scale = max(1.0, np.linalg.norm(np.block([[A, Dd], [C, np.zeros((p, d))]]), 2))
    for z in cand:
        R = np.block([[A - z * np.eye(n), Dd], [C, np.zeros((p, d))]])
        s = np.linalg.svd(R, compute_uv=False)
        if s[-1] < tol * scale * 1e2:
            zeros.append(z)
    return np.asarray(zeros, dtype=complex)


@dataclass(frozen=True, eq=False)
class UIOConditionsReport:
    """Diagnosis of a UIO design problem (conditions (26)-(28), Lemma 1).

    Attributes
    ----------
    ok : bool
        True when every unobservable mode of ``(Sigma A_bar, C_bar)`` lies inside the
        requested region: then an ``L1`` placing all poles of ``F`` in the region exists.
    unobservable_modes : ndarray
        Eigenvalues of ``Sigma A_bar`` not observable through ``C_bar`` (fixed in F).
    modes_outside_region : ndarray
        The unobservable modes that are not strictly inside the region.
    H, Sigma, SigmaA : ndarray
        The chosen solution of (26)-(28) and the resulting matrices.
    H_unique : bool
        True when p = q (H is then ``G_bar Fs^{-1}``).
    H_free_dimension : int
        Number of free parameters in H, ``(n+q)(p-q)``.
    H_nullspace : ndarray
        ``N`` with ``N^T Fs = 0``; every valid H is ``H0 + Z N^T``.
    lemma1 : dict
        Lemma 1's rank conditions (for exact disturbance decoupling; information only).
    region : Disk
    rank_tolerance : float
    advice : str
        Plain-language explanation and remedy.

    Examples
    --------
    >>> import control as ct, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> rep = sftc.uio_conditions(sys, Fs=[[1.0], [0.0]])
    >>> rep.ok, rep.H_unique, rep.H_free_dimension
    (True, False, 2)
    >>> rep.H_nullspace                 # N: the fault-free combination N^T y is y[1]
    array([[0.],
           [1.]])
    >>> print(str(rep).splitlines()[0])
    UIO conditions: OK
    """

    ok: bool
    unobservable_modes: np.ndarray
    modes_outside_region: np.ndarray
    H: np.ndarray
    Sigma: np.ndarray
    SigmaA: np.ndarray
    H_unique: bool
    H_free_dimension: int
    H_nullspace: np.ndarray
    lemma1: dict
    region: object
    rank_tolerance: float
    advice: str
    descriptor: object = field(repr=False, default=None)

    def __str__(self):
        lines = [
            f"UIO conditions: {'OK' if self.ok else 'NOT SATISFIED'}",
            f"  region: {self.region}",
            f"  H unique: {self.H_unique} (free parameters: {self.H_free_dimension})",
            f"  unobservable modes of (Sigma A_bar, C_bar): "
            f"{np.array2string(np.asarray(self.unobservable_modes), precision=5)}",
            f"  outside the region: "
            f"{np.array2string(np.asarray(self.modes_outside_region), precision=5)}",
            "  Lemma 1 (disturbance decoupling, information only): "
            + ", ".join(f"{k}={v}" for k, v in self.lemma1.items() if k != "invariant_zeros"),
            "  advice: " + self.advice,
        ]
        return "\n".join(lines)


def _fs_literal(Fs):
    return "[" + ", ".join("[" + ", ".join(f"{v:g}" for v in row) + "]" for row in Fs) + "]"


def _well_posed_single_faults(aug, region, tol):
    """The one-sensor fault directions e_j for which the diagnosis is well-posed."""
    good = []
    p = aug.noutputs
    for j in range(p):
        aug_j = augment(_plant_of(aug), _unit(p, j),
                        aug.plant_Dd if aug.plant_Dd.size else None)
        H = general_H(aug_j)[0]
        SA = (np.eye(aug_j.nstates) - H @ aug_j.C) @ aug_j.A
        modes = unobservable_modes(SA, aug_j.C, tol)
        if modes.size == 0 or np.all(region.contains(modes, tol=1e-9)):
            good.append(j)
    return good


def _plant_of(aug):
    import control as ct

    return ct.ss(aug.plant_A, aug.plant_B, aug.plant_C, aug.D, dt=aug.dt)


def _advice(aug, modes, outside, region, N, single=None):
    n, p, q = aug.nplant, aug.noutputs, aug.nfaults
    if outside.size == 0:
        if modes.size == 0:
            return ("Well-posed: the pair (Sigma A_bar, C_bar) is observable, so L1 can place "
                    "every pole of F in the region.")
        return ("Well-posed: the unobservable modes "
                f"{np.array2string(modes, precision=5)} cannot be moved by L1 but already "
                f"lie inside {region}.")
    txt = (f"Ill-posed: the modes {np.array2string(outside, precision=5)} of Sigma A_bar "
           f"are not observable through C_bar and lie outside {region}; they are "
           "eigenvalues of F for every gain L1, so no observer of the form (19) meets the "
           "request. ")
    if p == q:
        if np.array_equal(aug.Fs, np.eye(p)):
            txt += (f"Fs is the identity I_{p} (the default when Fs is not given): each of "
                    f"the {p} sensor(s) may carry its own independent fault (p = q)")
        else:
            txt += "With as many independent sensor faults as sensors (p = q), every "\
                   "measurement may carry an arbitrary fault"
        txt += (", so none carries fault-free information: C_bar Sigma = 0 and all plant "
                "modes are unobservable. ")
        if single:
            sugg = []
            for j in single:
                sugg.append(f"Fs={_fs_literal(_unit(p, j))} (a fault on sensor {j})")
            txt += ("If only some sensors can fail, say which: " + " or ".join(sugg)
                    + f" gives a well-posed problem in {region}. Otherwise add")
        else:
            txt += "Add"
        txt += (" a measurement that the fault does not corrupt (p > q), e.g. a redundant "
                "sensor of the same quantity or a sensor of another state coupled to "
                "the faulty one")
    else:
        txt += (f"Only the fault-free combination N^T y (N^T Fs = 0, {p - q} channel(s)) "
                "informs the observer, and it does not see these modes. Add a sensor (or "
                "change Fs) so that the fault-free measurements see them")
    if np.all(np.abs(outside) < 1):
        txt += (", or, since they are stable, request a region that contains them "
                f"(largest |mode| = {np.max(np.abs(outside)):.6g}).")
    else:
        txt += "; they are not asymptotically stable, so no region can contain them."
    return txt


def _user_stacklevel():
    """The ``stacklevel`` of the first frame outside sftc, for a warning issued here."""
    level, frame = 1, _sys._getframe(1)
    while frame is not None and frame.f_globals.get("__name__", "").split(".")[0] == "sftc":
        level, frame = level + 1, frame.f_back
    return level


def warn_open_loop_modes(obs, report, radius=SLOW_MODE_RADIUS):
    """Warn when the certified ``obs`` keeps slow modes that no gain moves; return ``obs``.

    The fixed modes are ``report.unobservable_modes``, the unobservable modes of
    :math:`(\\Sigma\\bar A, \\bar C)`: on that subspace, which is invariant under
    every :math:`F = \\Sigma\\bar A - L_1\\bar C` and killed by :math:`\\bar C`, F acts
    as :math:`\\Sigma\\bar A`, so these are poles of every observer (19) and its error
    evolves there without correction by the measurements. Those of modulus at least
    ``radius`` (default :data:`SLOW_MODE_RADIUS`) raise one
    :class:`~sftc.OpenLoopModeWarning` naming them, whether they are eigenvalues of
    the plant's A (always so for the default ``H = G_bar Fs^+``, where they are the modes
    of :math:`(A, N^TC)`), and what would change them: a fault-free sensor that sees them
    (q < p), or a region that excludes them (then the design is refused instead).

    Parameters
    ----------
    obs : UnknownInputObserver
        The certified observer (returned unchanged); the warning names the poles of its
        F that are the slow fixed modes.
    report : UIOConditionsReport
        Its diagnosis (:func:`uio_conditions` with the observer's ``H`` and region).
    radius : float
        Modulus from which a fixed mode is slow.

    Returns
    -------
    UnknownInputObserver
        ``obs``.

    Examples
    --------
    >>> import warnings, control as ct, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]])      # y[1] sees the mode: no warning
    >>> rep = sftc.uio_conditions(sys, Fs=[[1.0], [0.0]])
    >>> warn_open_loop_modes(obs, rep) is obs
    True
    """
    modes = np.asarray(report.unobservable_modes)
    slow = modes[np.abs(modes) >= radius] if modes.size else modes
    if slow.size == 0:
        return obs
    poles = np.linalg.eigvals(obs.F)  # the observer's poles that are these modes
    slow = _sort_modes([poles[np.argmin(np.abs(poles - z))] for z in slow])
    aug = report.descriptor
    p, q = aug.noutputs, aug.nfaults
    eig_A = np.linalg.eigvals(aug.plant_A)
    # eigenvalues of A computed two ways agree to rounding times their condition number;
    # 1e-6 relative also covers a defective (Jordan) eigenvalue of order up to 3
    copies = all(np.min(np.abs(eig_A - z)) <= 1e-6 * max(1.0, abs(z)) for z in slow)
    zmax = float(np.max(np.abs(slow)))
    tau = np.inf if zmax >= 1.0 else -1.0 / np.log(zmax)
    txt = (f"the certified observer keeps the pole(s) {np.array2string(slow, precision=6)} "
           + ("of the plant (eigenvalues of A) " if copies else "")
           + "that no gain L1 can move (unobservable modes of (Sigma A_bar, C_bar)): in "
           "these directions it runs the model open loop and its estimation error decays "
           f"no faster than |z| = {zmax:.6g} per sample (time constant {tau:.4g} samples"
           + ("" if isinstance(aug.dt, bool) else f", {tau * aug.dt:.4g} s") + "). ")
    if p == q:
        txt += (f"Fs has as many independent faults as sensors (q = p = {p}"
                + ("; Fs = I is the default when Fs is not given" if
                   np.array_equal(aug.Fs, np.eye(p)) else "")
                + "), so no measurement is fault-free and no mode is corrected. ")
        single = _well_posed_single_faults(aug, report.region & Disk(0.0, radius),
                                           None) if p > 1 else []
        if single:
            txt += ("If only some sensors can fail, say which: "
                    + " or ".join(f"Fs={_fs_literal(_unit(p, j))}" for j in single)
                    + " leaves no such mode. ")
    else:
        txt += (f"The fault-free measurements N^T y (N^T Fs = 0, {p - q} channel(s)) do "
                "not see these modes. ")
    txt += ("To move them, add a sensor that no fault corrupts and that sees them (q < p); "
            f"a region that excludes them (e.g. region=sftc.Disk(0.0, {radius:g})) makes "
            "the design refuse the request (UIOExistenceError) instead of certifying this "
            "observer. Filter OpenLoopModeWarning if this slow convergence is acceptable.")
    warnings.warn(txt, OpenLoopModeWarning, stacklevel=_user_stacklevel())
    return obs


def _unit(p, j):
    e = np.zeros((p, 1))
    e[j, 0] = 1.0
    return e


def uio_conditions(sys, Fs=None, Dd=None, region=None, *, H=None, tol=None):
    """Diagnose the existence of a UIO (19) with poles in ``region``.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time plant (17).
    Fs : array_like, optional
        Sensor-fault matrix p x q (default ``I_p``).
    Dd : array_like, optional
        Disturbance matrix n x d (default none).
    region : Disk, optional
        Requested pole region; default the open unit disk.
    H : array_like, optional
        A particular solution of (26)-(27); default ``G_bar Fs^+`` (minimum norm).
    tol : float, optional
        Relative rank tolerance of the observability staircase.

    Returns
    -------
    UIOConditionsReport

    See Also
    --------
    design_uio : Design and certify the observer once the request is well-posed.
    UIOConditionsReport : What the diagnosis returns.
    UIOExistenceError : Raised by design_uio when the report is not ok.

    Notes
    -----
    Solves :math:`H F_s = \\bar G` (the reduction of (26)-(27)), forms
    :math:`\\Sigma = I - H\\bar C` and computes the unobservable modes of
    :math:`(\\Sigma\\bar A, \\bar C)` by an orthogonal staircase (no powers of A).

    References
    ----------
    Conditions (26)-(28) and Lemma 1 of the paper.

    Examples
    --------
    The paper's one-sensor case is ill-posed: all three plant modes are hidden.

    >>> import control as ct, sftc
    >>> A = [[1, 0.001, 0], [0, 0.9998, 0.0005], [0, -0.2911, 0.2311]]
    >>> sys = ct.ss(A, [[0.02], [0], [0]], [[1, 0, 0]], 0, dt=1e-3)
    >>> rep = sftc.uio_conditions(sys)
    >>> rep.ok
    False
    >>> sorted(round(float(m.real), 5) for m in rep.unobservable_modes)
    [0.23129, 0.99961, 1.0]

    A second, healthy position sensor makes it well-posed:

    >>> sys2 = ct.ss(A, [[0.02], [0], [0]], [[1, 0, 0], [1, 0, 0]], 0, dt=1e-3)
    >>> sftc.uio_conditions(sys2, Fs=[[1], [0]], region=sftc.Disk(0.5, 0.4)).ok
    True
    """
    aug = augment(sys, Fs, Dd)
    region = check_region(region)
    H0, N = general_H(aug)
    H = H0 if H is None else check_H(H, aug)
    Sigma = np.eye(aug.nstates) - H @ aug.C
    SigmaA = Sigma @ aug.A
    V, used_tol = observable_subspace(SigmaA, aug.C, tol)
    modes = _sort_modes(unobservable_modes(SigmaA, aug.C, tol))
    # a mode is inside only if strictly inside (with a small relative tolerance)
    inside = region.contains(modes, tol=1e-9) if modes.size else np.zeros(0, bool)
    outside = modes[~inside] if modes.size else modes

    A, C, Dd_ = aug.plant_A, aug.plant_C, aug.plant_Dd
    n, d = Dd_.shape
    rk = np.linalg.matrix_rank
    if d:
        zeros = _invariant_zeros(A, Dd_, C)
        lemma1 = {
            "rank_CDd_equals_rank_Dd": bool(rk(C @ Dd_) == rk(Dd_)),
            "Dd_full_column_rank": bool(rk(Dd_) == d),
            "rank_at_z1": int(rk(np.block([[A - np.eye(n), Dd_], [C, np.zeros((C.shape[0], d))]]))),
            "required_rank": n + d,
            "invariant_zeros": _sort_modes(zeros),
            "no_zeros_outside_unit_disk": bool(np.all(np.abs(zeros) < 1)),
        }
    else:
        lemma1 = {"disturbance": "none (Dd empty): Lemma 1 does not apply"}

    single = (_well_posed_single_faults(aug, region, tol)
              if outside.size and aug.noutputs == aug.nfaults and aug.noutputs > 1 else None)
    advice = _advice(aug, np.asarray(modes), np.asarray(outside), region, N, single)
    return UIOConditionsReport(
        ok=bool(outside.size == 0),
        unobservable_modes=np.asarray(modes),
        modes_outside_region=np.asarray(outside),
        H=H, Sigma=Sigma, SigmaA=SigmaA,
        H_unique=aug.noutputs == aug.nfaults,
        H_free_dimension=aug.nstates * (aug.noutputs - aug.nfaults),
        H_nullspace=N,
        lemma1=lemma1, region=region, rank_tolerance=used_tol, advice=advice,
        descriptor=aug,
    )
