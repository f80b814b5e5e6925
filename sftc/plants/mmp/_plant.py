"""The physical MMP as a batched closed-loop plant, in the case study's units.

:class:`MMPPlant` implements :class:`sftc.simulate.BatchPlant` over the compiled stepper
(:func:`sftc.plants.mmp.mmp_step`): input the paper model's ``u`` (pump speed
``omega = K_u u``, ``K_u = K_V A_h / (1000 D_p)``), disturbance the paper's ``d`` (a load
force of ``DISTURBANCE_FORCE * d`` newtons), outputs position sensors in mm. These unit
conventions are the case study's (:mod:`sftc.casestudy`, which re-exports this class).
"""

import numpy as np

from ..._validate import as_int, check_substeps
from . import _kernels, _parameters, _physics, _stepping
from ._linear import mmp_equilibrium

__all__ = ["MMPPlant", "K_V", "X0_MM", "DISTURBANCE_FORCE"]

#: Velocity gain of the paper model's input row, mm/s per unit of u (B = [Ts K_V, 0, 0]^T).
K_V = 20.0
#: Operating point of the case study: the piston at rest at 1.5 mm.
X0_MM = 1.5
#: Load force in newtons per unit of the paper's disturbance d.
DISTURBANCE_FORCE = 1000.0


