"""The control laws of the seed as plain numpy functions, one per equation.

- Cartesian impedance and the conventional force loop: eq. (3)-(6);
- the model-based constraint force: eq. (14);
- the hybrid force-impedance law: eq. (15), (16), (19), footnote 5 for the null space;
- the optional PI force term: eq. (20).

Conventions (task_space.py): task coordinates y = (Phi, x) with Phi along the inward surface
normal; F^ext and F^des are forces the robot exerts on the surface, positive when pressing.
The LeafSystems in controllers.py and force_pi.py only read ports and call these functions.
"""

import dataclasses as dc
import math

import numpy as np

from .arm import RobotTerms
from .task_space import I_PHI, I_V, NUM_TASK, X_ROWS, TaskSpace, coriolis_x


@dc.dataclass
class DesiredMotion:
    """Desired TCP motion in the world frame."""

    p: np.ndarray  # (3,) position
    R: np.ndarray  # (3, 3) orientation
    v: np.ndarray  # (3,) translational velocity
    w: np.ndarray  # (3,) angular velocity
    a: np.ndarray  # (3,) translational acceleration
    alpha: np.ndarray  # (3,) angular acceleration

    SIZE = 24

    def to_vector(self) -> np.ndarray:
        return np.concatenate([self.p, self.R.reshape(-1), self.v, self.w, self.a, self.alpha])

    @staticmethod
    def from_vector(x) -> "DesiredMotion":
        """From `to_vector()`'s layout; x may also be a log (N, 24) of them, giving fields
        with the sample index first."""
        x = np.asarray(x, dtype=float)
        return DesiredMotion(p=x[..., 0:3], R=x[..., 3:12].reshape(x.shape[:-1] + (3, 3)),
                             v=x[..., 12:15], w=x[..., 15:18], a=x[..., 18:21],
                             alpha=x[..., 21:24])


@dc.dataclass
class TaskErrors:
    """Errors and desired rates in the task coordinates y = (Phi, x), surface frame."""

    y_err: np.ndarray  # (6,) y - y_des: [-n.dp, t1.dp, t2.dp, S^T e_rot]
    ydot_err: np.ndarray  # (6,) ydot - ydot_des
    ydot_des: np.ndarray  # (6,)
    yddot_des: np.ndarray  # (6,)


def orientation_error(R: np.ndarray, R_des: np.ndarray) -> np.ndarray:
    """Rotation vector e (world frame) with R = exp([e]x) R_des; |e| < pi."""
    R_err = R @ R_des.T
    # (Scalar math: numpy's scalar functions cost microseconds each at 1 kHz.)
    trace = R_err[0, 0] + R_err[1, 1] + R_err[2, 2]
    angle = math.acos(min(max(0.5 * (trace - 1.0), -1.0), 1.0))
    axis_sin = 0.5 * np.array([R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0],
                               R_err[1, 0] - R_err[0, 1]])
    if angle < 1e-6:
        return axis_sin  # sin(angle) ~ angle
    if math.pi - angle < 1e-6:
        raise FloatingPointError("orientation error of pi: the rotation axis is undefined")
    return axis_sin * (angle / math.sin(angle))


def task_errors(terms: RobotTerms, ts: TaskSpace, desired: DesiredMotion) -> TaskErrors:
    """Maps the world-frame errors into the surface-frame task coordinates (W of task_space)."""
    e_world = np.concatenate([orientation_error(terms.R, desired.R), terms.p - desired.p])
    twist_des = np.concatenate([desired.w, desired.v])
    accel_des = np.concatenate([desired.alpha, desired.a])
    ydot_des = ts.W @ twist_des
    # d/dt (W V_des) at the actual surface frame, so that perfect tracking gives x_err = 0.
    yddot_des = ts.Wdot @ twist_des + ts.W @ accel_des
    # (To first order in the error: the rotation of the surface frame, Wdot e, is left out.)
    ydot = ts.velocity[:NUM_TASK]  # J_y qdot
    return TaskErrors(y_err=ts.W @ e_world, ydot_err=ydot - ydot_des, ydot_des=ydot_des,
                      yddot_des=yddot_des)


_EIGENVALUE_FLOOR = 1e-15  # relative to the largest eigenvalue of Lambda


