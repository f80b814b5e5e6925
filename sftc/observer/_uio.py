"""The linear unknown input observer (19): see :mod:`sftc.observer`."""


from typing import NamedTuple

import numpy as np

from .. import _kernels
from .._validate import as_matrix, as_vector, check_choice, check_name
from ..descriptor import DescriptorSystem
from ..operating_point import as_operating_point

_F64 = np.dtype(float)

__all__ = ["UnknownInputObserver", "Estimate"]


def _less(value, offset):
    """``value - offset`` for a well-formed vector or batch; ``value`` unchanged otherwise
    (the checks that follow then name the argument)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return value
    if arr.shape[-1:] != offset.shape:
        return value
    return arr - offset


class Estimate(NamedTuple):
    """The observer's estimate at one sample, from :meth:`UnknownInputObserver.correct`.

    Attributes
    ----------
    xhat : ndarray, shape (n,)
        The plant state estimate.
    shat : ndarray, shape (q,)
        The sensor fault estimate.
    r : ndarray, shape (p,)
        The residual: ``y - C xhat`` (``residual="fault"``, what the switch (56) tests)
        or (55) ``y - C xhat - Fs shat`` (``residual="paper"``).
    """

    xhat: np.ndarray
    shat: np.ndarray
    r: np.ndarray


def _hold_nonfinite(outputs, p, nan_policy):
    """Apply ``nan_policy`` to a record of measurements (p, T); other input unchanged."""
    try:
        Y = np.array(outputs, dtype=float)
    except (TypeError, ValueError):
        return outputs  # as_matrix names the problem
    if Y.ndim != 2 or Y.shape[0] != p or np.all(np.isfinite(Y)):
        return outputs
    bad = ~np.isfinite(Y)
    c, k = (int(i) for i in np.argwhere(bad)[0])
    if nan_policy == "raise":
        raise ValueError(f"outputs must be finite; found {Y[c, k]} in channel {c} at sample "
                         f"{k}; use nan_policy='hold' to hold the last finite value")
    first = np.flatnonzero(bad[:, 0])
    if first.size:
        raise ValueError(f"outputs must start finite with nan_policy='hold'; found "
                         f"{Y[int(first[0]), 0]} in channel {int(first[0])} at sample 0")
    idx = np.where(bad, 0, np.arange(Y.shape[1]))
    idx = np.maximum.accumulate(idx, axis=1)
    return np.take_along_axis(Y, idx, axis=1)


class UnknownInputObserver:
    """Linear unknown input observer of eq (19).

    Parameters
    ----------
    descriptor : DescriptorSystem
        The augmented system (18) the observer was designed for.
    L1 : array_like
        Gain, (n+q) x p.
    H : array_like
        Solution of ``H Fs = G_bar``, (n+q) x p.
    P : array_like, optional
        Lyapunov matrix of the certificate.
    gamma : float, optional
        Certified l2 gain bound from the disturbance d to the output error
        ``e_y = C_bar e`` (the residual r): ``sum_k |e_y,k|^2 <= gamma^2 sum_k |d_k|^2``
        from a zero initial error, in the units of y and d; not a per-sample bound and
        not a bound on the state error (None without disturbance).
    certificate : Certificate, optional
    nan_policy : {"raise", "hold"}
        What :meth:`step` does with a non-finite measurement: raise ``ValueError``
        (default), or hold the last finite value of that channel.
    name : str, optional

    Attributes
    ----------
    F, L, L1, L2, H, Sigma, P, gamma, dt, certificate
        As in eqs (19)-(26); ``Sigma = I - H C_bar``, ``F = Sigma A_bar - L1 C_bar``.
    z : ndarray
        Current observer state.

    See Also
    --------
    design_uio : How an observer is designed and certified.
    LipschitzUIO : The observer (41) of Theorem 2.
    SensorFaultCompensator : Residual, threshold and compensation (55)-(56).

    Examples
    --------
    >>> import control as ct, numpy as np, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
    >>> obs.certificate.ok
    True
    >>> bool(np.all(np.abs(obs.poles()) < 0.5))
    True
    """

    def __init__(self, descriptor, L1, H, *, P=None, gamma=None, certificate=None,
                 nan_policy="raise", name=None, operating_point=None):
        if not isinstance(descriptor, DescriptorSystem):
            raise TypeError("descriptor must be an sftc.DescriptorSystem (sftc.augment(sys, "
                            f"Fs)); found {type(descriptor).__name__}")
        self.descriptor = aug = descriptor
        nb, p = aug.nstates, aug.noutputs
        self.L1 = as_matrix("L1", L1, (nb, p))
        self.H = as_matrix("H", H, (nb, p))
        self.Sigma = np.eye(nb) - self.H @ aug.C  # (21)
        self.SA = self.Sigma @ aug.A
        self.F = self.SA - self.L1 @ aug.C  # (26), third condition
        self.L2 = self.F @ self.H  # (26), fourth condition
        self.L = self.L1 + self.L2
        self.SB = self.Sigma @ aug.B
        self.P = None if P is None else np.asarray(P, dtype=float)
        self.gamma = gamma
        self.certificate = certificate
        self.nan_policy = check_choice("nan_policy", nan_policy, ("raise", "hold"))
        self.name = check_name(name) or "uio"
        self.dt = aug.dt
        self._set_operating_point(operating_point)
        self.reset()

    def _set_operating_point(self, operating_point):
        """Take and return absolute signals about ``operating_point`` (None: the
        model's own coordinates); see :mod:`sftc.operating_point`."""
        self.operating_point = op = as_operating_point(
            operating_point, self.nplant, self.ninputs, self.noutputs,
            "the observer's model")
        self._op = None if op is None else (op.y, op.u, np.concatenate(
            [op.x, np.zeros(self.nfaults)]))

    # sizes -------------------------------------------------------------------------
    @property
    def nstates(self):
        """Observer state dimension n + q.

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.nstates
        2
        """
        return self.descriptor.nstates

    @property
    def nmeasurements(self):
        """Number of measurements p the observer reads (the plant's outputs).

        The I/O system of :meth:`to_iosystem` has ``nmeasurements + ncontrols`` inputs.

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.nmeasurements, obs.to_iosystem().ninputs    # y[0], y[1], then u[0]
        (2, 3)
        """
        return self.descriptor.noutputs

    @property
    def ncontrols(self):
        """Number of known plant inputs m the observer reads (``u[j]``).

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.ncontrols
        1
        """
        return self.descriptor.ninputs

    @property
    def noutputs(self):
        """The plant's number of outputs p (= :attr:`nmeasurements`; not the number of
        outputs of :meth:`to_iosystem`, which is ``n + q + 2 p``).

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.noutputs
        2
        """
        return self.descriptor.noutputs

    @property
    def ninputs(self):
        """The plant's number of inputs m (= :attr:`ncontrols`; not the number of inputs
        of :meth:`to_iosystem`, which is ``p + m``).

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.ninputs
        1
        """
        return self.descriptor.ninputs

    @property
    def nplant(self):
        """Plant state dimension n.

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.nplant
        1
        """
        return self.descriptor.nplant

    @property
    def nfaults(self):
        """Number of sensor faults q.

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.nfaults
        1
        """
        return self.descriptor.nfaults

    @property
    def Fs(self):
        """Sensor-fault matrix the observer was designed for (p x q).

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.Fs
        array([[1.],
               [0.]])
        """
        return self.descriptor.Fs

    @property
    def plant_C(self):
        """Output matrix of the plant model (p x n).

        Examples
        --------
        >>> import control as ct, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.plant_C
        array([[1.],
               [1.]])
        """
        return self.descriptor.plant_C

    def poles(self):
        """Eigenvalues of F (the error dynamics (25)).

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> bool(np.all(np.abs(obs.poles()) < 0.5))
        True
        """
        return np.linalg.eigvals(self.F)

    # batch interface of the closed-loop simulator: N runs in lock-step, state explicit.
    # Every estimator the simulator accepts (this UIO, the EKF/UKF baselines) has it.
    # Its measurements are y - D u (the caller subtracts a feedthrough it knows).
    def batch_start(self, N, xbar0, y0):
        """Observer states for N runs whose first estimate is ``xbar0`` (N, n+q), given
        the first measurements ``y0`` (N, p): ``z_0 = xbar0 - H y0``.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> y0 = np.array([[1.2, 1.0], [0.5, 0.5]])        # two runs
        >>> Z = obs.batch_start(2, np.array([[1.0, 0.2], [0.5, 0.0]]), y0)
        >>> obs.batch_correct(Z, y0)                     # the first estimates, xbar0
        array([[1. , 0.2],
               [0.5, 0. ]])
        """
        nz, p = self.H.shape
        xbar0 = np.asarray(xbar0, float)
        y0 = np.asarray(y0, float)
        if self._op is not None and xbar0.shape == (N, nz) and y0.shape == (N, p):
            xbar0, y0 = xbar0 - self._op[2], y0 - self._op[0]
        if xbar0.shape != (N, nz) or y0.shape != (N, p):
            raise ValueError(f"batch_start needs xbar0 of shape ({N}, {nz}) and y0 of shape "
                             f"({N}, {p}); found {xbar0.shape} and {y0.shape}")
        return xbar0 - y0 @ self.H.T

    def batch_correct(self, Z, y):
        """Estimates ``xhat_k = z_k + H y_k`` (19) for a batch, shape (N, n+q).

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.batch_correct(np.zeros((1, 2)), np.array([[1.2, 1.0]]))  # H y
        array([[0. , 1.2]])
        """
        if self._op is None:
            return Z + y @ self.H.T
        return Z + (y - self._op[0]) @ self.H.T + self._op[2]

    def batch_advance(self, Z, xhat, y, u):
        """Next observer states ``z_{k+1} = F z_k + Sigma B u_k + L y_k`` (19).

        ``F z`` is evaluated as ``Sigma A z - L1 (C z)`` (F's definition in (26)): when
        L1 is large and ``C z`` small (the paper's gain), the factored form avoids the
        cancellation of the dense product and its rounding error, which a marginal mode
        of F would otherwise integrate over the run.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> y, u = np.array([[1.2, 1.0]]), np.zeros((1, 1))  # x = 1, fault 0.2
        >>> Z = obs.batch_start(1, np.array([[1.0, 0.2]]), y)
        >>> Z = obs.batch_advance(Z, obs.batch_correct(Z, y), y, u)
        >>> obs.batch_correct(Z, np.array([[1.1, 0.9]])).round(12)  # x = 0.9, fault 0.2
        array([[0.9, 0.2]])
        """
        if self._op is not None:
            y_op, u_op, xbar_op = self._op
            xhat, y, u = xhat - xbar_op, y - y_op, u - u_op
        return self._batch_advance(Z, xhat, y, u)

    def _batch_advance(self, Z, xhat, y, u):
        """:meth:`batch_advance` in the model's deviation coordinates (the transposes
        C-contiguous, made again when a matrix is rebound: bitwise the same numbers)."""
        m = (self.SA, self.descriptor.C, self.L1, self.SB, self.L)
        c = self.__dict__.get("_batch_T")
        if c is None or not all(a is b for a, b in zip(c[0], m)):
            c = self._batch_T = (m, [np.ascontiguousarray(M.T) for M in m])
        SAT, CT, L1T, SBT, LT = c[1]
        return (Z @ SAT - (Z @ CT) @ L1T) + u @ SBT + y @ LT

    def __repr__(self):
        cert = "certified" if (self.certificate is not None and self.certificate.ok) \
            else "NOT certified"
        return (f"{type(self).__name__}(name={self.name!r}, nstates={self.nstates}, "
                f"nmeasurements={self.nmeasurements}, ncontrols={self.ncontrols}, "
                f"gamma={self.gamma}, "
                f"{cert})")

    # stepping ----------------------------------------------------------------------
    def reset(self, initial_state=None):
        """Set the observer state ``z_0`` (default zeros).

        ``initial_state`` is the observer's own state z (as in :meth:`to_iosystem`);
        the first estimate is then ``z_0 + H y_0``.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.reset([0.5, 0.0])
        >>> obs.step([1.2, 1.0], [0.0])                   # z_0 + H y_0
        array([0.5, 1.2])
        """
        if initial_state is None:
            self.z = np.zeros(self.nstates)
        else:
            self.z = as_vector("initial_state", initial_state, self.nstates).copy()
        self._last_y = None
        self._pending = None
        self._prepare_step()

    def _prepare_step(self):
        """Set up :meth:`step`'s fast path (the observer's matrices are read here)."""
        aug = self.descriptor
        self._no_u = np.zeros(0)
        self._hasD = bool(np.any(aug.D))
        self._kstep = None
        if _kernels.numba_available():
            self._pack = _kernels.step_pack(self.H, self.SA, self.L1, aug.C, self.SB,
                                            self.L, aug.D)
            self._kstep = _kernels.get("uio_step")

    def _check_y(self, y):
        p = self.noutputs
        try:
            y = np.asarray(y, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"y must be a real vector of length {p} (measurements); found "
                            f"{type(y).__name__}") from None
        y = y.reshape(-1) if y.ndim <= 1 else y
        if y.shape != (p,):
            raise ValueError(f"y must be a vector of length {p} (measurements); "
                             f"found shape {np.shape(y)}")
        bad = ~np.isfinite(y)
        if np.any(bad):
            if self.nan_policy == "hold" and self._last_y is not None:
                y = np.where(bad, self._last_y, y)
            else:
                idx = int(np.flatnonzero(bad)[0])
                hint = (" (nan_policy='hold' needs a finite first measurement)"
                        if self.nan_policy == "hold" else
                        "; use nan_policy='hold' to hold the last finite value")
                raise ValueError(f"y must be finite; found {y[idx]} in channel {idx}{hint}")
        if self.nan_policy == "hold":  # a copy: a loop may refill the same buffer
            self._last_y = y.copy()
        return y

    def _check_u(self, u):
        m = self.ninputs
        if u is None:
            if m:
                raise ValueError(f"u is required: the plant has {m} input(s)")
            return np.zeros(0)
        return as_vector("u", u, m)

    def _nonlinear_term(self, xhat, u):
        return 0.0

    def step(self, y, u=None):
        """Advance one sample; return the estimate ``[xhat_k; shat_k]`` at time k.

        Parameters
        ----------
        y : array_like
            Measurement ``y_k`` (length p).
        u : array_like, optional
            Known input ``u_k`` (length m; required when m > 0).

        Notes
        -----
        Made for loops that call it once per sample: with 1-D float arrays for ``y`` and
        ``u`` and the ``fast`` extra (numba) installed, one compiled call checks the
        lengths and finiteness and evaluates (19); anything else (lists, other dtypes,
        a non-finite or mis-sized value) takes the checking path, which converts,
        applies ``nan_policy`` or raises as documented. Both paths give the same
        numbers to rounding. The observer's matrices are read by :meth:`reset`; call it
        again after changing them.

        Examples
        --------
        The plant ``x+ = 0.9 x`` from ``x = 0.8``, a fault of 0.2 on sensor 0; the
        observer starts at ``z = 0`` and its poles are at 0 (dead-beat), so the estimate
        is exact from the second sample on:

        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> x = 0.8 * 0.9 ** np.arange(3)
        >>> for k in range(3):
        ...     print(obs.step([x[k] + 0.2, x[k]], [0.0]).round(6))
        [0. 1.]
        [0.72 0.2 ]
        [0.648 0.2  ]
        """
        if self._op is not None:
            y, u = _less(y, self._op[0]), None if u is None else _less(u, self._op[1])
            if u is None and self.ninputs:
                raise ValueError(f"u is required: the plant has {self.ninputs} input(s)")
            return self._step(y, u) + self._op[2]
        return self._step(y, u)

    def _step(self, y, u):
        """:meth:`step` in the model's deviation coordinates."""
        kstep = self._kstep
        if u is None and self._no_u.shape[0] == self.ninputs:
            u = self._no_u
        if (kstep is not None and type(y) is np.ndarray and type(u) is np.ndarray
                and y.dtype == _F64 and u.dtype == _F64 and y.ndim == 1 and u.ndim == 1):
            out = kstep(self._pack, self.z, y, u)
            nz = out.shape[0] // 2
            if nz:
                if self.nan_policy == "hold":  # a copy: a loop may refill its buffer
                    self._last_y = y.copy()
                xhat, self.z = out[:nz], out[nz:]
                self._pending = None
                self._advance_extra(xhat, u)
                return xhat
        y = self._check_y(y)
        u = self._check_u(u)
        y_eff = y - self.descriptor.D @ u if self._hasD else y
        xhat = self.z + self.H @ y_eff  # (19), second line
        self._advance(xhat, y_eff, u)
        return xhat

    def _advance(self, xhat, y_eff, u):
        # (19), first line, with F z = Sigma A z - L1 (C z) as in batch_advance
        z = self.z
        self.z = ((self.SA @ z - self.L1 @ (self.descriptor.C @ z)) + self.SB @ u
                  + self.L @ y_eff)
        self._pending = None
        self._advance_extra(xhat, u)

    def correct(self, y, residual="fault"):
        """The estimate at sample k from ``y_k`` alone: the first half of :meth:`step`.

        In a real loop the control ``u_k`` is computed *from* the estimate at k, so it is
        not known when ``y_k`` arrives: call ``correct(y_k)``, compute ``u_k`` from the
        estimate, then :meth:`predict` ``(u_k)``. The two in order give the numbers of
        ``step(y_k, u_k)`` (to rounding).

        Parameters
        ----------
        y : array_like
            Measurement ``y_k`` (length p); ``nan_policy`` applies as in :meth:`step`.
        residual : {"fault", "paper"}
            Which residual ``r`` to return (see :class:`Estimate`).

        Returns
        -------
        Estimate
            ``(xhat, shat, r)`` at sample k, (19) second line and (55).

        Raises
        ------
        ValueError
            For a model with a feedthrough D from u (``y_k - D u_k`` needs ``u_k``: use
            :meth:`step`), or a bad measurement.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> est = obs.correct([1.0, 0.8])        # x = 0.8, a fault of 0.2 on sensor 0
        >>> u = 1.0 - 0.5 * est.xhat             # a control law on the estimate at k
        >>> obs.predict(u)                       # then advance with u_k
        >>> x1 = 0.9 * 0.8 + float(u[0])         # the plant's next state
        >>> obs.correct([x1 + 0.2, x1]).shat.round(6), est.r.shape
        (array([0.2]), (2,))
        """
        if self._hasD:
            raise ValueError("correct(y) needs a model without feedthrough from u (D = 0): "
                             "the estimate at k uses y_k - D u_k; use step(y, u)")
        Cr = self._residual_C(residual)
        if self._op is not None:
            y = _less(y, self._op[0])
        y = self._check_y(y)
        xhat = self.z + self.H @ y  # (19), second line
        self._pending = (xhat, y)
        n = self.nplant
        x_abs = xhat[:n] if self._op is None else xhat[:n] + self._op[2][:n]
        return Estimate(x_abs.copy(), xhat[n:].copy(), y - Cr @ xhat)

    def predict(self, u=None):
        """Advance to sample k+1 with the known input ``u_k``: the second half of
        :meth:`step`, (19) first line, from the ``y_k`` of the last :meth:`correct`.

        Raises
        ------
        RuntimeError
            Without a :meth:`correct` since the last ``predict``, ``step`` or ``reset``.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> obs.predict([0.0])
        Traceback (most recent call last):
        ...
        RuntimeError: predict(u) advances from the measurement of the last correct(y); call correct(y) first
        """
        if self._pending is None:
            raise RuntimeError("predict(u) advances from the measurement of the last "
                               "correct(y); call correct(y) first")
        xhat, y = self._pending
        if self._op is not None and u is not None:
            u = _less(u, self._op[1])
        self._advance(xhat, y, self._check_u(u))

    def _advance_extra(self, xhat, u):
        """What a subclass adds to ``z_{k+1}`` in :meth:`step` (nothing: (19) is linear)."""

    # whole records -----------------------------------------------------------------
    def _records(self, outputs, inputs, timepts, nan_policy="raise"):
        p, m = self.noutputs, self.ninputs
        Y = as_matrix("outputs", _hold_nonfinite(outputs, p, nan_policy), (p, None))
        T = Y.shape[1]
        if inputs is None:
            if m:
                raise ValueError(f"inputs are required: the plant has {m} input(s)")
            U = np.zeros((0, T))
        else:
            U = as_matrix("inputs", inputs, (m, T), allow_empty=(m == 0))
        if timepts is None:
            dt = 1.0 if self.dt is True else float(self.dt)
            timepts = np.arange(T) * dt
        else:
            timepts = as_vector("timepts", timepts, T)
        return Y, U, timepts

    def _run(self, Y, U, z0, backend="auto"):
        Yeff = Y - self.descriptor.D @ U
        T = Y.shape[1]
        Z = np.empty((self.nstates, T))
        if backend != "numpy" and type(self) is UnknownInputObserver \
                and _kernels.numba_available():
            c = np.ascontiguousarray
            _kernels.get("uio_record")(c(self.SA), c(self.L1), c(self.descriptor.C),
                                       c(self.SB), c(self.L), c(Yeff), c(U),
                                       np.array(z0, float), Z)
            return Z, Yeff
        z = z0
        SA, L1, C = self.SA, self.L1, self.descriptor.C
        SB, L, H = self.SB, self.L, self.H
        for k in range(T):
            Z[:, k] = z
            xhat = z + H @ Yeff[:, k]
            # F z as Sigma A z - L1 (C z), see batch_advance
            z = ((SA @ z - L1 @ (C @ z)) + SB @ U[:, k] + L @ Yeff[:, k]
                 + self._nonlinear_term(xhat, U[:, k]))
        return Z, Yeff

    def estimate(self, outputs, inputs=None, timepts=None, initial_state=None,
                 backend="auto", nan_policy=None):
        """Run the observer over a whole record.

        Parameters
        ----------
        outputs : array_like
            Measurements, shape (p, T) ([signal, time]).
        inputs : array_like, optional
            Known inputs, shape (m, T).
        timepts : array_like, optional
            Sample times (default ``k * dt``).
        initial_state : array_like, optional
            Observer state ``z_0`` (default zeros).
        backend : {"auto", "numpy"}
            ``"auto"`` runs the compiled loop of ``sftc._kernels`` for the linear UIO
            when numba (the ``fast`` extra) is installed; both paths give the same numbers
            to rounding.
        nan_policy : {"raise", "hold"}, optional
            Non-finite measurements: raise ``ValueError`` naming the channel and sample,
            or hold the last finite value of the channel (its first sample must be
            finite); default the observer's own ``nan_policy``.

        Returns
        -------
        control.TimeResponseData
            Outputs ``xhat[i]`` (n), ``shat[j]`` (q), ``yhat[k]`` and ``r[k]`` (p, the
            residual (55)); states ``z[i]``; inputs ``y[k]`` then ``u[j]``.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> x = 0.8 * 0.9 ** np.arange(4)
        >>> res = obs.estimate(np.vstack([x + 0.2, x]), np.zeros((1, 4)))
        >>> res.output_labels
        ['xhat[0]', 'shat[0]', 'yhat[0]', 'yhat[1]', 'r[0]', 'r[1]']
        >>> res.outputs[1].round(6)                      # shat[0]
        array([1. , 0.2, 0.2, 0.2])

        A lost sample of sensor 1, held at its last value:

        >>> Y = np.vstack([x + 0.2, x])
        >>> Y[1, 2] = np.nan
        >>> obs.estimate(Y, np.zeros((1, 4)), nan_policy="hold").inputs[1].round(4)
        array([0.8  , 0.72 , 0.72 , 0.5832])
        """
        import control as ct

        policy = self.nan_policy if nan_policy is None else check_choice(
            "nan_policy", nan_policy, ("raise", "hold"))
        Y, U, timepts = self._records(outputs, inputs, timepts, policy)
        z0 = (np.zeros(self.nstates) if initial_state is None
              else as_vector("initial_state", initial_state, self.nstates))
        if backend not in ("auto", "numpy"):
            raise ValueError(f"backend must be 'auto' or 'numpy'; found {backend!r}")
        Yd, Ud = Y, U
        if self._op is not None:  # the model's deviations in, absolute signals out
            Yd, Ud = Y - self._op[0][:, None], U - self._op[1][:, None]
        Z, Yeff = self._run(Yd, Ud, z0, backend)
        Xhat = Z + self.H @ Yeff
        Yhat = self.descriptor.C @ Xhat + self.descriptor.D @ Ud
        R = Yd - Yhat
        if self._op is not None:
            Xhat, Yhat = Xhat + self._op[2][:, None], Yhat + self._op[0][:, None]
        return ct.TimeResponseData(
            timepts, np.vstack([Xhat, Yhat, R]), Z, np.vstack([Y, U]),
            output_labels=self._output_labels(),
            state_labels=[f"z[{i}]" for i in range(self.nstates)],
            input_labels=self._input_labels(), sysname=self.name,
        )

    def _input_labels(self):
        return ([f"y[{k}]" for k in range(self.noutputs)]
                + [f"u[{j}]" for j in range(self.ninputs)])

    def _output_labels(self):
        n, q, p = self.nplant, self.nfaults, self.noutputs
        return ([f"xhat[{i}]" for i in range(n)] + [f"shat[{j}]" for j in range(q)]
                + [f"yhat[{k}]" for k in range(p)] + [f"r[{k}]" for k in range(p)])

    def _residual_C(self, residual):
        check_choice("residual", residual, ("paper", "fault"))
        C = self.descriptor.C
        if residual == "paper":
            return C
        return np.hstack([self.descriptor.plant_C, np.zeros((C.shape[0], self.nfaults))])

    def to_iosystem(self, name=None, residual="paper"):
        """The observer as a python-control I/O system.

        Inputs are the measurements then the known controls (``y[k]``, ``u[j]``), as in
        ``control.create_estimator_iosystem``; outputs ``xhat[i]``, ``shat[j]``,
        ``yhat[k]``, ``r[k]``; states ``z[i]``. These are the names of every sftc
        block (plant input ``u[j]``, measurements ``y[k]``, compensator output
        ``yc[k]``), so that ``control.interconnect`` connects them by name
        (:func:`sftc.ftc_interconnect` builds the whole loop).

        Parameters
        ----------
        name : str, optional
        residual : {"paper", "fault"}
            ``r[k]``: the residual (55) ``y - C_bar xbar_hat - D u`` (default), or the
            fault-sensitive ``y - C xhat - D u`` of :mod:`sftc.detection`.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5))
        >>> io = obs.to_iosystem()
        >>> io.ninputs, io.noutputs
        (3, 6)
        """
        import control as ct

        check_name(name)
        aug = self.descriptor
        nb, p, m = self.nstates, self.noutputs, self.ninputs
        C, D, H = aug.C, aug.D, self.H
        Cr = self._residual_C(residual)
        CH, CrH = C @ H, Cr @ H
        B_io = np.hstack([self.L, self.SB - self.L @ D])
        C_io = np.vstack([np.eye(nb), C, -Cr])
        D_io = np.vstack([
            np.hstack([H, -H @ D]),
            np.hstack([CH, D - CH @ D]),
            np.hstack([np.eye(p) - CrH, -(D - CrH @ D)]),
        ])
        labels = dict(inputs=self._input_labels(), outputs=self._output_labels(),
                      states=[f"z[{i}]" for i in range(nb)])
        if self._op is None:
            return ct.ss(self.F, B_io, C_io, D_io, dt=self.dt, name=name or self.name,
                         **labels)
        # absolute signals: an affine system, which StateSpace cannot hold
        in_op, out_op = self._io_offsets()

        def updfcn(t, z, uin, params):
            return self.F @ z + B_io @ (np.asarray(uin, float) - in_op)

        def outfcn(t, z, uin, params):
            return C_io @ z + D_io @ (np.asarray(uin, float) - in_op) + out_op

        return ct.nlsys(updfcn, outfcn, dt=self.dt, name=name or self.name, **labels)

    def _io_offsets(self):
        """The operating point of the I/O system's inputs [y; u] and outputs
        [xhat; shat; yhat; r]."""
        y_op, u_op, xbar_op = self._op
        return (np.concatenate([y_op, u_op]),
                np.concatenate([xbar_op, y_op, np.zeros(self.noutputs)]))