class MMPPlant:
    """The physical MMP (:func:`sftc.plants.mmp.mmp_step`) as a batched closed-loop plant.

    Input: the paper model's u (pump speed ``omega = K_u u``); disturbance: the paper's d
    (force ``DISTURBANCE_FORCE * d``); outputs: ``nsensors`` position sensors in mm.

    Parameters
    ----------
    params : MMPParameters, optional
    nsensors : int
        Number of (redundant) position sensors.
    model : {"paper", "reduced"}
        Coordinates of the observer's model: the paper's (x [mm], v [mm/s], 0) in
        absolute terms, or the reduced linearisation's deviations (x [mm], v [mm/s],
        F_net [N]) from the operating point (see :func:`sftc.casestudy.dual_sensor_model`).
    substeps : int
        Sub-steps of the physical integrator per 1-ms sample.

    Attributes
    ----------
    retries : int
        Sub-steps halved by the integrator's step-size control so far, over all
        runs and calls (see :func:`sftc.plants.mmp.mmp_step`).

    Examples
    --------
    >>> plant = MMPPlant(nsensors=2)
    >>> plant.nstates, plant.noutputs
    (4, 2)
    >>> x0 = plant.initial_state()[None]          # a batch of one run
    >>> plant.output(x0).round(3)
    array([[1.5, 1.5]])
    >>> plant.model_state(x0).round(3)
    array([[1.5, 0. , 0. ]])
    """

    def __init__(self, params=None, nsensors=1, model="paper", substeps=None):
        self.params = _parameters._check_params(params)
        self.substeps = check_substeps(substeps) or _stepping.DEFAULT_SUBSTEPS
        nsensors = as_int("nsensors", nsensors)
        self.retries = 0
        self._checked = None  # (params, substeps) whose options have been checked
        self.nstates = 4
        self.noutputs = int(nsensors)
        self.K_u = K_V * self.params.A_h / (1e3 * self.params.D_p)
        self.x_op, ueq = mmp_equilibrium(self.params, position=X0_MM * 1e-3)
        self.model = model
        if model == "paper":
            self.y_op = np.zeros(self.noutputs)
            self.u_op = 0.0
        elif model == "reduced":
            self.y_op = np.full(self.noutputs, X0_MM)
            self.u_op = float(ueq[0]) / self.K_u
        else:
            raise ValueError(f"model must be 'paper' or 'reduced'; found {model!r}")
        A_h, A_r = self.params.A_h, self.params.A_r
        # (x [mm], v [mm/s], F_net [N], P_sum [N]) from (x_p, v_p, P_h, P_r) in SI
        self.T = np.array([[1e3, 0, 0, 0], [0, 1e3, 0, 0], [0, 0, A_h, -A_r], [0, 0, A_r, A_h]])

    def initial_state(self):
        """Physical state (x_p, v_p, P_h, P_r) at rest at the operating point (SI units).

        Examples
        --------
        >>> plant = MMPPlant()
        >>> x0 = plant.initial_state()
        >>> x0.shape, round(float(x0[0]) * 1e3, 3), float(x0[1])
        ((4,), 1.5, 0.0)
        """
        return self.x_op.copy()

    def step(self, x, u, d):
        """Advance a batch of physical states by one 1-ms sample (u: paper input, d: disturbance).

        Examples
        --------
        >>> import numpy as np
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> x1 = plant.step(x0, np.zeros(1), np.zeros(1))
        >>> x1.shape, bool(np.allclose(x1[:, 0], x0[:, 0], atol=1e-6))
        ((1, 4), True)
        """
        self._check_options()
        y, halvings = _stepping._step_batch(
            x, self.K_u * u, DISTURBANCE_FORCE * d, self.params, 1e-3, self.substeps,
            _stepping.DEFAULT_METHOD, _stepping.DEFAULT_MAX_HALVINGS)
        self.retries += halvings
        return y

    def _check_options(self):
        # the options mmp_step checks, once per (params, substeps) in use
        if self._checked is None or self._checked[0] is not self.params \
                or self._checked[1] != self.substeps:
            _parameters._check_params(self.params)
            _stepping._check_step_options(1e-3, self.substeps, _stepping.DEFAULT_METHOD)
            self._checked = (self.params, self.substeps)

    def step_and_jacobian(self, x, u, d, backend="auto"):
        """:meth:`step` and its Jacobians in the state, ``J[i] = d x1[i] / d x[i]``.

        The tangent of the stepper's SDIRK2 sub-steps (those it took, halvings
        included): per stage ``dY = (I - g h J_f(Y))^-1 dc`` with ``J_f`` the
        Jacobian of the right-hand side at the converged stage by central differences
        of relative step 1e-6 (the Newton iteration's own matrix, forward differences
        of step sqrt(eps), would carry 1e-7 of rounding noise into the Jacobian). The
        compiled stepper and the numpy reference (``backend``, as for
        :func:`sftc.plants.mmp.mmp_step`) compute the same states (bitwise those of
        :meth:`step`) and the same Jacobians to the rounding of those differences
        (which amplify the backends' few-ulp differences by 1e6: 1e-10 relative per
        column typically, at most 1e-7 in the tests).

        Parameters
        ----------
        x : ndarray, shape (N, 4)
            Physical states.
        u, d : ndarray, shape (N,)
            The paper model's input and disturbance, as for :meth:`step`.
        backend : {"auto", "numba", "numpy"}

        Returns
        -------
        x1 : ndarray, shape (N, 4)
            The states one sample later (:meth:`step`'s).
        J : ndarray, shape (N, 4, 4)
            Their Jacobians with respect to x (SI units).

        Examples
        --------
        >>> import numpy as np
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> x1, J = plant.step_and_jacobian(x0, np.zeros(1), np.zeros(1))
        >>> bool(np.array_equal(x1, plant.step(x0, np.zeros(1), np.zeros(1))))
        True
        >>> J.shape, round(float(J[0, 0, 0]), 3), bool(0 < J[0, 0, 1] < 1e-3)
        ((1, 4, 4), 1.0, True)
        """
        self._check_options()
        compiled = _stepping._use_compiled(backend)
        if compiled and _stepping._batch_arrays(x, u, d):
            # float arrays of the right shapes: the compiled stepper checks finiteness
            try:
                y, J, _, halvings = _stepping._step_jacobian(
                    x, self.K_u * u, DISTURBANCE_FORCE * d, self.params, 1e-3,
                    self.substeps, _stepping.DEFAULT_MAX_HALVINGS, True)
            except _kernels.NonFiniteInput:
                pass  # the checks below name the input
            else:
                self.retries += halvings
                return y, J
        x = _physics._as_states(x)
        if x.ndim != 2:
            raise ValueError(f"x must have shape (N, 4); found shape {x.shape}")
        w = _physics._as_inputs(self.K_u * np.asarray(u, float), "u", x)
        dd = _physics._as_inputs(DISTURBANCE_FORCE * np.asarray(d, float), "d", x)
        y, J, _, halvings = _stepping._step_jacobian(
            np.ascontiguousarray(x), w, dd, self.params, 1e-3, self.substeps,
            _stepping.DEFAULT_MAX_HALVINGS, compiled)
        self.retries += halvings
        return y, J

    def output(self, x):
        """Readings of the ``nsensors`` position sensors in mm, shape (N, nsensors).

        Examples
        --------
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> plant.output(x0).round(3)
        array([[1.5, 1.5]])
        """
        return (x[:, :1] * 1e3).repeat(self.noutputs, axis=1)

    def position(self, x):
        """True piston position in mm, shape (N,).

        Examples
        --------
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> plant.position(x0).round(3)
        array([1.5])
        """
        return x[:, 0] * 1e3

    def model_state(self, x):
        """States in the observer model's coordinates (see ``model``), shape (N, 3).

        Examples
        --------
        >>> plant = MMPPlant(nsensors=2)
        >>> x0 = plant.initial_state()[None]
        >>> plant.model_state(x0).round(3)
        array([[1.5, 0. , 0. ]])
        >>> MMPPlant(model="reduced").model_state(x0).round(3)
        array([[0., 0., 0.]])
        """
        if self.model == "paper":
            return np.column_stack([x[:, 0] * 1e3, x[:, 1] * 1e3, np.zeros(len(x))])
        return ((x - self.x_op) @ self.T.T)[:, :3]

