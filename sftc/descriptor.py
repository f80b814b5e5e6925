"""Sensor-fault augmented descriptor system, eq (18) (and (39) for the nonlinear case).

The plant (17) is a discrete-time ``control.StateSpace``

.. math::

    x_{k+1} = A x_k + B u_k + D_d d_k, \\qquad y_k = C x_k + D u_k + F_s s_k

with n states, m inputs, p outputs, q sensor faults (``Fs`` is p x q of full column rank,
q <= p) and an optional disturbance matrix ``Dd`` (n x d). Stacking the fault with the
state, :math:`\\bar x_k = [x_k; s_k] \\in R^{n+q}`, gives the descriptor form (18)

.. math::

    \\bar E \\bar x_{k+1} = \\bar A \\bar x_k + \\bar B u_k + \\bar G s_k + \\bar D_d d_k,
    \\qquad y_k = \\bar C \\bar x_k + D u_k

with :math:`\\bar E = \\mathrm{diag}(I_n, 0_q)`, :math:`\\bar A = \\mathrm{diag}(A, -I_q)`,
:math:`\\bar B = [B; 0]`, :math:`\\bar C = [C, F_s]`, :math:`\\bar D_d = [D_d; 0]`,
:math:`\\bar G = [0; I_q]`.

Departure from the paper: the paper writes (18) with q = p and ``Fs`` square; here q <= p
is general (the one-sensor case q = p is ill-posed, see :mod:`sftc.conditions`). The
paper also omits the feedthrough D; it is carried here and subtracted from y.
"""

from dataclasses import dataclass

import numpy as np

from ._validate import as_matrix

__all__ = ["DescriptorSystem", "augment"]


@dataclass(frozen=True, eq=False)
class DescriptorSystem:
    """Sensor-fault augmented descriptor system of eq (18).

    Attributes
    ----------
    E, A, B, C, G, Dd : ndarray
        The barred matrices of eq (18): shapes (n+q, n+q), (n+q, n+q), (n+q, m),
        (p, n+q), (n+q, q), (n+q, d).
    D : ndarray
        Feedthrough of the plant, p x m (not in the paper; subtracted from y).
    Fs : ndarray
        Sensor-fault matrix, p x q.
    plant_A, plant_B, plant_C, plant_Dd : ndarray
        The plant's own matrices of eq (17).
    dt : float or True
        Sampling time of the plant.

    Examples
    --------
    >>> import control as ct, sftc
    >>> aug = sftc.augment(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
    ...                    Fs=[[1.0], [0.0]])
    >>> aug
    DescriptorSystem(nplant=1, nfaults=1, noutputs=2, ninputs=1, ndisturbances=0, dt=0.1)
    >>> aug.E
    array([[1., 0.],
           [0., 0.]])
    >>> aug.has_disturbance
    False
    """

    E: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    G: np.ndarray
    Dd: np.ndarray
    D: np.ndarray
    Fs: np.ndarray
    plant_A: np.ndarray
    plant_B: np.ndarray
    plant_C: np.ndarray
    plant_Dd: np.ndarray
    dt: object

    @property
    def nstates(self):
        """Augmented state dimension n + q.

        Examples
        --------
        >>> import control as ct, sftc
        >>> aug = sftc.augment(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
        ...                    Fs=[[1.0], [0.0]])
        >>> aug.nstates
        2
        """
        return self.A.shape[0]

    @property
    def nplant(self):
        """Plant state dimension n.

        Examples
        --------
        >>> import control as ct, sftc
        >>> aug = sftc.augment(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
        ...                    Fs=[[1.0], [0.0]])
        >>> aug.nplant
        1
        """
        return self.plant_A.shape[0]

    @property
    def nfaults(self):
        """Number of sensor faults q.

        Examples
        --------
        >>> import control as ct, sftc
        >>> aug = sftc.augment(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
        ...                    Fs=[[1.0], [0.0]])
        >>> aug.nfaults
        1
        """
        return self.Fs.shape[1]

    @property
    def noutputs(self):
        """Number of measurements p.

        Examples
        --------
        >>> import control as ct, sftc
        >>> aug = sftc.augment(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
        ...                    Fs=[[1.0], [0.0]])
        >>> aug.noutputs
        2
        """
        return self.C.shape[0]

    @property
    def ninputs(self):
        """Number of known inputs m.

        Examples
        --------
        >>> import control as ct, sftc
        >>> aug = sftc.augment(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
        ...                    Fs=[[1.0], [0.0]])
        >>> aug.ninputs
        1
        """
        return self.B.shape[1]

    @property
    def ndisturbances(self):
        """Number of disturbance channels d (0 when there is none).

        Examples
        --------
        >>> import control as ct, sftc
        >>> aug = sftc.augment(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
        ...                    Fs=[[1.0], [0.0]])
        >>> aug.ndisturbances
        0
        """
        return self.Dd.shape[1]

    @property
    def has_disturbance(self):
        """True when ``Dd`` has at least one nonzero column.

        Examples
        --------
        >>> import control as ct, sftc
        >>> aug = sftc.augment(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1),
        ...                    Fs=[[1.0], [0.0]])
        >>> aug.has_disturbance
        False
        """
        return self.Dd.shape[1] > 0 and bool(np.any(self.Dd != 0))

    def __repr__(self):
        return (
            f"DescriptorSystem(nplant={self.nplant}, nfaults={self.nfaults}, "
            f"noutputs={self.noutputs}, ninputs={self.ninputs}, "
            f"ndisturbances={self.ndisturbances}, dt={self.dt})"
        )


