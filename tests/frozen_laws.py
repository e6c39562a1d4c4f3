"""The task space and the laws exactly as they were before their optimization
(commit b818835), kept verbatim as the oracle that the optimized library must equal to
1e-9 (tests/test_speed_equality.py). The library never imports this module."""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

from hfic_drake.model.arm import RobotTerms

NUM_TASK = 6
I_PHI = 0
X_ROWS = slice(1, 6)
I_V = 6
_EIGENVALUE_FLOOR = 1e-15  # relative to the largest eigenvalue of Lambda
_FD_DISPLACEMENT = 3e-4
NUM_JOINTS = 7


@dc.dataclass
class TaskSpace:
    """The stacked Jacobian (9), its inverse (10) and the terms of (11) and (14)."""

    S: np.ndarray  # (3, 3) surface frame [t1, t2, n] at the TCP
    W: np.ndarray  # (6, 6) world twist [omega; v] -> task rates (Phi, x): J_y = W J
    Wdot: np.ndarray  # (6, 6) its time derivative
    phi: float  # signed distance of the TCP to the surface [m], positive outside
    J_bar: np.ndarray  # (7, 7) [J_Phi; J_x; J_v], eq. (9)
    J_bar_dot: np.ndarray  # (7, 7)
    J_bar_inv: np.ndarray  # (7, 7) (damped near singularities)
    J_bar_inv_dot: np.ndarray  # (7, 7) d/dt J_bar^-1 = -J_bar^-1 Jdot_bar J_bar^-1
    condition: float  # 2-norm condition number of J_bar
    M_inv: np.ndarray  # (7, 7)
    M_bar: np.ndarray  # (6, 6) A^T M A, eq. (11); C_bar is applied by `coriolis_x`
    Lambda_y: np.ndarray  # (6, 6) task inertia of the main task y = (Phi, x)
    Lambda_Phi: float  # (J_Phi M^-1 J_Phi^T)^-1, eq. (14)

    @property
    def J_Phi(self) -> np.ndarray:
        return self.J_bar[I_PHI:I_PHI + 1]

    @property
    def J_x(self) -> np.ndarray:
        return self.J_bar[X_ROWS]

    @property
    def J_v(self) -> np.ndarray:
        return self.J_bar[I_V:I_V + 1]

    @property
    def J_y(self) -> np.ndarray:
        return self.J_bar[:NUM_TASK]

    @property
    def Jdot_Phi(self) -> np.ndarray:
        return self.J_bar_dot[I_PHI:I_PHI + 1]

    @property
    def A(self) -> np.ndarray:
        """(7, 6): the seed's A of eq. (10), J_bar^-1 without its constraint column."""
        return self.J_bar_inv[:, I_PHI + 1:]

    @property
    def A_dot(self) -> np.ndarray:
        return self.J_bar_inv_dot[:, I_PHI + 1:]

    @property
    def M_x(self) -> np.ndarray:
        return self.M_bar[:5, :5]


@dc.dataclass
class TaskErrors:
    """Errors and desired rates in the task coordinates y = (Phi, x), surface frame."""

    y_err: np.ndarray  # (6,) y - y_des: [-n.dp, t1.dp, t2.dp, S^T e_rot]
    ydot_err: np.ndarray  # (6,) ydot - ydot_des
    ydot_des: np.ndarray  # (6,)
    yddot_des: np.ndarray  # (6,)


def coriolis_x(ts: TaskSpace, M: np.ndarray, xdot: np.ndarray, coriolis) -> np.ndarray:
    """C_x xdot with C_x the x block of C_bar = A^T M Adot + A^T C A, eq. (11), applied to
    one vector: A_x^T (M Adot_x xdot + C (A_x xdot)), where `coriolis(w)` = C(q, qdot) w
    (`ArmDynamics.coriolis_product`: two bias terms instead of the whole matrix C)."""
    A_x = ts.A[:, :5]
    w = A_x @ xdot
    return A_x.T @ (M @ (ts.A_dot[:, :5] @ xdot) + coriolis(w))


def task_frame_map(S: np.ndarray) -> np.ndarray:
    """W (6x6) with [Phi_dot; x_dot] = W [omega; v] for a world twist at the TCP.

    Rows: Phi_dot = -n.v, then t1.v, t2.v, then S^T omega."""
    t1, t2, n = S.T
    W = np.zeros((6, 6))
    W[0, 3:] = -n
    W[1, 3:] = t1
    W[2, 3:] = t2
    W[3:, :3] = S.T
    return W


