"""A-posteriori certificate of an observer, checked in the original coordinates.

A solver's status string proves nothing (see :ref:`solvers-statuses`: a status of
"optimal" is a claim of the solver, checked here, not trusted). Every observer sftc returns carries a :class:`Certificate`
computed here from the final matrices, after the solve:

- ``P > 0`` and every LMI matrix negative definite *with margin*: the check is made on
  the Jacobi-equilibrated matrix ``D M D`` with ``D = |diag M|^{-1/2}`` (unit diagonal),
  whose largest eigenvalue must be at most ``-margin``. Equilibration makes the test
  invariant to diagonal state scaling and keeps rounding error (about ``dim * eps``) far
  below the margin, so a passed check is a proof of definiteness, not a rounding accident;
- every pole of F strictly inside the region;
- the structural conditions (26): ``Sigma E_bar + H C_bar = I``, ``Sigma G_bar = 0``,
  ``L2 = F H``.
"""

from dataclasses import dataclass, field

import numpy as np

from .scaling import diagonal_scaling, disk_lyapunov
from .theorems import design_lmis, lmi_data, numeric_ops

__all__ = ["Certificate", "equilibrated_max_eig", "certify", "lmi_values", "disk_lyapunov_P",
           "best_epsilon"]

DEFAULT_MARGIN = 1e-9
STRUCTURE_TOL = 1e-9


def equilibrated_max_eig(M):
    """Largest eigenvalue of ``D M D``, ``D = |diag M|^{-1/2}`` (+inf if a diagonal
    entry is not negative: then M cannot be negative definite).

    Examples
    --------
    Invariant to diagonal scaling: a tiny but negative diagonal entry does not make the
    check marginal.

    >>> import numpy as np
    >>> equilibrated_max_eig(np.array([[-1.0, 0.0], [0.0, -1e-8]]))
    -1.0
    >>> equilibrated_max_eig(np.array([[-1.0, 2.0], [2.0, -1.0]]))
    1.0
    >>> equilibrated_max_eig(np.diag([-1.0, 1.0]))
    inf
    """
    M = (M + M.T) / 2
    dg = np.diag(M)
    if np.any(~np.isfinite(M)):
        return np.inf
    if np.any(dg >= 0):
        return float(np.inf) if np.any(dg > 0) else 0.0
    s = 1.0 / np.sqrt(-dg)
    return float(np.max(np.linalg.eigvalsh(M * s[:, None] * s[None, :])))


