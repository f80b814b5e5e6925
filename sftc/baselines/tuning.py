"""The one tuning rule of the Kalman baselines (:func:`~sftc.baselines.kalman_tuning`).

R from the measurement noise and the sensor resolution, ``R = (sigma_v^2 + delta^2 / 12)
I``; Q from the disturbance and a model-error allowance, ``Q_x = d_rms^2 D_d D_d^T + mu r
C^+ C^+T + eps I`` and ``Q_s = (rho dt)^2 I`` for the fault's random walk; ``P0 = Q``
(twice the fault block). See :mod:`sftc.baselines` for the filters.

Nothing defaults to the case study's units: the fault rate is always asked for (no model
says how fast a sensor fault of the user's plant grows), and the resolution is needed
only when there is no measurement noise to set R. The case study's values (mm, mm/s) are
:data:`DEFAULT_FAULT_RATE` and :data:`DEFAULT_RESOLUTION`, which its campaigns pass.
"""

from dataclasses import dataclass

import numpy as np

from .._validate import as_matrix, positive_scalar

__all__ = ["KalmanTuning", "kalman_tuning", "model_matrices", "DEFAULT_FAULT_RATE",
           "DEFAULT_RESOLUTION"]

#: The case study's expected rate of change of a sensor fault, in mm/s (its campaigns
#: pass it; not a default of the rule, whose units are the user's): the library's typical
#: fault size (0.75 mm, the plateau of the paper's fault (58) and the default of
#: :func:`sftc.faults.make_fault`) reached in 0.1 s, i.e. 7.5 mm/s.
DEFAULT_FAULT_RATE = 7.5

#: The case study's sensor resolution, in mm (1 um for its position sensors; its
#: campaigns pass it; not a default of the rule): quantisation noise of variance
#: ``resolution**2 / 12``, the floor of R.
DEFAULT_RESOLUTION = 1e-3


@dataclass(frozen=True, eq=False)
class KalmanTuning:
    """Covariances of the augmented filter and their rule.

    Attributes
    ----------
    Q : ndarray, shape (n+q, n+q)
        Process-noise covariance of ``[x; s]``.
    R : ndarray, shape (p, p)
        Measurement-noise covariance.
    P0 : ndarray, shape (n+q, n+q)
        Covariance of the initial estimate.
    rule : dict
        The inputs of the rule (noise std, disturbance RMS, fault rate, resolution, dt).

    Examples
    --------
    Made by :func:`kalman_tuning`, or directly:

    >>> import numpy as np
    >>> tun = KalmanTuning(Q=np.eye(2), R=np.eye(1), P0=np.eye(2), rule={})
    >>> tun.Q.shape, tun.R.shape, tun.P0.shape
    ((2, 2), (1, 1), (2, 2))
    """

    Q: np.ndarray
    R: np.ndarray
    P0: np.ndarray
    rule: dict


