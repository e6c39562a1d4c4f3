"""The control laws of the seed, one function per equation, compiled (numba `njit`, cached
on disk): the compiled functions on arrays are the laws; the functions on `RobotTerms` and
`TaskSpace` (`hybrid_torque`, `impedance_torque`, ...) unpack them for the systems and tests.

- Cartesian impedance and the conventional force loop: eq. (3)-(6);
- the model-based constraint force: eq. (14);
- the hybrid force-impedance law: eq. (15), (16), (19), footnote 5 for the null space;
- the optional PI force term: eq. (20).

Conventions (task_space.py): task coordinates y = (Phi, x) with Phi along the inward surface
normal; F^ext and F^des are forces the robot exerts on the surface, positive when pressing.
The LeafSystems in controllers.py and force_pi.py only read ports and call these functions.
"""

import dataclasses as dc
import functools

import numpy as np

from ..model.arm import RobotTerms
from ..model.compiled import kernel, read_only, warm_up
from ..model.motion import DesiredMotion, orientation_error
from ..model.task_space import (I_PHI, I_V, NUM_TASK, TaskSpace, coriolis_direction,
                                coriolis_x_product, task_forces_of_wrench)


@dc.dataclass
class TaskErrors:
    """Errors and desired rates in the task coordinates y = (Phi, x), surface frame."""

    y_err: np.ndarray  # (6,) y - y_des: [-n.dp, t1.dp, t2.dp, S^T e_rot]
    ydot_err: np.ndarray  # (6,) ydot - ydot_des
    ydot_des: np.ndarray  # (6,)
    yddot_des: np.ndarray  # (6,)


@kernel
def task_error_terms(p, R, W, Wdot, velocity, desired):
    """(y_err, ydot_err, ydot_des, yddot_des) of `TaskErrors` from the TCP pose (p, R), the
    task-frame map W of task_space.py and its rate, J_bar qdot, and the desired motion as
    `DesiredMotion.to_vector()`: the world-frame errors mapped into the surface-frame task
    coordinates."""
    e_world = np.empty(6)
    e_world[:3] = orientation_error(R, np.ascontiguousarray(desired[3:12]).reshape(3, 3))
    e_world[3:] = p - desired[0:3]
    twist_des = np.concatenate((desired[15:18], desired[12:15]))  # [w; v]
    accel_des = np.concatenate((desired[21:24], desired[18:21]))  # [alpha; a]
    ydot_des = W @ twist_des
    # d/dt (W V_des) at the actual surface frame, so that perfect tracking gives x_err = 0.
    yddot_des = Wdot @ twist_des + W @ accel_des
    # (To first order in the error: the rotation of the surface frame, Wdot e, is left out.)
    ydot = velocity[:NUM_TASK]  # J_y qdot
    return W @ e_world, ydot - ydot_des, ydot_des, yddot_des


def task_errors(terms: RobotTerms, ts: TaskSpace, desired: DesiredMotion) -> TaskErrors:
    """Maps the world-frame errors into the surface-frame task coordinates (W of task_space)."""
    return TaskErrors(*task_error_terms(terms.p, terms.R, ts.W, ts.Wdot, ts.velocity,
                                        desired.to_vector()))


_EIGENVALUE_FLOOR = 1e-15  # relative to the largest eigenvalue of Lambda


