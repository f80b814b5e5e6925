"""Exceptions and warnings raised by sftc.

Every error is a subclass of a built-in so that generic handlers keep working, in the
manner of python-control's ``ControlDimension`` (a ``ValueError``):

- :class:`UIODesignError` (``ValueError``): base of everything a design can refuse.
- :class:`UIOExistenceError`: the problem is ill-posed; carries the diagnosis report.
- :class:`InfeasibleDesignError`: the LMIs could not be certified; carries the solver,
  its status, the a-posteriori check values, the feasibility margin t*, which constraints
  failed and (Theorem 2) the largest certifiable Lipschitz constant.
- :class:`BackendUnavailableError` (``ImportError``): an optional back-end is missing;
  the message names the extra to install.
- :class:`CertificateWarning`: an observer built from a user-given gain is not certified.
- :class:`OpenLoopModeWarning`: a certified observer keeps slow plant modes that no gain
  moves (it copies the plant open loop in those directions).
"""

__all__ = [
    "UIODesignError",
    "UIOExistenceError",
    "InfeasibleDesignError",
    "BackendUnavailableError",
    "CertificateWarning",
    "KernelCacheWarning",
    "OpenLoopModeWarning",
    "NotFittedError",
]


class UIODesignError(ValueError):
    """Base class for every refusal of an unknown input observer design.

    Examples
    --------
    >>> import sftc
    >>> issubclass(sftc.UIOExistenceError, sftc.UIODesignError), issubclass(
    ...     sftc.UIODesignError, ValueError)
    (True, True)
    """


class UIOExistenceError(UIODesignError):
    """The design problem is ill-posed: no observer of the requested kind exists.

    Attributes
    ----------
    report : sftc.conditions.UIOConditionsReport
        The diagnosis, with the offending modes and advice.

    Examples
    --------
    One sensor that may carry an arbitrary fault (p = q = 1), and an unstable plant:

    >>> import control as ct, sftc
    >>> sys = ct.ss([[1.1]], [[1.0]], [[1.0]], 0, dt=0.1)
    >>> try:
    ...     sftc.design_uio(sys)
    ... except sftc.UIOExistenceError as exc:
    ...     print(exc.report.ok, exc.report.unobservable_modes)
    False [1.1]
    """

    def __init__(self, message, report=None):
        super().__init__(message)
        self.report = report


class InfeasibleDesignError(UIODesignError):
    """The LMIs were solved but their solution could not be certified.

    Attributes
    ----------
    solver : str
        Back-end and solver that were used.
    status : str
        The solver's status string (information only, never trusted).
    checks : dict
        The a-posteriori check values (largest eigenvalues, pole radii, residuals).
    margin : float or None
        The feasibility margin t* of the LMIs, as MATLAB's ``feasp`` reports ``tmin``:
        the smallest common ``t`` with every LMI matrix ``<= t I`` and ``P >= -t I``
        under ``trace(P) = dim``, evaluated at the best point found
        (:mod:`sftc.lmi.feasibility`). ``t* >= 0`` means no strictly feasible point;
        ``t* < 0`` means the LMIs are feasible and the certificate failed numerically.
    best_margin : float or None
        ``-margin`` (the largest ``t`` with every LMI ``<= -t I``), kept for
        compatibility: negative means infeasible.
    failed : tuple of str
        Which constraints fail: "(31)", "(32)", "(45)", "(46)" (one entry per member of
        an intersection region), "P > 0", "region" (poles of F outside the region),
        "(26)" (structural conditions).
    largest_lipschitz : float or None
        Theorem 2: the largest zeta in ``[0, lipschitz]`` whose LMIs have a negative
        margin (bisection on zeta, same structure, region and gamma); None for Theorem 1.

    Examples
    --------
    >>> err = InfeasibleDesignError("not certified", solver="cvxpy/CLARABEL",
    ...                             status="infeasible", margin=0.3, failed=("(45)",))
    >>> isinstance(err, ValueError), err.solver, err.margin, err.best_margin, err.failed
    (True, 'cvxpy/CLARABEL', 0.3, -0.3, ('(45)',))
    """

    def __init__(self, message, solver=None, status=None, checks=None, best_margin=None,
                 *, margin=None, failed=(), largest_lipschitz=None):
        super().__init__(message)
        self.solver = solver
        self.status = status
        self.checks = dict(checks or {})
        if margin is None and best_margin is not None:
            margin = -best_margin
        self.margin = margin
        self.best_margin = None if margin is None else -margin
        self.failed = tuple(failed)
        self.largest_lipschitz = largest_lipschitz


