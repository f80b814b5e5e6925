"""The physical MMP over one sample, as the model of a Kalman filter.

:class:`MMPFilterModel` gives the nonlinear-plant baselines (``ekf-nl``, ``ukf-nl``;
:meth:`sftc.baselines.FaultEKF.from_plant`) what the linear ones take from the UIO's
model: a transition, its Jacobian, the measurement matrix and the disturbance input,
here of the physical model (1)-(11) of :mod:`sftc.plants.mmp`:

- **state**: the four physical states ``(x_p, v_p, P_h, P_r)`` in the filter's
  coordinates ``z = S (x - x_ref)``, ``S = diag(1e3, 1e3, 1e-6, 1e-6)``: millimetres,
  mm/s and MPa, deviations from a reference state ``x_ref`` (the plant's operating
  point ``x_op`` with its position moved to ``y_op / 1000``, so that the loop's
  measurement ``y - y_op`` is exactly ``C z``). The scaling keeps the covariances
  within a few decades of each other (in SI units the pressure and position variances
  differ by 1e24, beyond what a Cholesky factor resolves);
- **transition** :meth:`~MMPFilterModel.transition`: the plant's own stepper over one
  sample (``plant.step``: :func:`sftc.plants.mmp.mmp_step`, used through its public
  interface, so that end stops, the cavitation floor and step-size control of the
  stepper are in the filter's model too) at the control input ``u + u_op`` and zero
  disturbance (the disturbance is process noise), with the filter's own sub-steps:
  :data:`FILTER_SUBSTEPS` = 1 SDIRK2 step per 1-ms sample by default, where the
  simulated plant takes 4 (8 in campaigns; ``substeps=None``: the plant's own, bitwise
  its simulation); a run whose step does not converge at that (where a diverging
  filter's estimate left the physical range) is stepped again with up to
  :data:`MAX_REFINE` times the sub-steps. A filter run in real time integrates its model at the sample rate;
  and a filter whose model is bitwise the simulator it is tested on is tested on an
  "inverse crime", a model error of exactly zero. Along a closed-loop run of the
  ``dual-sensor`` case study the one-sample error of the 1-sub-step model against 16
  sub-steps is (4.7e-6 mm, 0.011 mm/s, 1.1e-5 MPa, 7.8e-5 MPa) rms, 0.3 % to 18 % of
  the process-noise standard deviations of the tuning rule. In a campaign (140 runs,
  20 seeds of the seven faults), against the model with the plant's own 8 sub-steps, the
  ``ekf-nl`` and ``ukf-nl`` metrics moved by a median 1e-5 relative (at most 0.4 %;
  detection delays and false alarms unchanged) for a third of the cost per sample
  (14.8 -> 5.2 us per run and step for ``ekf-nl``, 41.6 -> 13.5 us for ``ukf-nl``);
- **Jacobian** :meth:`~MMPFilterModel.jacobian`: by default (``jacobian="tangent"``)
  the tangent of the stepper's map, carried through the SDIRK2 sub-steps it takes
  (:meth:`sftc.plants.mmp.MMPPlant.step_and_jacobian`): per stage
  ``dY = (I - g h J_f(Y))^-1 dc`` with ``J_f`` the Jacobian of the right-hand side at
  the converged stage by central differences of relative step 1e-6 (the stepper's
  Newton matrix, forward differences of step sqrt(eps), would put 1e-7 of rounding
  noise into the filter's Jacobian: the few ulps by which two evaluations of nearly
  the same state differ, amplified), composed over the accepted sub-steps. It is
  computed with the transition, about 3 times the cost of one stepper call where
  central differences of the map cost 9 (the state and 8 perturbed states).
  ``jacobian="central"``: central differences of the map with the step
  :data:`FD_STEP` = 1e-4 in every coordinate (0.1 um, 0.1 um/s, 100 Pa), all perturbed
  states of all runs in one call of the stepper (the stepper is an implicit SDIRK2 solved by Newton to 1e-8 in units of
  1 cm, 0.1 m/s, 1 MPa, so its output carries an iteration error far below the
  perturbation). The tests compare both with a fourth-order Richardson extrapolation
  of central differences (steps 1e-3 and 5e-4): they agree with it to 1e-5 relative
  per column away from the valves' switching points (``tests/test_baselines.py``). A
  complex step cannot pass through the compiled stepper, and the map is not analytic
  where a valve switches.
- **disturbance input** ``MMPFilterModel.Dd``: the derivative of the map with
  respect to the loop's disturbance ``d`` (central difference, step 1e-3) at the
  reference state, the ``D_d`` of the tuning rule :func:`sftc.baselines.kalman_tuning`.

The model knows everything the plant simulation knows except the disturbance and the
measurement noise; the UIO's and the linear baselines' model is a 3-state linearisation.

Examples
--------
>>> from sftc.plants.mmp import MMPPlant
>>> model = MMPFilterModel(MMPPlant(nsensors=2, model="reduced"))
>>> model.nstates, model.C.tolist()
(4, [[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
>>> z1 = model.transition(np.zeros((1, 4)), np.zeros((1, 1)))   # at rest: stays
>>> bool(np.abs(z1).max() < 1e-6)
True
"""

