r"""The gains ``objective="isolation"`` tries within a region: regional Riccati gains.

Within a pole region the LMIs (31)-(32) return one gain, the one of the largest margin (or
the smallest gamma); the fault-to-noise gap (F4) of :mod:`sftc.bank._gap` is not convex in
the gain, so no LMI maximises it. What :func:`sftc.design_uio_bank` searches instead is a
one-parameter family of gains that every region of the form ``Disk(alpha, r)`` admits:
the stationary Kalman (predictor) gains of the disk-shifted error dynamics. The error of
member i obeys :math:`\bar e_{k+1} = F\bar e_k + \dots`, :math:`F = \Sigma\bar A - L_1\bar
C` (26); the poles of F lie in the disk exactly when those of

.. math::

    \frac{F - \alpha I}{r} = A_s - \frac{L_1}{r}\bar C, \qquad
    A_s = \frac{\Sigma\bar A - \alpha I}{r},

lie in the unit disk. The stationary Kalman gain of :math:`(A_s, \bar C)` with process
covariance :math:`Q_w = w\,(\operatorname{tr}R/p)\,D^2` and measurement covariance R,
:math:`K = A_sXC^T(CXC^T + R)^{-1}` with X the stabilising solution of the discrete
Riccati equation, makes :math:`A_s - K\bar C` stable whenever :math:`(A_s, \bar C)` is
detectable (the modes the sensors do not see lie inside the disk: the existence condition
of the LMI design too), because :math:`Q_w > 0`. So :math:`L_1 = rK` puts the poles of F in
the disk, and it weighs the sensors by their noise R. D is the power-of-two balancing of
:mod:`sftc.lmi.scaling` (the same as the certificate's), so that the weight w is
dimensionless: the process noise in units comparable with the measurement noise.

As :math:`w \to 0` the gain moves only the modes of :math:`A_s` outside the unit circle,
each to its mirror image :math:`1/\bar\lambda` (the minimum-energy gain): the slowest
observer the disk allows, the smallest noise gain. Large w gives fast poles. Slow
observers average the noise; the gap is a ratio of DC fault gain over noise gain, so on
slow plants the small weights win (``tests/test_isolation_design.py``).

The smallest weight tried is 1e-3, not the limit. As w -> 0 the members' fault
estimates stop responding to the noise at all: the joint signal of the joint GLR
(:mod:`sftc.bank.joint`) gets a numerically singular window covariance (on the fully
measured quadruple tank at ``Disk(0.95, 0.045)``: rank 4 of 20 at w = 1e-6, 6 at 1e-4),
its whitener keeps only the directions above 1e-9 of the largest variance, and what is
left no longer tells some hypotheses apart (smallest isolable fault, window 50: 4e13
noise std at w = 1e-6; at ``Disk(0.97, 0.027)`` 3e4 std at w = 1e-4). At w >= 1e-3 the
margins are regular at every default candidate region of both tank plants (0.1-2.3
std), and the gap is within 4 % of its w -> 0 limit (three-tank 797.1 against 826.1,
quadruple tank 99.5 against 100).

Every gain is certified exactly as a given gain is (:func:`sftc.observer_from_gain`: the
disk's Lyapunov matrix, (32) with margin, the poles in the region); one that fails is
dropped, not returned. Departure from the paper: the paper designs the gain by the LMIs
only. This family is the classic prescribed-degree-of-stability Riccati design (Anderson
and Moore, *Optimal Filtering*, 1979, for the disk shift), used here as a second certified
family, not as a replacement: the search keeps the LMIs' gain wherever it is as good.
"""

import warnings

import numpy as np

from ..exceptions import CertificateWarning
from ..regions import Disk

__all__ = ["GAIN_WEIGHTS", "riccati_gain", "fixed_gain_reason", "riccati_members",
           "check_weights"]

#: the weights w of the Riccati gains tried at every region: from nearly the
#: minimum-energy (slowest) gain to one about as fast as the LMIs' (module docstring on
#: why not smaller than 1e-4)
GAIN_WEIGHTS = (1e-3, 1e-2, 1.0)