class BackendUnavailableError(ImportError):
    """An optional dependency is not installed; the message names the extra.

    Examples
    --------
    >>> issubclass(BackendUnavailableError, ImportError)
    True
    """


class NotFittedError(ValueError, AttributeError):
    """An estimator was used before ``fit`` was called.

    Examples
    --------
    >>> issubclass(NotFittedError, ValueError), issubclass(NotFittedError, AttributeError)
    (True, True)
    """


class KernelCacheWarning(RuntimeWarning):
    """sftc's compiled kernels are not cached on disk: each process compiles them again.

    Raised once per process when the cache directory (``SFTC_CACHE_DIR``, default the
    platform's user cache directory) cannot be written or numba's caching internals are
    not the ones sftc knows; the kernels still compile and run, in memory.
    """


class CertificateWarning(UserWarning):
    """An observer does not satisfy its certificate (built from a user-given gain).

    Examples
    --------
    >>> import warnings, control as ct, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     obs = sftc.observer_from_gain(sys, [[0.0, 0.0], [0.0, 0.0]], Fs=[[1.0], [0.0]],
    ...                                   region=sftc.Disk(0.0, 0.5))
    >>> caught[0].category is sftc.CertificateWarning, obs.certificate.ok
    (True, False)
    """


class OpenLoopModeWarning(UserWarning):
    """A certified observer keeps slow modes that no gain can move.

    Issued by :func:`sftc.design_uio` (and :meth:`sftc.UIODesignProblem.solve`) when an
    unobservable mode of :math:`(\\Sigma\\bar A, \\bar C)` -- an eigenvalue of
    :math:`F = \\Sigma\\bar A - L_1\\bar C` for every gain :math:`L_1` -- has modulus
    at least :data:`sftc.conditions.SLOW_MODE_RADIUS`. The certificate holds (the pole
    lies in the region), but in that direction the observer runs the model open loop and
    its error decays no faster than that mode (the plant's own, for the default ``H``).
    The message names the modes and what would change them (:ref:`theory-open-loop`).

    Examples
    --------
    Three sensors that may all be faulty (``Fs = I``, the default) on a slow plant:

    >>> import warnings, numpy as np, control as ct, sftc
    >>> sys = ct.ss(np.diag([0.9998, 0.9988, 0.9908]), np.ones((3, 1)), np.eye(3), 0,
    ...             dt=1.0)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always", sftc.OpenLoopModeWarning)
    ...     obs = sftc.design_uio(sys)
    >>> [w.category.__name__ for w in caught], obs.certificate.ok
    (['OpenLoopModeWarning'], True)
    """


def require(module, extra):
    """Import optional ``module`` or raise :class:`BackendUnavailableError`.

    Parameters
    ----------
    module : str
        Module name, e.g. ``"picos"``.
    extra : str
        Name of the pip extra that provides it, e.g. ``"picos"``.

    Examples
    --------
    >>> require("math", "all").sqrt(4.0)
    2.0
    >>> require("no_such_module", "picos")
    Traceback (most recent call last):
    ...
    sftc.exceptions.BackendUnavailableError: 'no_such_module' is required for this feature but is not installed; install it with: pip install 'sftc[picos]'
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - exercised by monkeypatching
        raise BackendUnavailableError(
            f"{module!r} is required for this feature but is not installed; "
            f"install it with: pip install 'sftc[{extra}]'"
        ) from exc