import copy
import numbers

import numpy as np

__all__ = ["MMPFilterModel", "FD_STEP", "FILTER_SUBSTEPS", "MAX_REFINE", "STATE_SCALE",
           "JACOBIANS"]

#: Scaling of the filter coordinates: (x_p, v_p, P_h, P_r) in mm, mm/s, MPa, MPa.
STATE_SCALE = np.array([1e3, 1e3, 1e-6, 1e-6])

#: Central-difference step of :meth:`MMPFilterModel.jacobian`, in filter coordinates.
FD_STEP = 1e-4

_D_STEP = 1e-3  # step in the loop's disturbance d for MMPFilterModel.Dd

#: Sub-steps per sample of the filter's model (:class:`MMPFilterModel`): one SDIRK2 step
#: per 1-ms sample (the simulated plant takes :data:`sftc.plants.mmp.DEFAULT_SUBSTEPS`).
FILTER_SUBSTEPS = 1

#: A run whose model step does not converge is stepped again with 2, 4, ... up to this
#: many times the model's sub-steps (:class:`MMPFilterModel`) before the error is raised.
MAX_REFINE = 8

#: The Jacobian rules of :class:`MMPFilterModel`.
JACOBIANS = ("tangent", "central")

_SCALE_RATIO = STATE_SCALE[:, None] / STATE_SCALE[None, :]  # [i, j] = S_i / S_j