@dataclass(frozen=True, eq=False)
class Certificate:
    """What was verified about an observer, after the solve.

    Attributes
    ----------
    ok : bool
        True when every check below passed.
    lmi_max_eig : dict
        Largest eigenvalue of each LMI matrix, raw (name -> float).
    lmi_max_eig_equilibrated : dict
        Largest eigenvalue of each unit-diagonal-equilibrated LMI matrix; each must be
        at most ``-margin``.
    P_min_eig, P_min_eig_equilibrated : float
        Smallest eigenvalue of P, raw and equilibrated (must be at least ``margin``).
    cond_P : float
        Condition number of P.
    poles : ndarray
        Eigenvalues of F.
    pole_distance : float
        ``max |pole - center| / radius`` (must be below ``1 - margin``).
    structure : dict
        Residual norms of ``Sigma E + H C - I``, ``Sigma G``, ``L2 - F H``.
    margin : float
    region : Disk
    gamma, epsilon : float or None
        The certified bound (the paper's gamma in (31), mu in (45)) and the multiplier of
        (45). gamma bounds the l2 gain from the disturbance d to the output estimation
        error :math:`e_y = \\bar C\\bar e` (the residual (55)):
        :math:`\\sum_k\\|e_{y,k}\\|^2 \\le \\gamma^2\\sum_k\\|d_k\\|^2` from a zero
        initial error (Euclidean norms, in the units of y and d of the model given to the
        design: the scaling of :mod:`sftc.lmi.scaling` is undone exactly). It is neither
        a per-sample bound :math:`\\|e_{y,k}\\| \\le \\gamma\\|d_k\\|` nor a bound on
        the state estimation error.
    gamma_bracket : tuple or None
        ``(lo, hi)`` from the refinement of :func:`sftc.design_uio`: ``hi`` is the
        certified gamma, ``lo`` the largest gamma at which a fixed-gamma solve could not
        be certified (``None`` when no such gamma was found). None when gamma was fixed
        or not refined.
    gamma_rtol : float or None
        The relative tolerance the refinement was asked for (``gamma_rtol`` of
        :func:`sftc.design_uio`); None when gamma was fixed or not refined.
    gamma_rtol_reached : bool or None
        Whether the refinement reached it, ``hi <= lo (1 + gamma_rtol)``: then gamma is
        within ``gamma_rtol`` of the smallest certifiable gamma. False when it stopped at
        its cap of fixed-gamma solves first (the bracket says how far it got: the
        smallest certifiable gamma lies in ``[lo, hi]``, or below ``hi`` when ``lo`` is
        None). None when gamma was fixed or not refined.
    backend, solver, status : str
        Where the numbers came from; ``status`` is information only.
    solve_time : float
        Seconds spent in the solver(s).
    scaling : dict
        The coordinate transform used for the solve.
    failures : tuple of str
        Human-readable list of the checks that failed.
    notes : tuple of str
        How the solution was found when it was not the direct solve (for example a
        bisection on gamma after the minimisation failed numerically).

    See Also
    --------
    design_uio : Every observer it returns carries one.
    InfeasibleDesignError : Raised when no attempt certifies.

    Examples
    --------
    >>> import control as ct, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> cert = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5)).certificate
    >>> cert.ok, cert.failures, cert.backend
    (True, (), 'cvxpy')
    >>> bool(cert.pole_distance < 1 and cert.P_min_eig > 0)
    True
    """

    ok: bool
    lmi_max_eig: dict
    lmi_max_eig_equilibrated: dict
    P_min_eig: float
    P_min_eig_equilibrated: float
    cond_P: float
    poles: np.ndarray
    pole_distance: float
    structure: dict
    margin: float
    region: object
    gamma: object = None
    epsilon: object = None
    backend: str = ""
    solver: str = ""
    status: str = ""
    solve_time: float = 0.0
    scaling: dict = field(default_factory=dict)
    failures: tuple = ()
    notes: tuple = ()
    gamma_bracket: object = None
    gamma_rtol: object = None
    gamma_rtol_reached: object = None

    def as_dict(self):
        """Plain-Python summary (JSON friendly; poles as [real, imag] pairs).

        Examples
        --------
        >>> import json, control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> d = obs.certificate.as_dict()
        >>> d["ok"], d["solver"], len(d["poles"]), type(json.dumps(d))
        (True, 'CLARABEL', 2, <class 'str'>)
        """
        return {
            "ok": self.ok,
            "lmi_max_eig": dict(self.lmi_max_eig),
            "lmi_max_eig_equilibrated": dict(self.lmi_max_eig_equilibrated),
            "P_min_eig": self.P_min_eig,
            "cond_P": self.cond_P,
            "poles": [[float(np.real(z)), float(np.imag(z))] for z in np.asarray(self.poles)],
            "pole_distance": self.pole_distance,
            "structure": dict(self.structure),
            "margin": self.margin,
            "gamma": self.gamma,
            "epsilon": self.epsilon,
            "backend": self.backend,
            "solver": self.solver,
            "status": self.status,
            "failures": list(self.failures),
            "notes": list(self.notes),
            "gamma_bracket": None if self.gamma_bracket is None else list(self.gamma_bracket),
            "gamma_rtol": self.gamma_rtol,
            "gamma_rtol_reached": self.gamma_rtol_reached,
        }

    def _gamma_text(self):
        """gamma and, after a refinement, its bracket and whether the tolerance held."""
        if self.gamma is None or self.gamma_bracket is None or self.gamma_rtol is None:
            return f"gamma {self.gamma}"
        lo, hi = self.gamma_bracket
        lo_txt = "none found" if lo is None else f"{lo:.4g}"
        held = ("within" if self.gamma_rtol_reached else
                "NOT within (the refinement stopped at its cap of solves)")
        return (f"gamma {self.gamma:.6g} (not certifiable at {lo_txt}; {held} "
                f"{self.gamma_rtol:.2%} of the smallest certifiable gamma)")

    def __str__(self):
        head = "certified" if self.ok else "NOT certified: " + "; ".join(self.failures)
        eigs = ", ".join(f"{k}: {v:.3g}" for k, v in self.lmi_max_eig_equilibrated.items())
        return (f"Certificate({head}; LMI max eig (equilibrated) {eigs or 'none'}; "
                f"P min eig {self.P_min_eig:.3g}, cond(P) {self.cond_P:.3g}; "
                f"pole distance {self.pole_distance:.4g} of {self.region}; "
                f"{self._gamma_text()}; {self.backend}/{self.solver} status {self.status!r})")