@kernel
def modal_damping(Lambda: np.ndarray, K: np.ndarray, zeta: float) -> np.ndarray:
    """Damping D for the damping ratio `zeta` in every mode of (Lambda, K): the double
    diagonalization Q^T Lambda Q = I, Q^T K Q = diag(omega^2), D = Q^-T diag(2 zeta omega) Q^-1
    (the seed's footnote 6 and [25]). Modes with zero stiffness get zero damping.

    For a diagonal K >= 0 (the laws' K_x, and K_y with or without a normal spring) the same
    D in one eigendecomposition: zero in the rows and columns of the zero stiffnesses Z
    (their modes q = e_z have Lambda q in span(e_Z)), and on the others P
    D_PP = 2 zeta S (S^-1 Lambda_s S^-1)^(1/2) S with S = K_PP^(1/2) and the Schur complement
    Lambda_s = Lambda_PP - Lambda_PZ Lambda_ZZ^-1 Lambda_ZP (exactly zero damping where the
    general form leaves omega = sqrt(round-off), ~1e-6 1/s)."""
    k = np.diag(K).copy()
    D = np.zeros_like(Lambda)
    if k.min() >= 0.0 and np.count_nonzero(K) == np.count_nonzero(k):
        P = np.flatnonzero(k > 0.0)
        Z = np.flatnonzero(k == 0.0)
        if len(P) == 0:
            return D
        Lambda_s = np.ascontiguousarray(Lambda[P][:, P])
        if len(Z) > 0:
            Lambda_PZ = np.ascontiguousarray(Lambda[P][:, Z])
            Lambda_s -= Lambda_PZ @ np.linalg.solve(
                np.ascontiguousarray(Lambda[Z][:, Z]), np.ascontiguousarray(Lambda_PZ.T))
        s = np.sqrt(k[P])
        mu, V = np.linalg.eigh(Lambda_s / np.outer(s, s))
        SV = V * s.reshape(-1, 1)
        D_P = (SV * (2.0 * zeta * np.sqrt(np.maximum(mu, 0.0)))) @ np.ascontiguousarray(SV.T)
        for i in range(len(P)):
            for j in range(len(P)):
                D[P[i], P[j]] = D_P[i, j]
        return D
    w, V = np.linalg.eigh(0.5 * (Lambda + Lambda.T))  # Lambda = L L^T
    # Lambda is positive definite; near a singularity round-off can make its smallest
    # eigenvalue slightly negative (cond ~ 1e17), which would turn D into NaN.
    w = np.maximum(w, _EIGENVALUE_FLOOR * w.max())
    L = V * np.sqrt(w)
    L_inv = np.ascontiguousarray((V / np.sqrt(w)).T)
    K_tilde = L_inv @ np.ascontiguousarray(K) @ np.ascontiguousarray(L_inv.T)
    omega2, U = np.linalg.eigh(0.5 * (K_tilde + K_tilde.T))
    omega = np.sqrt(np.maximum(omega2, 0.0))
    LU = L @ U
    return (LU * (2.0 * zeta * omega)) @ np.ascontiguousarray(LU.T)


def lowpass_gain(cutoff_hz: float, period: float) -> float:
    """a of the first-order low-pass y_k+1 = y_k + a (u_k - y_k) sampled every `period`:
    1 - exp(-2 pi f_c T), exact for an input held over the period."""
    return 1.0 - np.exp(-2.0 * np.pi * cutoff_hz * period)


def stiffness_matrix(translational: float, rotational: float) -> np.ndarray:
    """K_x: the diagonal stiffness of x = (2 tangent translations, 3 rotations)."""
    return np.diag([translational, translational, rotational, rotational, rotational])


# --- Seed eq. (3)-(6): impedance and the conventional force loop. ----------------------------

@kernel
def impedance_wrench(K: np.ndarray, D: np.ndarray, y_err, ydot_err) -> np.ndarray:
    """Eq. (4): F_imp = -dV/dy - D ydot, with V = 1/2 y_err^T K y_err and the velocity error
    with respect to the desired motion."""
    return -(K @ y_err) - D @ ydot_err


@kernel
def conventional_force(F_des: float, F_err: float, F_err_dot: float, F_err_int: float,
                       kp: float, kd: float, ki: float) -> float:
    """Eq. (6): F^des - K_fp F_err - K_fd dF_err/dt - K_fi int F_err, F_err = F^ext - F^des."""
    return F_des - kp * F_err - kd * F_err_dot - ki * F_err_int