def check_weights(weights):
    """``weights`` as a tuple of positive finite floats (None: :data:`GAIN_WEIGHTS`)."""
    if weights is None:
        return GAIN_WEIGHTS
    if isinstance(weights, (str, bytes)) or not hasattr(weights, "__iter__"):
        raise TypeError("gain_weights must be a sequence of positive floats (or () for the "
                        f"LMIs' gains only); found {type(weights).__name__}")
    try:
        out = tuple(float(w) for w in weights)
    except (TypeError, ValueError):
        raise TypeError("gain_weights must be a sequence of positive floats; found "
                        f"{weights!r}") from None
    bad = [w for w in out if not (np.isfinite(w) and w > 0)]
    if bad:
        raise ValueError(f"gain_weights must be positive and finite; found {bad}")
    return out


def fixed_gain_reason(region, Dd, options):
    """Why the gain is not searched at ``region`` ("" when it is).

    The Riccati family certifies the stability and pole region of (32) only, so it is
    not tried where the design certifies more: a disturbance bound gamma (31) with
    ``Dd``, or the Lipschitz condition (45); nor outside a disk (the shift is a disk's).
    """
    if Dd is not None:
        return "a disturbance Dd: only the LMIs' gain carries the bound gamma of (31)"
    if options.get("lipschitz") is not None or options.get("nonlinearity") is not None:
        return "a Lipschitz design: only the LMIs' gain carries condition (45)"
    if not isinstance(region, Disk):
        return f"{type(region).__name__} region: the Riccati shift needs a disk"
    return ""


def riccati_gain(observer, region, noise_cov, weight):
    """The gain L1 of the regional Riccati family (module docstring) for ``observer``'s
    descriptor and H, at ``Disk`` ``region``, noise covariance R and weight w.

    Raises ``numpy.linalg.LinAlgError`` or ``ValueError`` where the Riccati equation has
    no stabilising solution (a mode the sensors do not see outside the disk).

    Examples
    --------
    >>> import numpy as np, control as ct, sftc
    >>> sys = ct.ss([[0.99]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.5, 0.45))
    >>> L1 = riccati_gain(obs, sftc.Disk(0.5, 0.45), 1e-2 * np.eye(2), 1e-8)
    >>> F = obs.SA - L1 @ obs.descriptor.C
    >>> bool(sftc.Disk(0.5, 0.45).contains(np.linalg.eigvals(F)).all())
    True
    """
    import scipy.linalg as sla

    from ..lmi.scaling import diagonal_scaling

    SA, C = observer.SA, observer.descriptor.C
    n, p = SA.shape[0], C.shape[0]
    R = np.asarray(noise_cov, float)
    As = (SA - region.center * np.eye(n)) / region.radius
    d = np.diag(diagonal_scaling(SA, C))
    Q = weight * (np.trace(R) / p) * np.diag(d ** 2)
    X = sla.solve_discrete_are(As.T, C.T, Q, R)
    K = np.linalg.solve(C @ X @ C.T + R, C @ X @ As.T).T   # As X C^T (C X C^T + R)^-1
    if not np.all(np.isfinite(K)):
        raise ValueError("the Riccati gain is not finite")
    return region.radius * K


def riccati_members(sys, hyps, members, region, noise_cov, weight, options):
    """Each member re-gained by :func:`riccati_gain` at ``weight`` and certified; None
    where the gain does not exist or its certificate fails (``(observers, reasons)``)."""
    from ..design import observer_from_gain

    out, reasons = [], []
    for i, (Fs, m) in enumerate(zip(hyps, members)):
        try:
            L1 = riccati_gain(m, region, noise_cov, weight)
            with warnings.catch_warnings():
                # a failing certificate drops the gain below; the warning says nothing more
                warnings.simplefilter("ignore", CertificateWarning)
                obs = observer_from_gain(sys, L1, Fs=Fs, region=region, H=m.H,
                                         margin=options.get("margin"),
                                         nan_policy=options.get("nan_policy", "raise"))
        except (np.linalg.LinAlgError, ValueError) as exc:
            out.append(None)
            reasons.append(f"member {i}: no Riccati gain ({exc})")
            continue
        if not obs.certificate.ok:
            out.append(None)
            reasons.append(f"member {i}: certificate fails "
                           f"({'; '.join(obs.certificate.failures)})")
            continue
        obs.name = m.name
        out.append(obs)
        reasons.append("")
    return out, reasons
