"""Loads every compiled kernel of the laws (numba njit, cache=True) before a simulation.

A kernel is compiled at its first call, or loaded from numba's cache (the package's
`__pycache__`, or ~/.cache/numba for a read-only install): about 0.6 s for the first and
10-70 ms for each further one, which, paid mid-run, would stall the tick that first needs
it (the hybrid law's at contact, say). `load_kernels` calls each once, on the types the
systems give them, while the diagram is built (tests/test_kernels.py checks that a
simulation then compiles nothing more).

Loaded kernels are a large graph of Python objects that the cyclic garbage collector would
walk at every full collection and at exit (~0.3 s: a Ctrl-C'd run took that much longer to
end); the first `load_kernels` of a process moves everything then alive out of its reach
(gc.freeze).
"""

import gc

import numpy as np

from ..control import laws as control_laws
from ..control.laws import ImpedanceSettings
from ..model import motion, rigid_body_terms, surfaces, task_space
from ..model.arm import ArmDynamics, joint_limits
from ..model.motion import DesiredMotion
from ..model.surfaces import SurfaceGeometry
from ..systems import observer, safety

MODULES = (control_laws, motion, observer, rigid_body_terms, safety, surfaces, task_space)


def load_kernels(dynamics: ArmDynamics, surface: SurfaceGeometry, nullspace_joint: int,
                 q: np.ndarray):
    """Calls every kernel once at the configuration q (moving) on `surface`."""
    plant = dynamics.plant
    q = np.asarray(q, dtype=float)
    qdot = np.linspace(-0.5, 0.5, len(q))
    terms = dynamics.evaluate(q, qdot)
    ts = task_space.compute_task_space(terms, surface, nullspace_joint)
    s = ImpedanceSettings(K_x=control_laws.stiffness_matrix(1000.0, 100.0), damping_ratio=0.7,
                          nullspace_joint=nullspace_joint, q_v_des=0.0,
                          nullspace_stiffness=10.0, nullspace_damping=1.0)
    desired = DesiredMotion(p=terms.p, R=terms.R, v=np.zeros(3), w=np.zeros(3),
                            a=np.zeros(3), alpha=np.zeros(3))
    wrench = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 10.0])
    F_ext = task_space.task_forces_of_wrench(ts.J_bar_inv, terms.J, wrench)
    tau, _ = control_laws.hybrid_torque(terms, ts, desired, 10.0, F_ext, 0.0, s)
    control_laws.impedance_torque(terms, ts, desired, 0.0, 5.0, s, 0.0)
    control_laws.predicted_constraint_force(terms, ts, tau, F_ext)
    control_laws.hybrid_constraint_force(terms, ts, 10.0, np.zeros(5), 0.0, F_ext)
    control_laws.conventional_loop_step(np.zeros(2), 3.0, 10.0, 1.0, 1e-3, 0.2,
                                        np.array([0.5, 0.01, 20.0, 1.0, 5.0]))
    control_laws.advance_integral(0.0, 1.0, 1e-3, 1.0, 5.0, 1.0, 20.0, 5.0)
    control_laws.force_pi(3.0, 10.0, 0.1, 0.5, 20.0)
    control_laws.modal_damping(ts.Lambda_y, ts.Lambda_y, 0.7)  # (the general branch)
    # (The trajectories call it on C-order arrays and on Drake's rotation matrices, in
    # Fortran order.)
    R_C, R_F = np.ascontiguousarray(terms.R), np.asfortranarray(terms.R)
    for R, R_des in ((R_C, R_C), (R_C, R_F), (R_F, R_F)):
        motion.orientation_error(R, R_des)
    observer.observer_update(terms.M, qdot, terms.Mdot, terms.C_qdot, terms.g, terms.J,
                             np.zeros(len(q)), tau, np.r_[np.zeros(3 * len(q)), 1.0],
                             np.zeros(len(q)), np.full(len(q), 0.9), 1e-3, True, True, 1e-3)
    limits = joint_limits(plant)
    safety.within_limits(np.r_[q, qdot], tau, wrench, limits["velocity"], limits["torque"],
                         100.0)
    # The frames of the other surfaces (every surface kernel is loaded alike).
    for other in (surfaces.CylinderGeometry(np.zeros(3), [1.0, 0.0, 0.0], 0.1, [0.0, 0.0, 1.0]),
                  surfaces.SphereGeometry(np.zeros(3), 0.1)):
        other.local_frame(np.array([0.0, 0.0, 0.2]), np.ones(3))
    # The kernels that the others call, once from Python too (the tests call them so).
    I6 = np.eye(6)
    control_laws.impedance_wrench(I6, I6, np.ones(6), np.ones(6))
    control_laws.task_torque(terms.g, ts.J_bar, np.ones(7))
    control_laws.motion_force(ts.M_x.copy(), np.ones(5), s.K_x, np.eye(5), np.ones(5),
                              np.ones(5), np.ones(5))
    control_laws.nullspace_force(0.1, 0.0, 0.2, 10.0, 1.0)
    control_laws.conventional_force(10.0, 1.0, 0.0, 0.0, 0.5, 0.01, 20.0)
    surfaces._frame_columns(np.ones(3), np.ones(3), np.ones(3))
    task_space.coriolis_x_product(ts.J_bar_inv, ts.J_bar_inv_dot, terms.M, np.ones(5),
                                  np.ones(7))
    task_space.task_frame_map(ts.S)
    task_space.damped_inverse(ts.J_bar, 1e4)
    task_space.damped_spd_inverse(ts.Lambda_y, 1e4)
    observer.generalized_momentum(terms.M, qdot)
    observer.momentum_rate_model(terms.g, terms.CT_qdot, True)
    observer.external_torque_over_step(qdot, qdot, qdot, qdot, qdot, 1e-3)
    observer.observer_step(qdot, qdot, np.full(len(q), 0.9))
    observer.mean_step_torque(qdot, qdot, True)
    observer.wrench_from_joint_torque(terms.J, qdot, 1e-3)
    if gc.get_freeze_count() == 0:
        gc.freeze()


def kernels_cached() -> bool:
    """Whether numba's cache holds every kernel for the sources as they are: false after
    an install or an update, when the first `load_kernels` compiles them all (about a
    minute on a free core, once; later processes load them in about a second). Read from
    numba's cache index, whose stamp is the source file's; where that cannot be read it
    answers true (nothing is announced)."""
    from numba.core.registry import CPUDispatcher

    try:
        return all(bool(d._cache._cache_file._load_index())
                   for module in MODULES for d in vars(module).values()
                   if isinstance(d, CPUDispatcher))
    except (AttributeError, OSError):  # (numba's private layout changed)
        return True