def lmi_values(data, P, L1, *, region, gamma=None, epsilon=None, theorem=1,
               with_disturbance=True):
    """Numeric LMI matrices at ``(P, Q = P L1, gamma, epsilon)`` (name -> matrix).

    Examples
    --------
    >>> import numpy as np, sftc
    >>> from sftc.lmi.theorems import LMIData
    >>> data = LMIData(SA=[[0.5]], C=[[1.0]], SDd=[[1.0]])
    >>> mats = lmi_values(data, np.eye(1), np.zeros((1, 1)), region=sftc.Disk(0.5, 0.3),
    ...                   gamma=3.0)
    >>> {k: v.shape for k, v in mats.items()}
    {'(31)': (4, 4), '(32)': (2, 2)}
    """
    # the region's LMI is (32)/(46) for a disk, one per member of an intersection
    return design_lmis(data, theorem, with_disturbance, region, P, P @ L1, gamma, epsilon,
                       numeric_ops())


def disk_lyapunov_P(data, F, region):
    """Lyapunov matrix of the disk: :math:`\\Phi^TP\\Phi - P = -D^{-2}` with
    :math:`\\Phi = (F - \\alpha I)/r` (None when F has a pole outside the region).

    ``D`` is the power-of-two diagonal balancing of :mod:`sftc.lmi.scaling`: the Stein
    equation is solved with right-hand side ``-I`` in the balanced coordinates and mapped
    back, so that a badly scaled state does not make the iteration lose digits. P
    satisfies (32) whenever the poles of F are inside the disk.

    Examples
    --------
    >>> import numpy as np, sftc
    >>> from sftc.lmi.theorems import LMIData
    >>> data = LMIData(SA=[[0.5]], C=[[1.0]], SDd=np.zeros((1, 0)))
    >>> P = disk_lyapunov_P(data, np.array([[0.6]]), sftc.Disk(0.5, 0.2))
    >>> round(float(P[0, 0]), 12)      # 1 / (1 - 0.5 ** 2)
    1.333333333333
    >>> disk_lyapunov_P(data, np.array([[0.8]]), sftc.Disk(0.5, 0.2)) is None
    True
    """
    Dg = np.diag(diagonal_scaling(data.SA, data.C))
    Pd = disk_lyapunov(F * (1.0 / Dg)[:, None] * Dg[None, :], region.center, region.radius)
    return None if Pd is None else Pd * (1.0 / Dg)[:, None] * (1.0 / Dg)[None, :]


def best_epsilon(data, P, L1, region, gamma=None, with_disturbance=False):
    """Multiplier epsilon of (45) that makes (45) most negative at fixed P, L1 (a scalar
    search on a log grid, no solver).

    Examples
    --------
    >>> import numpy as np, sftc
    >>> from sftc.lmi.theorems import LMIData
    >>> data = LMIData(SA=[[0.5]], C=[[1.0]], SDd=np.zeros((1, 0)), Sphi=[[1.0]],
    ...                Zeta=[[0.1]])
    >>> eps = best_epsilon(data, np.eye(1), np.zeros((1, 1)), sftc.Disk(0.5, 0.3))
    >>> round(eps, 2)        # the grid point 10 ** 1.2
    15.85
    """

    def worst(log_eps):
        mats = lmi_values(data, P, L1, region=region, gamma=gamma,
                          epsilon=float(np.exp(log_eps)), theorem=2,
                          with_disturbance=with_disturbance)
        return equilibrated_max_eig(mats["(45)"])

    grid = np.linspace(np.log(1e-8), np.log(1e8), 161)
    vals = [worst(g) for g in grid]
    return float(np.exp(grid[int(np.argmin(vals))]))


