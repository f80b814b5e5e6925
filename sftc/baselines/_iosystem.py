"""The Kalman baselines as python-control I/O systems (``to_iosystem``).

:class:`KalmanIOSystem` gives :class:`~sftc.baselines.FaultEKF` and
:class:`~sftc.baselines.FaultUKF` the signals of
:meth:`sftc.UnknownInputObserver.to_iosystem`: inputs ``y[k]`` then ``u[j]``, outputs
``xhat[i]``, ``shat[j]``, ``yhat[k]``, ``r[k]``, so that ``control.interconnect`` connects
them by name in place of the UIO (:func:`sftc.ftc_interconnect`). Each sample is one
:meth:`~sftc.baselines.FaultEKF.step`: the output at k is the posterior after the update
with ``y_k``; the state update is that update followed by the prediction with ``u_k``,
both by the filterpy object that ``step`` uses, so the responses are the same numbers.

The state of the system is the filter's prior: the mean ``xbar[i]`` (n+q) and the
covariance ``P[i,j]`` ((n+q)^2, row-major), and for the UKF also its propagated sigma
points ``sigma[l,i]`` ((2(n+q)+1) (n+q)): filterpy's unscented update forms the
cross-covariance from those points, not from P (which also holds Q).
"""

import numpy as np

from .._validate import as_vector, check_choice, check_name

__all__ = ["KalmanIOSystem"]


class KalmanIOSystem:
    """``to_iosystem`` and its state vector for the augmented Kalman filters (mixin)."""

    def _io_state_labels(self):
        nb = self.nstates
        labels = [f"xbar[{i}]" for i in range(nb)]
        labels += [f"P[{i},{j}]" for i in range(nb) for j in range(nb)]
        if self._kind == "ukf":
            labels += [f"sigma[{k},{i}]" for k in range(2 * nb + 1) for i in range(nb)]
        return labels

    def _io_state(self, f):
        """The flat state of filterpy object ``f``."""
        parts = [np.asarray(f.x, float).reshape(-1), np.asarray(f.P, float).reshape(-1)]
        if self._kind == "ukf":
            parts.append(np.asarray(f.sigmas_f, float).reshape(-1))
        return np.concatenate(parts)

    def _io_filter(self, X):
        """A filterpy object holding the flat state ``X``."""
        nb = self.nstates
        X = np.asarray(X, float).reshape(-1)
        f = self._new_filter(X[:nb])
        f.P = X[nb:nb + nb * nb].reshape(nb, nb).copy()
        if self._kind == "ukf":
            f.sigmas_f = X[nb + nb * nb:].reshape(2 * nb + 1, nb).copy()
        return f

    def iosystem_state(self, initial_state=None):
        """The state of :meth:`to_iosystem` for a filter started by
        :meth:`~sftc.baselines.FaultEKF.reset`.

        Parameters
        ----------
        initial_state : array_like, optional
            Initial estimate ``[x_0; s_0]`` (default 0), with covariance ``P0``.

        Returns
        -------
        ndarray
            Mean, covariance (row-major) and, for the UKF, sigma points, flat.

        Examples
        --------
        >>> import control as ct
        >>> from sftc.baselines import FaultEKF
        >>> ekf = FaultEKF(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=1e-3),
        ...                [[1.0], [0.0]], noise_std=0.01, fault_rate=1.0)
        >>> ekf.iosystem_state([1.0, 0.0]).shape    # 2 means, 2 x 2 covariance
        (6,)
        """
        x0 = np.zeros(self.nstates) if initial_state is None else as_vector(
            "initial_state", initial_state, self.nstates)
        return self._io_state(self._new_filter(x0))

    def to_iosystem(self, name=None, residual="paper"):
        """The filter as a ``control.NonlinearIOSystem``.

        Inputs ``y[k]``, ``u[j]``; outputs ``xhat[i]``, ``shat[j]`` (the posterior
        estimate at k), ``yhat[k]`` and ``r[k]``, as
        :meth:`sftc.UnknownInputObserver.to_iosystem`; states the prior mean
        ``xbar[i]``, covariance ``P[i,j]`` and (UKF) sigma points ``sigma[l,i]``, whose
        initial value is :meth:`iosystem_state`. One sample is one
        :meth:`~sftc.baselines.FaultEKF.step`.

        Parameters
        ----------
        name : str, optional
            Default: the filter's name.
        residual : {"paper", "fault"}
            ``r[k]``: ``y - C_bar xbar_hat`` (default, as the UIO's residual (55)) or the
            fault-sensitive ``y - C xhat``.

        Returns
        -------
        control.NonlinearIOSystem

        Examples
        --------
        >>> import control as ct, numpy as np
        >>> from sftc.baselines import FaultEKF
        >>> ekf = FaultEKF(ct.ss([[0.9]], [[1.0]], [[1.0], [1.0]], 0, dt=1e-3),
        ...                [[1.0], [0.0]], noise_std=0.01, fault_rate=1.0)
        >>> io = ekf.to_iosystem()
        >>> io.input_labels, io.output_labels
        (['y[0]', 'y[1]', 'u[0]'], ['xhat[0]', 'shat[0]', 'yhat[0]', 'yhat[1]', 'r[0]', 'r[1]'])
        >>> T = np.arange(3) * 1e-3
        >>> resp = ct.input_output_response(io, T, np.zeros((3, 3)), ekf.iosystem_state())
        >>> resp.outputs.shape
        (6, 3)
        """
        import control as ct

        check_name(name)
        check_choice("residual", residual, ("paper", "fault"))
        p, n, q = self.noutputs, self.nplant, self.nfaults
        Cbar = self.Cbar
        Cr = Cbar if residual == "paper" else np.hstack([self.C, np.zeros((p, q))])

        def signals(uin):
            uin = np.asarray(uin, float).reshape(-1)
            return uin[:p], uin[p:]

        def updfcn(t, X, uin, params):
            y, u = signals(uin)
            f = self._io_filter(X)
            self._update(f, y)
            self._predict(f, u)
            return self._io_state(f)

        def outfcn(t, X, uin, params):
            y, _ = signals(uin)
            xhat = np.array(self._update(self._io_filter(X), y), float)
            return np.concatenate([xhat, Cbar @ xhat, y - Cr @ xhat])

        inputs = ([f"y[{k}]" for k in range(p)]
                  + [f"u[{j}]" for j in range(self.ninputs)])
        outputs = ([f"xhat[{i}]" for i in range(n)] + [f"shat[{j}]" for j in range(q)]
                   + [f"yhat[{k}]" for k in range(p)] + [f"r[{k}]" for k in range(p)])
        return ct.nlsys(updfcn, outfcn, dt=self.dt, name=name or self.name, inputs=inputs,
                        outputs=outputs, states=self._io_state_labels())