class MMPFilterModel:
    """The physical MMP plant over one sample, in scaled deviation coordinates.

    Parameters
    ----------
    plant : sftc.plants.mmp.MMPPlant
        The simulated plant: its ``step(x, u, d)`` (physical states, the loop's input
        and disturbance), ``noutputs`` position sensors in mm, ``x_op``, ``y_op`` and
        ``u_op``.
    fd_step : float, optional
        Central-difference step of the Jacobian in filter coordinates
        (default :data:`FD_STEP`), for ``jacobian="central"``.
    jacobian : {"tangent", "central"}
        The Jacobian of the transition: the tangent of the stepper's sub-steps
        (default; needs the plant's ``step_and_jacobian``) or central differences.
    substeps : int or None
        Sub-steps of the model's stepper per sample (default :data:`FILTER_SUBSTEPS`,
        one): the model steps a copy of ``plant`` (an
        :class:`sftc.plants.mmp.MMPPlant`) with these sub-steps. A run whose step does
        not converge there (the stepper's own halvings included; it happens where a
        diverging filter's estimate has left the physical range, e.g. 2000 MPa) is
        stepped again, alone, with 2, 4, ... :data:`MAX_REFINE` times the sub-steps;
        the other runs keep their numbers, bitwise. None: ``plant``'s own ``step`` as
        it is (any plant with the interface above), whose errors are raised.

    Attributes
    ----------
    plant : object
        The model's stepper: the copy of the given plant with ``substeps`` sub-steps
        (its ``retries`` count the model's halvings, not the simulation's), or the
        plant itself for ``substeps=None``.
    x_ref : ndarray, shape (4,)
        Physical state at ``z = 0``.
    C : ndarray, shape (p, 4)
        ``y - y_op = C z`` for every sensor (no offset).
    Dd : ndarray, shape (4, 1)
        Sensitivity of the transition to the disturbance d at ``z = 0``.
    dt : float
        Sample time (1 ms).

    Examples
    --------
    >>> from sftc.plants.mmp import MMPPlant
    >>> model = MMPFilterModel(MMPPlant())
    >>> model.model_state(model.x_ref[None]).tolist()
    [[0.0, 0.0, 0.0, 0.0]]
    >>> J = model.jacobian(np.zeros((1, 4)), np.zeros((1, 1)))
    >>> J.shape, bool(0 < J[0, 0, 1] < 1e-3)   # dx/dv: below Ts, the speed decays
    ((1, 4, 4), True)
    """

    nstates = 4
    ninputs = 1

    def __init__(self, plant, fd_step=FD_STEP, jacobian="tangent", substeps=FILTER_SUBSTEPS):
        for attr in ("step", "noutputs", "x_op", "y_op", "u_op"):
            if not hasattr(plant, attr):
                raise TypeError("plant must be a physical MMP plant (sftc.plants.mmp.MMPPlant) "
                                f"with step, noutputs, x_op, y_op, u_op; found "
                                f"{type(plant).__name__} without {attr!r}")
        if isinstance(fd_step, bool) or not isinstance(fd_step, numbers.Real) \
                or not np.isfinite(fd_step) or fd_step <= 0:
            raise ValueError(f"fd_step must be a positive finite number; found {fd_step!r}")
        if jacobian not in JACOBIANS:
            raise ValueError(f"jacobian must be one of {', '.join(map(repr, JACOBIANS))}; "
                             f"found {jacobian!r}")
        if jacobian == "tangent" and not callable(getattr(plant, "step_and_jacobian", None)):
            raise TypeError(f"jacobian='tangent' needs the plant's step_and_jacobian; "
                            f"{type(plant).__name__} has none (use jacobian='central')")
        self.plant = _with_substeps(plant, substeps)
        # the finer copies a failed run is stepped again with, by factor (built when
        # needed); None: the plant's own step, whose errors are raised
        self._finer = None if substeps is None else {}
        self.fd_step = float(fd_step)
        self.jacobian_rule = jacobian
        plant = self.plant
        p = int(plant.noutputs)
        y_op = np.asarray(plant.y_op, float).reshape(-1)
        if y_op.shape != (p,) or np.ptp(y_op) != 0:
            raise ValueError("plant.y_op must repeat one position (mm) for every sensor; "
                             f"found {y_op!r}")
        self.x_ref = np.array(plant.x_op, float)
        self.x_ref[0] = y_op[0] * 1e-3
        self.u_op = float(plant.u_op)
        self.C = np.zeros((p, 4))
        self.C[:, 0] = 1.0
        self.dt = float(getattr(plant, "dt", 1e-3))
        z0, u0 = np.zeros((2, 4)), np.zeros((2, 1))
        z1 = self.transition(z0, u0, d=np.array([_D_STEP, -_D_STEP]))
        self.Dd = ((z1[0] - z1[1]) / (2 * _D_STEP))[:, None]

    def __repr__(self):
        return (f"MMPFilterModel(noutputs={self.C.shape[0]}, "
                f"jacobian={self.jacobian_rule!r}, fd_step={self.fd_step:g}, "
                f"substeps={getattr(self.plant, 'substeps', None)})")

    @property
    def noutputs(self):
        """Number of position sensors p.

        Examples
        --------
        >>> from sftc.plants.mmp import MMPPlant
        >>> MMPFilterModel(MMPPlant(nsensors=2)).noutputs
        2
        """
        return self.C.shape[0]

    def model_state(self, x):
        """Filter coordinates ``S (x - x_ref)`` of physical states x (N, 4).

        Examples
        --------
        >>> from sftc.plants.mmp import MMPPlant
        >>> model = MMPFilterModel(MMPPlant())
        >>> x = model.x_ref + np.array([1e-3, 0.0, 1e5, 0.0])
        >>> model.model_state(x[None]).round(6).tolist()
        [[1.0, 0.0, 0.1, 0.0]]
        """
        return (np.asarray(x, float) - self.x_ref) * STATE_SCALE

    def physical_state(self, z):
        """Physical states ``x_ref + z / S`` of filter coordinates z (N, 4).

        Examples
        --------
        >>> from sftc.plants.mmp import MMPPlant
        >>> model = MMPFilterModel(MMPPlant())
        >>> bool(np.allclose(model.physical_state(np.zeros((1, 4)))[0], model.x_ref))
        True
        """
        return self.x_ref + np.asarray(z, float) / STATE_SCALE

    def transition(self, z, u, d=None):
        """States one sample later, z (M, 4), u (M, 1) the loop's input deviation.

        Parameters
        ----------
        z : ndarray, shape (M, 4)
            Filter coordinates.
        u : ndarray, shape (M, 1)
            Control input minus ``u_op`` (what the closed loop gives estimators).
        d : ndarray, shape (M,), optional
            Disturbance (zero: the filter's nominal model).

        Returns
        -------
        ndarray, shape (M, 4)

        Raises
        ------
        FloatingPointError
            When the stepper does not converge (from :func:`sftc.plants.mmp.mmp_step`).

        Examples
        --------
        >>> from sftc.plants.mmp import MMPPlant
        >>> model = MMPFilterModel(MMPPlant())
        >>> z = model.transition(np.zeros((2, 4)), np.array([[0.0], [1.0]]))
        >>> bool(z[1, 1] > 0.0)                  # positive input: the piston speeds up
        True
        """
        z = np.asarray(z, float)
        M = z.shape[0]
        d = np.zeros(M) if d is None else np.asarray(d, float)
        x = self._step("step", self.physical_state(z), np.asarray(u, float)[:, 0] + self.u_op,
                       d)
        return self.model_state(x)

    def _step(self, name, x, w, d):
        """``plant.<name>(x, w, d)`` (``step`` or ``step_and_jacobian``); when it fails,
        run by run, the failed runs again with more sub-steps (internal)."""
        call = getattr(self.plant, name)
        try:
            return call(x, w, d)
        except FloatingPointError:
            if self._finer is None:
                raise
        # run by run: the stepper's numbers of a run do not depend on the other runs
        outs = [self._step_run(name, call, x[i:i + 1], w[i:i + 1], d[i:i + 1])
                for i in range(x.shape[0])]
        if name == "step":
            return np.concatenate(outs)
        return np.concatenate([o[0] for o in outs]), np.concatenate([o[1] for o in outs])

    def _step_run(self, name, call, x, w, d):
        try:
            return call(x, w, d)
        except FloatingPointError as exc:
            first = exc
        factor = 2
        while factor <= MAX_REFINE:
            if factor not in self._finer:
                self._finer[factor] = _with_substeps(self.plant, factor * self.plant.substeps)
            try:
                return getattr(self._finer[factor], name)(x, w, d)
            except FloatingPointError:
                factor *= 2
        raise first

    def jacobian(self, z, u):
        """Jacobians of :meth:`transition` in z, shape (M, 4, 4).

        ``jacobian="tangent"``: the tangent of the stepper's sub-steps in filter
        coordinates, ``S J_x S^-1`` with ``J_x`` of
        :meth:`sftc.plants.mmp.MMPPlant.step_and_jacobian`; ``"central"``:
        ``J[:, i, j] = (f(z + h e_j) - f(z - h e_j))_i / (2 h)``, ``h = fd_step``, the
        8 M perturbed states through the stepper in one call.

        Examples
        --------
        >>> from sftc.plants.mmp import MMPPlant
        >>> model = MMPFilterModel(MMPPlant())
        >>> J = model.jacobian(np.zeros((3, 4)), np.zeros((3, 1)))
        >>> J.shape, round(float(J[0, 0, 0]), 3)
        ((3, 4, 4), 1.0)
        """
        return self.transition_and_jacobian(z, u)[1]

    def transition_and_jacobian(self, z, u):
        """:meth:`transition` and :meth:`jacobian` from one call of the stepper.

        Examples
        --------
        >>> from sftc.plants.mmp import MMPPlant
        >>> model = MMPFilterModel(MMPPlant())
        >>> z1, J = model.transition_and_jacobian(np.zeros((1, 4)), np.zeros((1, 1)))
        >>> z1.shape, J.shape
        ((1, 4), (1, 4, 4))
        """
        z = np.asarray(z, float)
        u = np.asarray(u, float)
        M, n, h = z.shape[0], 4, self.fd_step
        if self.jacobian_rule == "tangent":
            x1, Jx = self._step("step_and_jacobian", self.physical_state(z),
                                u[:, 0] + self.u_op, np.zeros(M))
            return self.model_state(x1), Jx * _SCALE_RATIO
        # rows: z, then z + h e_j (j = 0..3), then z - h e_j
        Z = np.repeat(z[None], 2 * n + 1, axis=0)
        j = np.arange(n)
        Z[1 + j, :, j] += h
        Z[1 + n + j, :, j] -= h
        F = self.transition(Z.reshape(-1, n), np.tile(u, (2 * n + 1, 1))).reshape(
            2 * n + 1, M, n)
        J = ((F[1:n + 1] - F[n + 1:]) / (2 * h)).transpose(1, 2, 0)  # J[m, i, j]
        return F[0], J

    def linearization(self):
        """(A, B) of the transition at ``z = 0``, ``u = 0`` (for the tuning rule).

        Examples
        --------
        >>> from sftc.plants.mmp import MMPPlant
        >>> A, B = MMPFilterModel(MMPPlant()).linearization()
        >>> A.shape, B.shape, bool(B[1, 0] > 0)
        ((4, 4), (4, 1), True)
        """
        A = self.jacobian(np.zeros((1, 4)), np.zeros((1, 1)))[0]
        hu = 1e-3
        z1 = self.transition(np.zeros((2, 4)), np.array([[hu], [-hu]]))
        return A, ((z1[0] - z1[1]) / (2 * hu))[:, None]


def _with_substeps(plant, substeps):
    """``plant``, or a copy of the MMP plant stepping with ``substeps`` (internal)."""
    if substeps is None:
        return plant
    from .._validate import check_substeps
    from ..plants.mmp import MMPPlant

    substeps = check_substeps(substeps)
    if not isinstance(plant, MMPPlant):
        raise TypeError(f"substeps={substeps} needs an sftc.plants.mmp.MMPPlant, whose copy "
                        f"the model steps; found {type(plant).__name__} (pass substeps=None "
                        "to use its own step)")
    model = copy.copy(plant)
    model.substeps = substeps
    model.retries = 0
    model._checked = None
    return model