def check_sys(sys):
    import control as ct

    if not isinstance(sys, ct.StateSpace):
        raise TypeError(
            f"sys must be a discrete-time control.StateSpace; found {type(sys).__name__}"
        )
    if not sys.isdtime(strict=True):
        raise ValueError(
            f"sys must be discrete-time (dt > 0 or dt=True); found dt={sys.dt!r}. "
            "Discretise it first, e.g. with sys.sample(Ts)."
        )
    if sys.nstates == 0:
        raise ValueError("sys must have at least one state; found nstates=0")
    for name in ("A", "B", "C", "D"):
        mat = np.asarray(getattr(sys, name), dtype=float)
        if not np.all(np.isfinite(mat)):
            raise ValueError(f"sys.{name} must have finite entries; found non-finite values")
    return sys


def check_Fs(Fs, p):
    """Validate the sensor-fault matrix (default ``I_p``); return it as p x q."""
    if Fs is None:
        return np.eye(p)
    Fs = as_matrix("Fs", Fs, (p, None))
    q = Fs.shape[1]
    if q > p:
        raise ValueError(
            f"Fs must have at most p = {p} columns (q <= p sensor faults); found q = {q}"
        )
    zero = [int(j) for j in np.flatnonzero(~np.any(Fs != 0, axis=0))]
    if zero:
        raise ValueError(
            f"Fs must have nonzero columns (one fault direction each); found column(s) "
            f"{zero} zero: drop them (a sensor that cannot fail needs no column)"
        )
    rank = np.linalg.matrix_rank(Fs)
    if rank < q:
        raise ValueError(
            f"Fs must have full column rank (rank {q}); found rank {rank}: its fault "
            "directions are linearly dependent (e.g. two coincide), merge them"
        )
    return Fs


def check_Dd(Dd, n):
    """Validate the disturbance matrix; ``None`` means no disturbance (n x 0)."""
    if Dd is None:
        return np.zeros((n, 0))
    return as_matrix("Dd", Dd, (n, None), allow_empty=True)


def augment(sys, Fs=None, Dd=None):
    """Build the sensor-fault augmented descriptor system, eq (18).

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time plant (17) with n states, m inputs and p outputs.
    Fs : array_like, optional
        Sensor-fault matrix, p x q with q <= p and full column rank. Default ``I_p``
        (every sensor may be faulty).
    Dd : array_like, optional
        Disturbance matrix, n x d. Default: no disturbance.

    Returns
    -------
    DescriptorSystem
        With ``E``, ``A``, ``B``, ``C``, ``G``, ``Dd`` of eq (18).

    Raises
    ------
    TypeError, ValueError
        If ``sys`` is not a discrete-time StateSpace, or a matrix has the wrong shape,
        non-finite entries, or ``Fs`` is rank deficient or has more columns than rows.

    See Also
    --------
    uio_conditions : Diagnose the augmented system before a design.
    design_uio : Design an observer for it.

    Notes
    -----
    .. math::

        \\bar E = \\begin{bmatrix} I_n & 0 \\\\ 0 & 0_q \\end{bmatrix},\\;
        \\bar A = \\begin{bmatrix} A & 0 \\\\ 0 & -I_q \\end{bmatrix},\\;
        \\bar C = [C \\;\\; F_s],\\;
        \\bar G = \\begin{bmatrix} 0 \\\\ I_q \\end{bmatrix}

    The second block row reads ``0 = -s_k + s_k``: the fault is a free signal.

    References
    ----------
    Eq (18) and (39) of the paper (with q = p there).

    Examples
    --------
    >>> import control as ct, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> aug = sftc.augment(sys, Fs=[[1.0], [0.0]])
    >>> aug.nstates, aug.nfaults
    (2, 1)
    >>> aug.C
    array([[1., 1.],
           [1., 0.]])
    """
    sys = check_sys(sys)
    A = np.asarray(sys.A, dtype=float)
    B = np.asarray(sys.B, dtype=float)
    C = np.asarray(sys.C, dtype=float)
    D = np.asarray(sys.D, dtype=float)
    n, p = A.shape[0], C.shape[0]
    Fs = check_Fs(Fs, p)
    Dd = check_Dd(Dd, n)
    q = Fs.shape[1]
    E_bar = np.block([[np.eye(n), np.zeros((n, q))], [np.zeros((q, n)), np.zeros((q, q))]])
    A_bar = np.block([[A, np.zeros((n, q))], [np.zeros((q, n)), -np.eye(q)]])
    B_bar = np.vstack([B, np.zeros((q, B.shape[1]))])
    C_bar = np.hstack([C, Fs])
    G_bar = np.vstack([np.zeros((n, q)), np.eye(q)])
    Dd_bar = np.vstack([Dd, np.zeros((q, Dd.shape[1]))])
    return DescriptorSystem(
        E=E_bar, A=A_bar, B=B_bar, C=C_bar, G=G_bar, Dd=Dd_bar, D=D, Fs=Fs,
        plant_A=A, plant_B=B, plant_C=C, plant_Dd=Dd, dt=sys.dt,
    )