def certify(observer, *, region, P=None, gamma=None, epsilon=None, margin=None):
    """Check an observer in the original coordinates and return its :class:`Certificate`.

    Every matrix is recomputed from the observer's own descriptor, ``H`` and ``L1``:
    :math:`\\Sigma = I - H\\bar C` (21), :math:`F = \\Sigma\\bar A - L_1\\bar C`, and the
    LMI data of (31)/(32) or (45)/(46) (:func:`sftc.lmi.theorems.lmi_data`). Condition
    (26) is checked against the matrices the observer actually runs with: its ``F``,
    ``L2 = F H`` and ``L = L1 + L2``. Nothing from a solver is trusted, so a caller
    cannot certify an observer with another observer's data. :func:`sftc.design_uio`
    certifies every candidate through this function.

    Parameters
    ----------
    observer : UnknownInputObserver or LipschitzUIO
        The observer to check. A :class:`~sftc.LipschitzUIO` is checked against
        Theorem 2 with its ``lipschitz`` constant (it fails without one).
    region : Region
        Pole region: a Disk D(alpha, r) of (32)/(46), or any region of
        :mod:`sftc.regions` (every pole in every member, every member's LMI).
    P : array_like, optional
        Lyapunov matrix to check. Default: the observer's own ``P``; when it has none,
        the solution of the disk Lyapunov equation :math:`\\Phi^TP\\Phi - P = -D^{-2}`,
        :math:`\\Phi = (F - \\alpha I)/r`, D a diagonal balancing
        (:func:`disk_lyapunov_P`; it satisfies (32) whenever the poles are inside the
        disk).
    gamma : float, optional
        Disturbance bound to check with (31)/(45): the l2 gain from the disturbance d to
        the output estimation error :math:`e_y = \\bar C\\bar e` (the residual (55)),
        :math:`\\|e_y\\|_{\\ell_2} \\le \\gamma\\|d\\|_{\\ell_2}` from a zero initial error,
        in the units of y and d. Default: the observer's own ``gamma``; when that is None
        too, no disturbance bound is checked.
    epsilon : float, optional
        Multiplier of (45) (Theorem 2). Default: the observer's ``epsilon``, else the best
        one of a scalar search at fixed P.
    margin : float, optional
        Margin on the equilibrated LMI matrices (default 1e-9).

    Returns
    -------
    Certificate
        ``.ok`` is True when every check passed; ``.failures`` lists those that did not.

    Raises
    ------
    TypeError, ValueError
        ``observer`` is not an observer, ``P`` has the wrong shape, or ``gamma`` is given
        for a system without a disturbance.

    See Also
    --------
    design_uio : Designs come certified already.
    Certificate : What it returns.

    Examples
    --------
    Re-check a designed observer against its own region and against another one:

    >>> import control as ct, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
    >>> sftc.certify(obs, region=sftc.Disk(0.0, 0.5)).ok
    True
    >>> bad = sftc.certify(obs, region=sftc.Disk(0.6, 0.3))
    >>> bad.ok, bad.failures[0].split(" (")[0]
    (False, 'poles of F not inside Disk(center=0.6, radius=0.3)')
    """
    from .._validate import as_matrix, positive_scalar
    from ..observer import LipschitzUIO, UnknownInputObserver
    from ..regions import UNIT_DISK, Disk, check_region

    if not isinstance(observer, UnknownInputObserver):
        raise TypeError("observer must be an sftc.UnknownInputObserver or "
                        f"sftc.LipschitzUIO; found {type(observer).__name__}")
    region = check_region(region)
    margin = positive_scalar("margin", DEFAULT_MARGIN if margin is None else margin)
    aug, H, L1 = observer.descriptor, observer.H, observer.L1
    nb = aug.nstates
    failures = []
    lipschitz = None
    theorem = 1
    if isinstance(observer, LipschitzUIO):
        lipschitz = observer.lipschitz
        if lipschitz is None:
            failures.append("no lipschitz constant given: the nonlinear term is not "
                            "certified")
        else:
            theorem = 2
    Sigma, data = lmi_data(aug, H, lipschitz, getattr(observer, "G_phi", None),
                           getattr(observer, "H_phi", None))
    F = data.SA - L1 @ data.C  # (26), third condition
    L2 = F @ H  # (26), fourth condition
    if gamma is None:
        gamma = observer.gamma
    if gamma is not None:
        gamma = positive_scalar("gamma", gamma)
        if not aug.has_disturbance:
            raise ValueError("gamma was given but there is no disturbance (Dd is empty or "
                             "zero): the bound ||e_y|| <= gamma ||d|| is meaningless; "
                             f"found gamma={gamma}")
    with_disturbance = gamma is not None
    if P is None:
        P = observer.P
    if P is None:  # another region: a Lyapunov matrix of the unit disk, checked below
        P = disk_lyapunov_P(data, F, region if isinstance(region, Disk) else UNIT_DISK)
    else:
        P = as_matrix("P", P, (nb, nb))
    if theorem == 2 and epsilon is None:
        epsilon = getattr(observer, "epsilon", None)
        if epsilon is None and P is not None and np.all(np.isfinite(P)):
            epsilon = best_epsilon(data, P, L1, region, gamma, with_disturbance)
    if epsilon is not None:
        epsilon = positive_scalar("epsilon", epsilon, allow_zero=True)
    return _check(aug, Sigma, data, H, L1, F, P, observer.F, observer.L2, observer.L,
                  region=region, gamma=gamma, epsilon=epsilon, theorem=theorem,
                  with_disturbance=with_disturbance, margin=margin,
                  failures=failures)