@kernel
def task_torque(g: np.ndarray, J_bar: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Eq. (3), (5) and (15): tau = g + J_bar^T F for a generalized force F in (Phi, x, v)."""
    return g + np.ascontiguousarray(J_bar.T) @ F


@kernel
def impedance_law(g, q, W, Wdot, J_bar, velocity, Lambda_y, p, R, desired, K_x, zeta,
                  nullspace, normal_stiffness, F_normal, normal_damping_stiffness):
    """Eq. (3)-(5) in the surface frame (`impedance_torque`), on arrays: the task errors, the
    damping D_y designed by `modal_damping` on Lambda_y, the wrench (4) plus F_normal along
    the normal (eq. (5)/(6)), the null-space force (footnote 5), tau (3). `nullspace` =
    (joint index, q_v_des, stiffness, damping). Returns (tau, F_ctrl)."""
    y_err, ydot_err, _, _ = task_error_terms(p, R, W, Wdot, velocity, desired)
    K = np.zeros((NUM_TASK, NUM_TASK))
    K[1:, 1:] = K_x
    K_design = K.copy()
    K[I_PHI, I_PHI] = normal_stiffness
    K_design[I_PHI, I_PHI] = normal_damping_stiffness
    D = modal_damping(Lambda_y, K_design, zeta)
    F_ctrl = np.empty(7)
    F_ctrl[:NUM_TASK] = impedance_wrench(K, D, y_err, ydot_err)
    F_ctrl[I_PHI] += F_normal
    F_ctrl[I_V] = nullspace_force(q[int(nullspace[0])], nullspace[1], velocity[I_V],
                                  nullspace[2], nullspace[3])
    return task_torque(g, J_bar, F_ctrl), F_ctrl


# --- Seed eq. (14)-(19): the hybrid force-impedance law. ---------------------------------------

@kernel
def motion_force(M_x, Cx_xd_des, K_x, D_x, xdd_des, x_err, xd_err) -> np.ndarray:
    """Eq. (16): F_x^ctrl = M_x xdd_des + C_x xd_des - K_x x_err - D_x xd_err, with the
    product `Cx_xd_des` = C_x xd_des (task_space.coriolis_x)."""
    return M_x @ xdd_des + Cx_xd_des - K_x @ x_err - D_x @ xd_err


@kernel
def nullspace_force(q_v: float, q_v_des: float, v: float, k: float, d: float) -> float:
    """Footnote 5: F_v^ctrl = -k (q_v - q_v,d) - d v."""
    return -k * (q_v - q_v_des) - d * v


@kernel
def predicted_force(J_bar, J_bar_dot, JPhi_Minv, Lambda_Phi, qdot, g, C_qdot, tau, F_ext):
    """Eq. (14) on arrays (`predicted_constraint_force`), with the external forces
    free = J_x^T F_x^ext + J_v^T F_v^ext in the free directions."""
    free = np.ascontiguousarray(J_bar[1:].T) @ F_ext[1:]
    return Lambda_Phi * (JPhi_Minv @ (tau - g - C_qdot - free) + J_bar_dot[I_PHI] @ qdot)


@kernel
def tick_diagnostics(J_bar, J_bar_dot, JPhi_Minv, Lambda_Phi, qdot, g, C_qdot, tau, F_ext,
                     condition, F_Phi_ctrl, phi, out):
    """A controller tick's diagnostics written into out (`controllers.DIAGNOSTICS`):
    cond(J_bar), F_Phi^ctrl, the constraint force (14) predicted for tau
    (`predicted_force`), phi(p_TCP)."""
    out[0] = condition
    out[1] = F_Phi_ctrl
    out[2] = predicted_force(J_bar, J_bar_dot, JPhi_Minv, Lambda_Phi, qdot, g, C_qdot, tau,
                             F_ext)
    out[3] = phi


def predicted_constraint_force(terms: RobotTerms, ts: TaskSpace, tau: np.ndarray,
                               F_ext: np.ndarray) -> float:
    """Eq. (14): the constraint force F_Phi^ext of a rigid contact under the torque tau, with
    the external forces F_ext = (., F_x^ext, F_v^ext) in the free directions."""
    return predicted_force(ts.J_bar, ts.J_bar_dot, ts.JPhi_Minv, ts.Lambda_Phi, terms.qdot,
                           terms.g, terms.C_qdot, np.asarray(tau, dtype=float),
                           np.asarray(F_ext, dtype=float))


@kernel
def constraint_control_force(J_bar, J_bar_dot, JPhi_Minv, Lambda_Phi, qdot, C_qdot, F_des,
                             F_x, F_v, F_ext, velocity_coupling, external_force_coupling):
    """Eq. (19) on arrays (`hybrid_constraint_force`)."""
    coupling = np.ascontiguousarray(J_bar[1:6].T) @ F_x + J_bar[I_V] * F_v
    if external_force_coupling:
        coupling -= np.ascontiguousarray(J_bar[1:].T) @ F_ext[1:]
    value = F_des - Lambda_Phi * (JPhi_Minv @ coupling)
    if velocity_coupling:
        value += Lambda_Phi * (JPhi_Minv @ C_qdot - J_bar_dot[I_PHI] @ qdot)
    return value


def hybrid_constraint_force(terms: RobotTerms, ts: TaskSpace, F_des: float, F_x: np.ndarray,
                            F_v: float, F_ext: np.ndarray, velocity_coupling: bool = True,
                            external_force_coupling: bool = True) -> float:
    """Eq. (19): the control force F_Phi^ctrl that makes (14) equal F^des(t), eq. (18).

    `velocity_coupling=False` sets qdot = 0 in the last term (the seed's ablation of
    Simulation 1); `external_force_coupling=False` drops the third term."""
    return constraint_control_force(
        ts.J_bar, ts.J_bar_dot, ts.JPhi_Minv, ts.Lambda_Phi, terms.qdot, terms.C_qdot,
        float(F_des), np.asarray(F_x, dtype=float), float(F_v), np.asarray(F_ext, dtype=float),
        velocity_coupling, external_force_coupling)


@kernel
def hybrid_law(g, q, qdot, M, C_qdot, J_bar, J_bar_dot, J_bar_inv, J_bar_inv_dot, M_bar,
               JPhi_Minv, Lambda_Phi, velocity, errors, C_w, F_des, F_ext, F_pi, K_x, zeta,
               nullspace, velocity_coupling, external_force_coupling):
    """Eq. (15) with (16), footnote 5 and (19) (+ (20) through F_pi) on arrays
    (`hybrid_torque`): `errors` = `task_error_terms(...)`, C_w = C(q, qdot) w at
    w = `task_space.coriolis_direction(J_bar_inv, xd_des)`, `nullspace` = (joint index,
    q_v_des, stiffness, damping). Returns (tau, F_ctrl)."""
    y_err, ydot_err, ydot_des, yddot_des = errors
    M_x = np.ascontiguousarray(M_bar[:5, :5])
    D_x = modal_damping(M_x, K_x, zeta)
    xd_des = ydot_des[1:].copy()
    Cx_xd_des = coriolis_x_product(J_bar_inv, J_bar_inv_dot, M, xd_des, C_w)
    F_ctrl = np.empty(7)
    F_ctrl[1:6] = motion_force(M_x, Cx_xd_des, K_x, D_x, yddot_des[1:].copy(),
                                  y_err[1:].copy(), ydot_err[1:].copy())
    F_ctrl[I_V] = nullspace_force(q[int(nullspace[0])], nullspace[1], velocity[I_V],
                                  nullspace[2], nullspace[3])
    F_ctrl[I_PHI] = constraint_control_force(
        J_bar, J_bar_dot, JPhi_Minv, Lambda_Phi, qdot, C_qdot, F_des,
        F_ctrl[1:6].copy(), F_ctrl[I_V], F_ext, velocity_coupling,
        external_force_coupling) + F_pi
    return task_torque(g, J_bar, F_ctrl), F_ctrl


@kernel
def advance_integral(integral: float, F_err: float, period: float, alpha: float,
                     F_meas: float, contact_threshold: float, ki: float,
                     integral_limit: float) -> float:
    """One step of the force loops' integral of F_err = F^ext - F^des (eq. (6), (20)):
    reset to zero out of contact (F_meas < contact_threshold), advanced by alpha F_err T
    (conditional integration: no wind-up while the activation blending keeps the loop out
    of charge), and clamped so that |k_I integral| <= integral_limit (anti-windup)."""
    if F_meas < contact_threshold:
        return 0.0
    integral += alpha * F_err * period
    if ki > 0.0:
        bound = integral_limit / ki
        integral = min(max(integral, -bound), bound)
    return integral


@kernel
def conventional_loop_step(state, F_meas, F_des, alpha, period, lowpass, gains):
    """One tick of the conventional force loop, eq. (6): from its state [integral of F_err,
    low-passed F_err], the measured F_Phi^ext, F^des, the activation alpha, the low-pass
    gain (`lowpass_gain`) and gains = [kp, kd, ki, contact_threshold, integral_limit];
    returns [integral, low-passed F_err, F_normal] after the tick (the derivative acts on
    the low-passed error)."""
    kp, kd, ki, contact_threshold, integral_limit = gains
    integral, filtered = state
    F_err = F_meas - F_des
    filtered_next = filtered + lowpass * (F_err - filtered)
    F_err_dot = (filtered_next - filtered) / period
    integral_next = advance_integral(integral, F_err, period, alpha, F_meas,
                                     contact_threshold, ki, integral_limit)
    return np.array([integral_next, filtered_next,
                     conventional_force(F_des, F_err, F_err_dot, integral_next, kp, kd, ki)])


@kernel
def force_pi(F_meas: float, F_des: float, integral: float, kp: float, ki: float) -> float:
    """Eq. (20): F_PI = -k_P (F_Phi^ext - F^des) - k_I int (F_Phi^ext - F^des) dt."""
    return -kp * (F_meas - F_des) - ki * integral


# --- Whole controllers on one tick. ------------------------------------------------------------

@dc.dataclass(frozen=True)
class ImpedanceSettings:
    K_x: np.ndarray  # (5, 5)
    damping_ratio: float
    nullspace_joint: int  # 0-based
    q_v_des: float
    nullspace_stiffness: float
    nullspace_damping: float

    def nullspace(self) -> np.ndarray:
        """(joint index, q_v_des, stiffness, damping): the laws' `nullspace` argument (built
        once, the settings being frozen; not to be written)."""
        return self._nullspace

    @functools.cached_property
    def _nullspace(self) -> np.ndarray:
        return np.array([self.nullspace_joint, self.q_v_des, self.nullspace_stiffness,
                         self.nullspace_damping], dtype=float)


def _desired_vector(desired) -> np.ndarray:
    return desired.to_vector() if isinstance(desired, DesiredMotion) else desired


def hybrid_torque(terms: RobotTerms, ts: TaskSpace, desired: DesiredMotion, F_des: float,
                  F_ext: np.ndarray, F_pi: float, s: ImpedanceSettings,
                  velocity_coupling: bool = True, external_force_coupling: bool = True):
    """Eq. (15) with (16), footnote 5 and (19) (+ (20) through F_pi); returns
    (tau, F_ctrl) with F_ctrl = (F_Phi, F_x, F_v)^ctrl (`hybrid_law` is the arithmetic).
    `desired` may be given as `DesiredMotion.to_vector()`."""
    desired = _desired_vector(desired)
    errors = task_error_terms(terms.p, terms.R, ts.W, ts.Wdot, ts.velocity, desired)
    C_w = terms.C @ coriolis_direction(ts.J_bar_inv, errors[2][1:])  # (a contiguous view)
    return hybrid_law(terms.g, terms.q, terms.qdot, terms.M, terms.C_qdot, ts.J_bar,
                      ts.J_bar_dot, ts.J_bar_inv, ts.J_bar_inv_dot, ts.M_bar, ts.JPhi_Minv,
                      ts.Lambda_Phi, ts.velocity, errors, C_w, float(F_des),
                      np.asarray(F_ext, dtype=float), float(F_pi), s.K_x,
                      float(s.damping_ratio), s.nullspace(), velocity_coupling,
                      external_force_coupling)


def impedance_torque(terms: RobotTerms, ts: TaskSpace, desired: DesiredMotion,
                     normal_stiffness: float, F_normal: float, s: ImpedanceSettings,
                     normal_damping_stiffness: float):
    """Eq. (3)-(5) in the surface frame: a 6-D spring-damper (stiffness `normal_stiffness`
    along the normal, K_x in the free directions) plus the normal force `F_normal` (eq. (5)/
    (6)), and the null-space term. The positive-definite damping D_y of eq. (4) is designed
    by double diagonalization with the task inertia Lambda_y for the stiffness with
    `normal_damping_stiffness` along the normal (the impedance controller: its normal
    stiffness; the conventional controller, whose normal has no spring: a choice, 0 leaving
    that mode undamped). Gravity compensation only; returns (tau, F_ctrl) (`impedance_law`
    is the arithmetic; `desired` as in `hybrid_torque`)."""
    desired = _desired_vector(desired)
    return impedance_law(terms.g, terms.q, ts.W, ts.Wdot, ts.J_bar, ts.velocity, ts.Lambda_y,
                         terms.p, terms.R, desired, s.K_x, float(s.damping_ratio),
                         s.nullspace(), float(normal_stiffness), float(F_normal),
                         float(normal_damping_stiffness))


@warm_up
def _load_kernels(sample) -> None:
    terms, ts, n = sample.terms, sample.ts, len(sample.q)
    s = ImpedanceSettings(K_x=stiffness_matrix(1000.0, 100.0), damping_ratio=0.7,
                          nullspace_joint=sample.nullspace_joint, q_v_des=0.0,
                          nullspace_stiffness=10.0, nullspace_damping=1.0)
    desired = DesiredMotion(p=terms.p, R=terms.R, v=np.zeros(3), w=np.zeros(3),
                            a=np.zeros(3), alpha=np.zeros(3))
    F_ext = task_forces_of_wrench(ts.J_bar_inv, terms.J, np.array([0.0] * 5 + [10.0]))
    tau, _ = hybrid_torque(terms, ts, desired, 10.0, F_ext, 0.0, s)
    impedance_torque(terms, ts, desired, 0.0, 5.0, s, 0.0)
    predicted_constraint_force(terms, ts, tau, F_ext)
    tick_diagnostics(ts.J_bar, ts.J_bar_dot, ts.JPhi_Minv, ts.Lambda_Phi, terms.qdot, terms.g,
                     terms.C_qdot, tau, F_ext, ts.condition, tau[0], ts.phi, np.empty(4))
    hybrid_constraint_force(terms, ts, 10.0, np.zeros(5), 0.0, F_ext)
    conventional_loop_step(read_only(np.zeros(2)), 3.0, 10.0, 1.0, 1e-3, 0.2,  # (its state)
                           np.array([0.5, 0.01, 20.0, 1.0, 5.0]))
    advance_integral(0.0, 1.0, 1e-3, 1.0, 5.0, 1.0, 20.0, 5.0)
    force_pi(3.0, 10.0, 0.1, 0.5, 20.0)
    modal_damping(ts.Lambda_y, ts.Lambda_y, 0.7)  # (the general branch)
    # The kernels that the others call, once from Python too (the tests call them so).
    I6 = np.eye(6)
    impedance_wrench(I6, I6, np.ones(6), np.ones(6))
    task_torque(terms.g, ts.J_bar, np.ones(n))
    motion_force(ts.M_x.copy(), np.ones(5), s.K_x, np.eye(5), np.ones(5), np.ones(5),
                 np.ones(5))
    nullspace_force(0.1, 0.0, 0.2, 10.0, 1.0)
    conventional_force(10.0, 1.0, 0.0, 0.0, 0.5, 0.01, 20.0)