def damped_inverse(J: np.ndarray, max_condition: float) -> tuple[np.ndarray, float]:
    """J^-1, or a damped least-squares inverse when cond(J) > max_condition, so that the
    torques stay finite near singularities; returns (inverse, condition number)."""
    s = np.linalg.svd(J, compute_uv=False)
    if not np.all(np.isfinite(s)):
        raise FloatingPointError("J_bar contains NaN or inf")
    condition = s[0] / s[-1] if s[-1] > 0 else np.inf
    if condition <= max_condition:
        return np.linalg.inv(J), condition
    # Damping that lifts the smallest singular value to about s_max / max_condition.
    U, s, Vt = np.linalg.svd(J)
    lam2 = (s[0] / max_condition) ** 2
    return (Vt.T * (s / (s ** 2 + lam2))) @ U.T, condition


def damped_spd_inverse(X: np.ndarray, max_condition: float) -> np.ndarray:
    """Inverse of a symmetric positive (semi-)definite matrix whose eigenvalues are first
    lifted to at least max_eigenvalue / max_condition^2: near a singularity the task
    inertia (J M^-1 J^T)^-1 stays finite and positive definite."""
    w, V = np.linalg.eigh(0.5 * (X + X.T))
    floor = w[-1] / max_condition ** 2
    return (V / np.maximum(w, floor)) @ V.T


def compute_task_space(terms: RobotTerms, surface: Surface, nullspace_joint: int,
                       max_condition: float = 1e4) -> TaskSpace:
    """Builds J_bar (9), A (10) and the terms of (11), (14) at the state of `terms`.

    `nullspace_joint` is the 0-based index of the joint q_v that parametrizes the self-motion.
    """
    J, Jdot, qdot = terms.J, terms.Jdot, terms.qdot
    p = terms.p
    pdot = J[3:] @ qdot
    S = surface.frame(p)
    S_dot = surface.frame_rate(p, pdot)
    W = task_frame_map(S)
    W_dot = task_frame_map(S_dot)

    # Main task y = (Phi, x): J_y = W J, Jdot_y = Wdot J + W Jdot. The constraint row is
    # -grad(phi)^T J_p, and its derivative carries the curvature term pdot^T Hess(phi) J_p
    # through ndot = Hess(phi) pdot inside Wdot.
    J_y = W @ J
    Jdot_y = W_dot @ J + W @ Jdot

    M_inv = np.linalg.inv(terms.M)
    M_inv_dot = -M_inv @ terms.Mdot @ M_inv
    MJt = M_inv @ J_y.T  # (shared products: every numpy call costs ~1 us at these sizes)
    MJt_dot = M_inv_dot @ J_y.T + M_inv @ Jdot_y.T  # d/dt (M^-1 J_y^T)
    Lambda_y = damped_spd_inverse(J_y @ MJt, max_condition)
    Lambda_y_dot = -Lambda_y @ (Jdot_y @ MJt + J_y @ MJt_dot) @ Lambda_y

    # Null space (footnote 5): J_v = J_2 N with the dynamically consistent projector
    # N = I - M^-1 J_y^T Lambda_y J_y ([31]); only the row of q_v is needed.
    v = nullspace_joint
    J_pinv_v = MJt[v] @ Lambda_y  # row v of the dynamically consistent pseudo-inverse of J_y
    J_pinv_dot_v = MJt_dot[v] @ Lambda_y + MJt[v] @ Lambda_y_dot
    J_v = -(J_pinv_v @ J_y)  # J_2 N with J_2 = e_v^T
    J_v[v] += 1.0
    Jdot_v = -(J_pinv_dot_v @ J_y + J_pinv_v @ Jdot_y)

    J_bar = np.vstack([J_y, J_v])  # eq. (9)
    J_bar_dot = np.vstack([Jdot_y, Jdot_v])
    J_bar_inv, condition = damped_inverse(J_bar, max_condition)  # eq. (10)
    # (Exact for the true inverse; while the damped inverse is active it is approximate.)
    J_bar_inv_dot = -J_bar_inv @ J_bar_dot @ J_bar_inv

    A = J_bar_inv[:, 1:]
    M_bar = A.T @ terms.M @ A  # eq. (11)
    Lambda_Phi = 1.0 / (J_y[0] @ MJt[:, 0])  # eq. (14): (J_Phi M^-1 J_Phi^T)^-1
    return TaskSpace(S=S, W=W, Wdot=W_dot, phi=surface.phi(p), J_bar=J_bar,
                     J_bar_dot=J_bar_dot, J_bar_inv=J_bar_inv, J_bar_inv_dot=J_bar_inv_dot,
                     condition=condition, M_inv=M_inv, M_bar=M_bar,
                     Lambda_y=Lambda_y, Lambda_Phi=Lambda_Phi)


def external_task_forces(ts: TaskSpace, tau_ext: np.ndarray) -> np.ndarray:
    """(F_Phi, F_x, F_v)^ext of eq. (12) from external joint torques: tau_ext = -J_bar^T F^ext.

    For a wrench [m; f] exerted on the tool at the TCP by the environment (world frame),
    tau_ext = J^T wrench."""
    return -ts.J_bar_inv.T @ tau_ext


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
    ydot = ts.J_y @ terms.qdot
    return TaskErrors(y_err=ts.W @ e_world, ydot_err=ydot - ydot_des, ydot_des=ydot_des,
                      yddot_des=yddot_des)