def modal_damping(Lambda: np.ndarray, K: np.ndarray, zeta: float) -> np.ndarray:
    """Damping D for the damping ratio `zeta` in every mode of (Lambda, K): the double
    diagonalization Q^T Lambda Q = I, Q^T K Q = diag(omega^2), D = Q^-T diag(2 zeta omega) Q^-1
    (the seed's footnote 6 and [25]). Modes with zero stiffness get zero damping.

    For a diagonal K > 0 (the laws' K_x) the same D is D = 2 zeta S (S^-1 Lambda S^-1)^(1/2) S
    with S = K^(1/2): one eigendecomposition instead of two (each costs ~15 us)."""
    k = np.diagonal(K)
    if k.min() > 0.0 and np.count_nonzero(K) == len(k):
        s = np.sqrt(k)
        mu, V = np.linalg.eigh(Lambda / np.outer(s, s))
        SV = V * s[:, np.newaxis]
        return (SV * (2.0 * zeta * np.sqrt(np.maximum(mu, 0.0)))) @ SV.T
    w, V = np.linalg.eigh(0.5 * (Lambda + Lambda.T))  # Lambda = L L^T
    # Lambda is positive definite; near a singularity round-off can make its smallest
    # eigenvalue slightly negative (cond ~ 1e17), which would turn D into NaN.
    w = np.maximum(w, _EIGENVALUE_FLOOR * w.max())
    L = V * np.sqrt(w)
    L_inv = (V / np.sqrt(w)).T
    K_tilde = L_inv @ K @ L_inv.T
    omega2, U = np.linalg.eigh(0.5 * (K_tilde + K_tilde.T))
    omega = np.sqrt(np.maximum(omega2, 0.0))
    LU = L @ U
    return (LU * (2.0 * zeta * omega)) @ LU.T


def lowpass_gain(cutoff_hz: float, period: float) -> float:
    """a of the first-order low-pass y_k+1 = y_k + a (u_k - y_k) sampled every `period`:
    1 - exp(-2 pi f_c T), exact for an input held over the period."""
    return 1.0 - np.exp(-2.0 * np.pi * cutoff_hz * period)


def stiffness_matrix(translational: float, rotational: float) -> np.ndarray:
    """K_x: the diagonal stiffness of x = (2 tangent translations, 3 rotations)."""
    return np.diag([translational, translational, rotational, rotational, rotational])


# --- Seed eq. (3)-(6): impedance and the conventional force loop. ----------------------------

def impedance_wrench(K: np.ndarray, D: np.ndarray, y_err, ydot_err) -> np.ndarray:
    """Eq. (4): F_imp = -dV/dy - D ydot, with V = 1/2 y_err^T K y_err and the velocity error
    with respect to the desired motion."""
    return -K @ y_err - D @ ydot_err


def conventional_force(F_des: float, F_err: float, F_err_dot: float, F_err_int: float, *,
                       kp: float, kd: float, ki: float) -> float:
    """Eq. (6): F^des - K_fp F_err - K_fd dF_err/dt - K_fi int F_err, F_err = F^ext - F^des."""
    return F_des - kp * F_err - kd * F_err_dot - ki * F_err_int