def _check(aug, Sigma, data, H, L1, F, P, F_obs, L2_obs, L_obs, *, region, gamma, epsilon,
           theorem, with_disturbance, margin, failures):
    """The checks of :func:`certify`, on matrices it has recomputed."""
    poles = np.linalg.eigvals(F)
    pole_distance = float(np.max(region.distance(poles)))
    if not pole_distance < 1.0 - margin:
        what = ("max |pole - center|/radius" if len(region.members) == 1 and
                hasattr(region, "radius") else "largest normalised distance")
        failures.append(f"poles of F not inside {region} ({what} = {pole_distance:.6g})")
    nb = aug.nstates
    L2 = F @ H
    structure = {
        "Sigma E + H C - I": float(np.linalg.norm(Sigma @ aug.E + H @ aug.C - np.eye(nb))),
        "Sigma G": float(np.linalg.norm(Sigma @ aug.G)),
        "Sigma A - L1 C - F": float(np.linalg.norm(F_obs - F)),
        "L2 - F H": float(np.linalg.norm(L2_obs - L2)),
        "L - L1 - L2": float(np.linalg.norm(L_obs - L1 - L2)),
    }
    scale = max(1.0, np.linalg.norm(H), np.linalg.norm(F) * max(1.0, np.linalg.norm(H)),
                np.linalg.norm(L1))
    for name, val in structure.items():
        if not val <= STRUCTURE_TOL * scale:
            failures.append(f"condition (26) violated: ||{name}|| = {val:.3g}")
    raw, equi = {}, {}
    if P is None or not np.all(np.isfinite(P)):
        P_min = P_min_eq = float("nan")
        cond_P = float("inf")
        failures.append("no Lyapunov matrix P")
    else:
        P = (P + P.T) / 2
        P_min = float(np.min(np.linalg.eigvalsh(P)))
        P_min_eq = -equilibrated_max_eig(-P)
        cond_P = float(np.linalg.cond(P))
        if not P_min_eq >= margin:
            failures.append(f"P not positive definite with margin (min eig {P_min_eq:.3g})")
        if theorem == 2 and epsilon is None:
            failures.append("no multiplier epsilon for (45)")
        else:
            mats = lmi_values(data, P, L1, region=region, gamma=gamma, epsilon=epsilon,
                              theorem=theorem, with_disturbance=with_disturbance)
            for name, M in mats.items():
                raw[name] = float(np.max(np.linalg.eigvalsh(M)))
                equi[name] = equilibrated_max_eig(M)
                if not equi[name] <= -margin:
                    failures.append(
                        f"LMI {name} not negative definite with margin "
                        f"(max eig {equi[name]:.3g} > {-margin:.3g})"
                    )
    return Certificate(
        ok=not failures, lmi_max_eig=raw, lmi_max_eig_equilibrated=equi,
        P_min_eig=P_min, P_min_eig_equilibrated=P_min_eq, cond_P=cond_P, poles=poles,
        pole_distance=pole_distance, structure=structure, margin=margin, region=region,
        gamma=gamma, epsilon=epsilon, failures=tuple(failures),
    )