def kalman_tuning(sys, Fs, Dd=None, *, noise_std=0.0, disturbance_rms=0.0,
                  fault_rate=None, resolution=None, model_error=1.0, fault_dynamics=None):
    """Tune Q, R and P0 by the uniform rule of the baselines.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time model of the plant (n states, p outputs), ``dt`` set.
    Fs : array_like, shape (p, q)
        Sensor-fault matrix.
    Dd : array_like, shape (n, nd), optional
        Disturbance matrix of the model (no disturbance when omitted).
    noise_std : float
        Standard deviation of the measurement noise (the scenario's), >= 0, units of y.
    disturbance_rms : float
        RMS value ``sqrt(E[d^2])`` of each disturbance channel, >= 0. For the paper's
        ``d = a U[0, 1)`` it is ``a / sqrt(3)``.
    fault_rate : float
        Expected rate of change of the fault, units of y per second, > 0; required
        (a fault of size b building up over T seconds: b / T; the case study's is
        :data:`DEFAULT_FAULT_RATE`, 7.5 mm/s).
    resolution : float, optional
        Sensor resolution, > 0, units of y: quantisation noise ``resolution**2 / 12``
        added to R. None (default): no quantisation term, then ``noise_std`` must be
        > 0 (else R would be 0). The case study's is :data:`DEFAULT_RESOLUTION`.
    model_error : float
        Weight ``mu`` of the model-error term (>= 0; 0 trusts the model exactly).
    fault_dynamics : array_like, shape (q, q), optional
        ``A_s`` of the fault model; identity (random walk) by default.

    Returns
    -------
    KalmanTuning

    Notes
    -----
    With sample time ``dt``, the rule is

    .. math::

        R &= r I_p, \\quad r = \\sigma_v^2 + \\delta^2 / 12, \\\\
        Q &= \\mathrm{diag}\\big(d_{rms}^2 D_d D_d^T + \\mu\\, r\\, C^+ C^{+T}
             + \\epsilon_x I_n,\\; (\\rho\\, dt)^2 I_q\\big), \\\\
        P_0 &= Q + \\mathrm{diag}(0_n, (\\rho\\, dt)^2 I_q)

    with :math:`\\sigma_v` the measurement-noise std, :math:`\\delta` the sensor
    resolution (quantisation noise), :math:`d_{rms}` the disturbance RMS (a nonzero mean
    is treated as noise, hence the second moment), :math:`\\rho` the fault's expected rate
    of change (the random walk moves by about :math:`\\rho\\, dt` per sample),
    :math:`C^+` the pseudo-inverse of C and :math:`\\mu` = ``model_error``: the model is
    allowed, per sample, an unmodelled move of the measured states as large as the
    sensor noise (:math:`\\mu = 1`; without it a Kalman filter on a linearised model
    trusts the model more than the healthy sensors and puts the model error into the
    fault estimate), and :math:`\\epsilon_x = 10^{-6}\\, \\delta^2/12` a floor that keeps
    Q and P positive definite (needed by the UKF's Cholesky factor); without a
    resolution, :math:`\\delta = 0` and the floor is :math:`10^{-6}\\, \\sigma_v^2`. The
    initial covariance is one step of process noise (two for the fault): the simulations
    start the estimators at the true state with zero fault (``observer_initial="exact"``),
    as they start the UIO. Nothing depends on the fault that will actually happen; one rule
    serves every configuration and scenario.

    Examples
    --------
    >>> import control as ct
    >>> sys = ct.ss([[1.0]], [[1.0]], [[1.0], [1.0]], 0, dt=1e-3)
    >>> tun = kalman_tuning(sys, [[1.0], [0.0]], noise_std=0.01, fault_rate=2.0,
    ...                     resolution=1e-3)
    >>> round(float(tun.R[0, 0]), 10), round(float(tun.Q[1, 1]), 12)  # 0.01^2 + 1e-6 / 12
    (0.0001000833, 4e-06)
    >>> round(float(tun.Q[0, 0]), 10)       # model error: r C+ C+^T = r / 2
    5.00417e-05
    """
    A, B, C, dt = model_matrices(sys)
    n, p = A.shape[0], C.shape[0]
    Fs = as_matrix("Fs", Fs, (p, None))
    q = Fs.shape[1]
    if q > p:
        raise ValueError(f"Fs must have at most p = {p} columns (faults); found {q}")
    Dd = np.zeros((n, 0)) if Dd is None else as_matrix("Dd", Dd, (n, None), allow_empty=True)
    sv = positive_scalar("noise_std", noise_std, allow_zero=True)
    drms = positive_scalar("disturbance_rms", disturbance_rms, allow_zero=True)
    if fault_rate is None:
        raise ValueError(
            "fault_rate is required: the expected rate of change of a sensor fault in "
            "units of y per second (the fault's random walk moves by about fault_rate * "
            "dt per sample; a fault of size b building up over T s gives b / T; the case "
            "study's, in mm/s, is sftc.baselines.DEFAULT_FAULT_RATE = 7.5); found None")
    rho = positive_scalar("fault_rate", fault_rate)
    res = positive_scalar("resolution", resolution, allow_none=True)
    if res is None and sv == 0:
        raise ValueError(
            "resolution is required when noise_std = 0: R = (noise_std**2 + "
            "resolution**2 / 12) I would be 0; give the sensor resolution (> 0, units of "
            "y) or the measurement-noise std noise_std > 0; found noise_std=0, "
            "resolution=None")
    mu = positive_scalar("model_error", model_error, allow_zero=True)
    if fault_dynamics is not None:
        as_matrix("fault_dynamics", fault_dynamics, (q, q))
    quant = sv ** 2 if res is None else res ** 2 / 12.0  # the floor's variance
    r_var = sv ** 2 if res is None else sv ** 2 + res ** 2 / 12.0
    qs = (rho * dt) ** 2
    Cp = np.linalg.pinv(C)
    Qx = (drms ** 2 * (Dd @ Dd.T) + mu * r_var * (Cp @ Cp.T)
          + 1e-6 * quant * np.eye(n))
    Qx = 0.5 * (Qx + Qx.T)
    Q = np.zeros((n + q, n + q))
    Q[:n, :n] = Qx
    Q[n:, n:] = qs * np.eye(q)
    P0 = Q.copy()
    P0[n:, n:] += qs * np.eye(q)
    rule = {"noise_std": sv, "disturbance_rms": drms, "fault_rate": rho,
            "resolution": res, "model_error": mu, "dt": dt}
    return KalmanTuning(Q=Q, R=r_var * np.eye(p), P0=P0, rule=rule)


def model_matrices(sys):
    """(A, B, C, dt) of a discrete StateSpace with D = 0, checked."""
    for attr in ("A", "B", "C", "D", "dt"):
        if not hasattr(sys, attr):
            raise TypeError(f"sys must be a control.StateSpace; found {type(sys).__name__}")
    dt = sys.dt
    if dt is None or dt is True or dt == 0:
        raise ValueError(f"sys must be discrete time with a numeric dt; found dt={dt!r}")
    if np.any(np.asarray(sys.D) != 0):
        raise ValueError("sys must have D = 0 (the estimate at time k is formed before "
                         "u_k is known); found a nonzero D")
    A = as_matrix("sys.A", sys.A)
    B = as_matrix("sys.B", sys.B, (A.shape[0], None), allow_empty=True)
    C = as_matrix("sys.C", sys.C, (None, A.shape[0]))
    return A, B, C, float(dt)