def task_torque(g: np.ndarray, J_bar: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Eq. (3), (5) and (15): tau = g + J_bar^T F for a generalized force F in (Phi, x, v)."""
    return g + J_bar.T @ F


# --- Seed eq. (14)-(19): the hybrid force-impedance law. ---------------------------------------

def motion_force(M_x, Cx_xd_des, K_x, D_x, xdd_des, x_err, xd_err) -> np.ndarray:
    """Eq. (16): F_x^ctrl = M_x xdd_des + C_x xd_des - K_x x_err - D_x xd_err, with the
    product `Cx_xd_des` = C_x xd_des (task_space.coriolis_x)."""
    return M_x @ xdd_des + Cx_xd_des - K_x @ x_err - D_x @ xd_err


def nullspace_force(q_v: float, q_v_des: float, v: float, k: float, d: float) -> float:
    """Footnote 5: F_v^ctrl = -k (q_v - q_v,d) - d v."""
    return -k * (q_v - q_v_des) - d * v


def predicted_constraint_force(terms: RobotTerms, ts: TaskSpace, tau: np.ndarray,
                               F_ext: np.ndarray) -> float:
    """Eq. (14): the constraint force F_Phi^ext of a rigid contact under the torque tau, with
    the external forces F_ext = (., F_x^ext, F_v^ext) in the free directions."""
    free = ts.J_x.T @ F_ext[X_ROWS] + ts.J_v[0] * F_ext[I_V]
    return ts.Lambda_Phi * (ts.JPhi_Minv @ (tau - terms.g - terms.C_qdot - free)
                            + ts.Jdot_Phi[0] @ terms.qdot)


def hybrid_constraint_force(terms: RobotTerms, ts: TaskSpace, F_des: float, F_x: np.ndarray,
                            F_v: float, F_ext: np.ndarray, velocity_coupling: bool = True,
                            external_force_coupling: bool = True) -> float:
    """Eq. (19): the control force F_Phi^ctrl that makes (14) equal F^des(t), eq. (18).

    `velocity_coupling=False` sets qdot = 0 in the last term (the seed's ablation of
    Simulation 1); `external_force_coupling=False` drops the third term."""
    coupling = ts.J_x.T @ F_x + ts.J_v[0] * F_v  # J_x^T F_x^ctrl + J_v^T F_v^ctrl
    if external_force_coupling:
        coupling -= ts.J_x.T @ F_ext[X_ROWS] + ts.J_v[0] * F_ext[I_V]
    value = F_des - ts.Lambda_Phi * (ts.JPhi_Minv @ coupling)
    if velocity_coupling:
        value += ts.Lambda_Phi * (ts.JPhi_Minv @ terms.C_qdot - ts.Jdot_Phi[0] @ terms.qdot)
    return value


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


def force_pi(F_meas: float, F_des: float, integral: float, kp: float, ki: float) -> float:
    """Eq. (20): F_PI = -k_P (F_Phi^ext - F^des) - k_I int (F_Phi^ext - F^des) dt."""
    return -kp * (F_meas - F_des) - ki * integral


# --- Whole controllers on one tick. ------------------------------------------------------------

@dc.dataclass
class ImpedanceSettings:
    K_x: np.ndarray  # (5, 5)
    damping_ratio: float
    nullspace_joint: int  # 0-based
    q_v_des: float
    nullspace_stiffness: float
    nullspace_damping: float


def nullspace_term(terms: RobotTerms, ts: TaskSpace, s: ImpedanceSettings) -> float:
    v = ts.velocity[I_V]  # J_v qdot
    return nullspace_force(terms.q[s.nullspace_joint], s.q_v_des, v, s.nullspace_stiffness,
                           s.nullspace_damping)


def hybrid_torque(terms: RobotTerms, ts: TaskSpace, desired: DesiredMotion, F_des: float,
                  F_ext: np.ndarray, F_pi: float, s: ImpedanceSettings, coriolis,
                  velocity_coupling: bool = True, external_force_coupling: bool = True):
    """Eq. (15) with (16), footnote 5 and (19) (+ (20) through F_pi); returns
    (tau, F_ctrl) with F_ctrl = (F_Phi, F_x, F_v)^ctrl. `coriolis(w)` = C(q, qdot) w."""
    e = task_errors(terms, ts, desired)
    D_x = modal_damping(ts.M_x, s.K_x, s.damping_ratio)
    F_x = motion_force(ts.M_x, coriolis_x(ts, terms.M, e.ydot_des[1:], coriolis), s.K_x, D_x,
                       e.yddot_des[1:], e.y_err[1:], e.ydot_err[1:])
    F_v = nullspace_term(terms, ts, s)
    F_Phi = hybrid_constraint_force(terms, ts, F_des, F_x, F_v, F_ext, velocity_coupling,
                                    external_force_coupling) + F_pi
    F_ctrl = np.concatenate([[F_Phi], F_x, [F_v]])
    return task_torque(terms.g, ts.J_bar, F_ctrl), F_ctrl


def impedance_torque(terms: RobotTerms, ts: TaskSpace, desired: DesiredMotion,
                     normal_stiffness: float, F_normal: float, s: ImpedanceSettings,
                     normal_damping_stiffness: float):
    """Eq. (3)-(5) in the surface frame: a 6-D spring-damper (stiffness `normal_stiffness`
    along the normal, K_x in the free directions) plus the normal force `F_normal` (eq. (5)/
    (6)), and the null-space term. The positive-definite damping D_y of eq. (4) is designed
    by double diagonalization with the task inertia Lambda_y for the stiffness with
    `normal_damping_stiffness` along the normal (the impedance controller: its normal
    stiffness; the conventional controller, whose normal has no spring: a choice, 0 leaving
    that mode undamped). Gravity compensation only; returns (tau, F_ctrl)."""
    e = task_errors(terms, ts, desired)
    K = np.zeros((NUM_TASK, NUM_TASK))
    K[1:, 1:] = s.K_x
    K_design = K.copy()
    K[I_PHI, I_PHI] = normal_stiffness
    K_design[I_PHI, I_PHI] = normal_damping_stiffness
    D = modal_damping(ts.Lambda_y, K_design, s.damping_ratio)
    F_y = impedance_wrench(K, D, e.y_err, e.ydot_err)
    F_y[I_PHI] += F_normal
    F_ctrl = np.concatenate([F_y, [nullspace_term(terms, ts, s)]])
    return task_torque(terms.g, ts.J_bar, F_ctrl), F_ctrl