def modal_damping(Lambda: np.ndarray, K: np.ndarray, zeta: float) -> np.ndarray:
    """Damping D for the damping ratio `zeta` in every mode of (Lambda, K): the double
    diagonalization Q^T Lambda Q = I, Q^T K Q = diag(omega^2), D = Q^-T diag(2 zeta omega) Q^-1
    (the seed's footnote 6 and [25]). Modes with zero stiffness get zero damping."""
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


def impedance_wrench(K: np.ndarray, D: np.ndarray, y_err, ydot_err) -> np.ndarray:
    """Eq. (4): F_imp = -dV/dy - D ydot, with V = 1/2 y_err^T K y_err and the velocity error
    with respect to the desired motion."""
    return -K @ y_err - D @ ydot_err


def task_torque(g: np.ndarray, J_bar: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Eq. (3), (5) and (15): tau = g + J_bar^T F for a generalized force F in (Phi, x, v)."""
    return g + J_bar.T @ F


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
    J_Phi, Lam = ts.J_Phi, ts.Lambda_Phi
    free = ts.J_x.T @ F_ext[X_ROWS] + ts.J_v.T @ F_ext[I_V:I_V + 1]
    value = (Lam * J_Phi @ ts.M_inv @ (tau - terms.g - terms.C_qdot)
             + Lam * ts.Jdot_Phi @ terms.qdot
             - Lam * J_Phi @ ts.M_inv @ free)
    return value.item()


def hybrid_constraint_force(terms: RobotTerms, ts: TaskSpace, F_des: float, F_x: np.ndarray,
                            F_v: float, F_ext: np.ndarray, velocity_coupling: bool = True,
                            external_force_coupling: bool = True) -> float:
    """Eq. (19): the control force F_Phi^ctrl that makes (14) equal F^des(t), eq. (18).

    `velocity_coupling=False` sets qdot = 0 in the last term (the seed's ablation of
    Simulation 1); `external_force_coupling=False` drops the third term."""
    J_Phi, Lam, M_inv = ts.J_Phi, ts.Lambda_Phi, ts.M_inv
    coupling_ctrl = ts.J_x.T @ F_x + ts.J_v.T[:, 0] * F_v
    value = F_des - Lam * (J_Phi @ M_inv @ coupling_ctrl).item()
    if external_force_coupling:
        coupling_ext = ts.J_x.T @ F_ext[X_ROWS] + ts.J_v.T[:, 0] * F_ext[I_V]
        value += Lam * (J_Phi @ M_inv @ coupling_ext).item()
    if velocity_coupling:
        value += Lam * (J_Phi @ M_inv @ terms.C_qdot - ts.Jdot_Phi @ terms.qdot).item()
    return value


def nullspace_term(terms: RobotTerms, ts: TaskSpace, s: ImpedanceSettings) -> float:
    v = (ts.J_v @ terms.qdot).item()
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


def _rate_along(f, h: float):
    """df/dt from f(s) = quantity at q + s qdot: the fourth-order central difference
    (8 (f(h) - f(-h)) - (f(2h) - f(-2h))) / (12 h)."""
    return (8.0 * (f(h) - f(-h)) - (f(2.0 * h) - f(-2.0 * h))) / (12.0 * h)


def evaluate(dynamics, context, q, qdot):
    """All terms at (q, qdot); `context` is left at (q, qdot).

    Mdot and Jdot are central differences along qdot (`_rate_along`): four mass
    matrices and Jacobians instead of 14 bias terms and an autodiff Jacobian."""
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    plant = dynamics.plant
    speed = np.abs(qdot).max()
    Mdot, Jdot = np.zeros((NUM_JOINTS, NUM_JOINTS)), np.zeros((6, NUM_JOINTS))
    if speed > 0.0:
        def mass_and_jacobian(s):
            plant.SetPositions(context, q + s * qdot)
            return np.hstack([plant.CalcMassMatrix(context), dynamics.tcp_jacobian(context).T])
        rates = _rate_along(mass_and_jacobian, _FD_DISPLACEMENT / speed)
        Mdot, Jdot = rates[:, :NUM_JOINTS], rates[:, NUM_JOINTS:].T
    plant.SetPositions(context, q)
    plant.SetVelocities(context, qdot)
    X = dynamics.tcp_pose(context)
    return RobotTerms(
        q=q, qdot=qdot, M=plant.CalcMassMatrix(context), Mdot=Mdot,
        C=None,  # (RobotTerms gained C after the freeze; this code applies C by bias terms)
        C_qdot=plant.CalcBiasTerm(context),
        g=-plant.CalcGravityGeneralizedForces(context),
        p=X.translation(), R=X.rotation().matrix(), J=dynamics.tcp_jacobian(context),
        Jdot=Jdot)
