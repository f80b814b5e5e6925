"""The case study's shared pieces: conventions, the dual-sensor model, the configuration.

Used by :mod:`sftc.casestudy.configurations` and :mod:`sftc.casestudy.triplex` (which
import this module and not each other).
"""

from dataclasses import dataclass, field

import numpy as np

from ..plants.mmp import DISTURBANCE_FORCE, K_V, X0_MM, MMPPlant

__all__ = ["K_V", "X0_MM", "DISTURBANCE_FORCE", "THRESHOLD", "CONFIGURATIONS",
           "PAPER_VALUES", "dual_sensor_model", "Configuration", "DUAL_REGION", "RUNS"]

#: Threshold k of (56) of the case study, in mm: above the drift of the open-loop paper
#: observer under the paper's disturbance over 15 s (about 0.04 mm), below the smallest
#: nonzero value of the fault (58) (0.25 mm). A property of this plant and scenario, not a
#: default for others (:func:`sftc.simulate_closed_loop` requires a threshold).
THRESHOLD = 0.05
#: Names of the case-study configurations, in the order of the documentation.
CONFIGURATIONS = ("paper", "paper-mismatch", "dual-sensor", "triplex")

#: The paper's Tables 2 and 3, as printed: e_ckmax [mm] and performance [%] per
#: window [0.2,5], [5,9], [0.2,9], [9,15].
PAPER_VALUES = {
    (False, False): {"e_ckmax": [1.194, 0.6074, 1.194, 0.7511], "performance": [20.67, 34.9, 27.79, 24.89]},
    (True, False): {"e_ckmax": [0.0194, 0.0149, 0.0194, 0.7515], "performance": [98.06, 98.51, 98.26, 24.50]},
    (False, True): {"e_ckmax": [1.1181, 0.7154, 1.1181, 1.1188], "performance": [25.46, 28.46, 26.96, -11.88]},
    (True, True): {"e_ckmax": [0.3961, 0.3003, 0.3961, 0.8654], "performance": [73.60, 69.97, 71.76, 13.46]},
}



def dual_sensor_model(params=None):
    """Reduced linear model of the physical MMP for the dual-sensor observer.

    Linearisation (:func:`sftc.plants.mmp.linearize_mmp`, ZOH at 1 ms) at rest at
    x_p = 1.5 mm, in the coordinates (x [mm], v [mm/s], F_net = A_h P_h - A_r P_r [N],
    P_sum = A_r P_h + A_h P_r [N]). The P_sum mode (z = 0.99998) is nearly unobservable
    from position and its couplings into the other three rows are below 1e-4; placing it
    in a disk would need huge gains and a P with condition number ~1e7 (the SDP then
    fails), so it is truncated: the observer model is (x, v, F_net). Input: the paper's u
    (scaled by K_u); Dd: the force disturbance per unit of the paper's d.

    Returns
    -------
    (control.StateSpace, ndarray)
        The model with two position outputs, and Dd (3 x 1).

    Examples
    --------
    >>> sys, Dd = dual_sensor_model()
    >>> sys.nstates, sys.ninputs, sys.noutputs, sys.dt, Dd.shape
    (3, 1, 2, 0.001, (3, 1))
    """
    import control as ct

    from ..plants import mmp

    plant = MMPPlant(params, nsensors=2, model="reduced")
    lin = mmp.linearize_mmp(plant.params, plant.x_op, plant.u_op * plant.K_u,
                            outputs=("position",))
    T = plant.T
    A = T @ np.asarray(lin.A) @ np.linalg.inv(T)
    B = T @ np.asarray(lin.B)
    A3, Bu, Bd = A[:3, :3], B[:3, :1] * plant.K_u, B[:3, 1:] * DISTURBANCE_FORCE
    C = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    sys = ct.ss(A3, Bu, C, 0, dt=1e-3, states=["x_mm", "v_mms", "F_N"], inputs=["u"],
                outputs=["y[0]", "y[1]"], name="mmp_reduced")
    return sys, Bd


@dataclass
class Configuration:
    """A plant, its observer and the facts about them that the report needs.

    Examples
    --------
    >>> from sftc.casestudy import build_configuration
    >>> cfg = build_configuration("paper")
    >>> isinstance(cfg, Configuration), cfg.name, isinstance(cfg.notes, list)
    (True, 'paper', True)
    """

    name: str
    plant: object
    observer: object
    Fs: np.ndarray
    certified: bool
    notes: list = field(default_factory=list)


DUAL_REGION = (0.5, 0.45)


# runs of one batch: (sftc, disturbance, faulty)
RUNS = ((False, False, True), (True, False, True), (False, True, True), (True, True, True),
        (True, False, False), (True, True, False))

