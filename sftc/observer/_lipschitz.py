"""The Lipschitz unknown input observer (41): see :mod:`sftc.observer`."""

import numpy as np

from .._validate import check_name, nonlinearity_value
from ._uio import UnknownInputObserver

__all__ = ["LipschitzUIO"]


class LipschitzUIO(UnknownInputObserver):
    """Unknown input observer for Lipschitz nonlinear systems, eq (41).

    Adds :math:`\\Sigma\\bar\\phi(\\hat x_k, u_k)` to the update of (19), where
    ``nonlinearity(x, u)`` returns :math:`\\phi(x_k, u_k) \\in R^n` of (37).

    Parameters
    ----------
    descriptor, L1, H, P, gamma, certificate, nan_policy, name
        As for :class:`UnknownInputObserver`.
    nonlinearity : callable
        ``phi(x, u) -> array of length n`` with x the plant-state estimate.
    lipschitz : float, optional
        The certified Lipschitz constant zeta of (38).
    epsilon : float, optional
        The S-procedure multiplier of (45).
    G_phi, H_phi : ndarray, optional
        The structure ``phi = G_phi psi``, ``||dpsi|| <= lipschitz ||H_phi dx||`` that
        the certificate checks (None: the identity, the paper's (40)); see
        :func:`sftc.design_uio`.

    See Also
    --------
    UnknownInputObserver : The linear observer (19).
    design_uio : Its design, with nonlinearity= and lipschitz=.

    Examples
    --------
    >>> import control as ct, numpy as np, sftc
    >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
    >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5),
    ...                       lipschitz=0.01, nonlinearity=lambda x, u: 0.01 * np.sin(x))
    >>> obs
    LipschitzUIO(name='uio', nstates=2, nmeasurements=2, ncontrols=1, gamma=None, certified)
    """

    def __init__(self, descriptor, L1, H, *, nonlinearity, lipschitz=None, epsilon=None,
                 G_phi=None, H_phi=None, **kwargs):
        if not callable(nonlinearity):
            raise TypeError("nonlinearity must be callable phi(x, u) -> R^n; "
                            f"found {type(nonlinearity).__name__}")
        self.nonlinearity = nonlinearity
        self.lipschitz = lipschitz
        self.epsilon = epsilon
        self.G_phi, self.H_phi = G_phi, H_phi
        super().__init__(descriptor, L1, H, **kwargs)
        self.Sphi = self.Sigma[:, : self.nplant]

    def _phi(self, x, u):
        return nonlinearity_value(self.nonlinearity(x, u), self.nplant, x, u)

    def _nonlinear_term(self, xhat, u):
        return self.Sphi @ self._phi(xhat[: self.nplant], u)

    def _advance_extra(self, xhat, u):
        # (41): z_{k+1} gains Sigma phi(xhat_k, u_k); the rest of step is the linear UIO's
        self.z = self.z + self._nonlinear_term(xhat, u)

    def batch_advance(self, Z, xhat, y, u):
        """As for the linear UIO, plus ``Sigma phi(xhat_k, u_k)`` of (41), run by run.

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5),
        ...                       lipschitz=0.01, nonlinearity=lambda x, u: 0.01 * np.sin(x))
        >>> y = np.ones((3, 2))
        >>> Z = obs.batch_start(3, np.zeros((3, 2)), y)
        >>> obs.batch_advance(Z, obs.batch_correct(Z, y), y, np.zeros((3, 1))).shape
        (3, 2)
        """
        return super().batch_advance(Z, xhat, y, u)

    def _batch_advance(self, Z, xhat, y, u):
        Zn = super()._batch_advance(Z, xhat, y, u)
        n = self.nplant
        return Zn + np.stack([self.Sphi @ self._phi(xhat[i, :n], u[i]) for i in range(len(Z))])

    def to_iosystem(self, name=None, residual="paper"):
        """The observer as a ``control.NonlinearIOSystem`` (same signals and
        ``residual`` option as the linear one).

        Examples
        --------
        >>> import control as ct, numpy as np, sftc
        >>> sys = ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=0.1)
        >>> obs = sftc.design_uio(sys, Fs=[[1.0], [0.0]], region=sftc.Disk(0.0, 0.5),
        ...                       lipschitz=0.01, nonlinearity=lambda x, u: 0.01 * np.sin(x))
        >>> io = obs.to_iosystem()
        >>> type(io).__name__, io.input_labels
        ('NonlinearIOSystem', ['y[0]', 'y[1]', 'u[0]'])
        """
        import control as ct

        check_name(name)
        aug = self.descriptor
        p = self.noutputs
        C, D, H = aug.C, aug.D, self.H
        Cr = self._residual_C(residual)

        in_op, out_op = self._io_offsets() if self._op is not None else (0.0, 0.0)

        def split(uin):
            uin = np.asarray(uin, dtype=float).reshape(-1) - in_op
            y, u = uin[:p], uin[p:]
            return y - D @ u, u

        def updfcn(t, z, uin, params):
            y_eff, u = split(uin)
            xhat = z + H @ y_eff
            return (self.F @ z + self.SB @ u + self.L @ y_eff
                    + self.Sphi @ self._phi(xhat[: self.nplant], u))

        def outfcn(t, z, uin, params):
            y_eff, u = split(uin)
            xhat = z + H @ y_eff
            yhat = C @ xhat + D @ u
            r = y_eff - Cr @ xhat
            return np.concatenate([xhat, yhat, r]) + out_op

        return ct.nlsys(updfcn, outfcn, dt=self.dt, name=name or self.name,
                        inputs=self._input_labels(), outputs=self._output_labels(),
                        states=[f"z[{i}]" for i in range(self.nstates)])
