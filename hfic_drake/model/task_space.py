"""Task decomposition of the seed's Sec. III for the 7-DoF arm: m = 6, c = 1, p = 1.

Coordinates, all rates in the surface frame S = [t1, t2, n] at the TCP:
- Phi: the constraint (7), taken along the inward normal, Phi = -phi(p_TCP), so that the
  generalized force F_Phi is the force the robot exerts on the surface, positive when pressing
  (the seed's F^ext, "defined in the same direction as F^des");
- x (m - c = 5): the two tangent translations and the three rotations, expressed in S;
- v (p = 1): the null-space velocity v = J_v qdot with J_v = J_2 N (footnote 5), N the
  dynamically consistent null-space projector of the 6-D main task y = (Phi, x) and J_2 the
  row selecting one joint q_v.

The arithmetic is compiled (numba `njit`, cached on disk: `task_space_terms` is eq. (9)-(11),
(14)); `compute_task_space` applies it to `RobotTerms` (arm.py) and a `SurfaceGeometry`
(surfaces.py) and packs the result into a `TaskSpace` (`compute_task_space_into`: into the
arrays of one, as `RobotModel` does at every tick).
"""

import dataclasses as dc

import numpy as np

from .arm import NUM_JOINTS, RobotTerms
from .compiled import kernel, warm_up
from .surfaces import SurfaceGeometry

NUM_TASK = 6  # m: the full Cartesian space
I_PHI = 0  # row of the constraint coordinate in J_bar
X_ROWS = slice(1, 6)  # rows of the free directions x in J_bar
I_V = 6  # row of the null-space velocity in J_bar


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
    JPhi_Minv: np.ndarray  # (7,) J_Phi M^-1, the factor of (14) and (19)
    velocity: np.ndarray  # (7,) J_bar qdot = (Phi_dot, x_dot, v)

    @classmethod
    def empty(cls) -> "TaskSpace":
        """A task space with its arrays allocated, unset: the per-context value that
        `compute_task_space_into` fills at every tick (no allocation then). M_inv is in
        Fortran order, as np.linalg.inv returns it (the kernels reading it are compiled for
        that layout)."""
        n, m = NUM_JOINTS, NUM_TASK
        return cls(S=np.empty((3, 3)), W=np.empty((m, m)), Wdot=np.empty((m, m)), phi=np.nan,
                   J_bar=np.empty((n, n)), J_bar_dot=np.empty((n, n)),
                   J_bar_inv=np.empty((n, n)), J_bar_inv_dot=np.empty((n, n)),
                   condition=np.nan, M_inv=np.empty((n, n), order="F"),
                   M_bar=np.empty((m, m)), Lambda_y=np.empty((m, m)), Lambda_Phi=np.nan,
                   JPhi_Minv=np.empty(n), velocity=np.empty(n))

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



def coriolis_x(ts: TaskSpace, M: np.ndarray, C: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    """C_x xdot with C_x the x block of C_bar = A^T M Adot + A^T C A, eq. (11), applied to
    one vector (C = C(q, qdot), `arm.RobotTerms.C`); `coriolis_x_product` is the
    arithmetic."""
    w = coriolis_direction(ts.J_bar_inv, xdot)
    return coriolis_x_product(ts.J_bar_inv, ts.J_bar_inv_dot, M, xdot, C @ w)


@kernel
def coriolis_direction(J_bar_inv, xdot):
    """w = A_x xdot, the joint velocity whose C(q, qdot) w `coriolis_x_product` needs."""
    return np.ascontiguousarray(J_bar_inv[:, 1:6]) @ xdot


@kernel
def coriolis_x_product(J_bar_inv, J_bar_inv_dot, M, xdot, C_w):
    """C_x xdot = A_x^T (M Adot_x xdot + C A_x xdot), eq. (11), given C_w = C(q, qdot) A_x
    xdot (A_x: the x columns of A = J_bar^-1 without its constraint column, eq. (10))."""
    A_x = np.ascontiguousarray(J_bar_inv[:, 1:6])
    A_x_dot = np.ascontiguousarray(J_bar_inv_dot[:, 1:6])
    return A_x.T @ (M @ (A_x_dot @ xdot) + C_w)


@kernel
def task_frame_map(S: np.ndarray) -> np.ndarray:
    """W (6x6) with [Phi_dot; x_dot] = W [omega; v] for a world twist at the TCP.

    Rows: Phi_dot = -n.v, then t1.v, t2.v, then S^T omega."""
    W = np.zeros((6, 6))
    W[0, 3:] = -S[:, 2]
    W[1:3, 3:] = S[:, :2].T
    W[3:, :3] = S.T
    return W


@kernel
def damped_inverse(J: np.ndarray, max_condition: float) -> tuple[np.ndarray, float]:
    """J^-1, or a damped least-squares inverse when cond(J) > max_condition, so that the
    torques stay finite near singularities; returns (inverse, condition number). Both from
    one SVD J = U diag(s) V^T: J^-1 = V diag(1 / s) U^T."""
    if not np.isfinite(J).all():
        raise FloatingPointError("J_bar contains NaN or inf")
    U, s, Vt = np.linalg.svd(J)
    condition = s[0] / s[-1] if s[-1] > 0 else np.inf
    if condition <= max_condition:
        return (Vt.T / s) @ U.T, condition
    # Damping that lifts the smallest singular value to about s_max / max_condition.
    lam2 = (s[0] / max_condition) ** 2
    return (Vt.T * (s / (s ** 2 + lam2))) @ U.T, condition


@kernel
def damped_spd_inverse(X: np.ndarray, max_condition: float) -> np.ndarray:
    """Inverse of a symmetric positive (semi-)definite matrix whose eigenvalues are first
    lifted to at least max_eigenvalue / max_condition^2: near a singularity the task
    inertia (J M^-1 J^T)^-1 stays finite and positive definite."""
    w, V = np.linalg.eigh(0.5 * (X + X.T))
    floor = w[-1] / max_condition ** 2
    return (V / np.maximum(w, floor)) @ V.T


@kernel
def task_space_terms(M, Mdot, J, Jdot, qdot, S, S_dot, nullspace_joint, max_condition):
    """J_bar (9), its inverse (10), the terms of (11) and (14) and their rates from the
    model terms at one state and the surface frame S = [t1, t2, n] at the TCP with its rate.

    Returns (W, Wdot, J_bar, J_bar_dot, J_bar_inv, J_bar_inv_dot, condition, M_inv, M_bar,
    Lambda_y, Lambda_Phi, JPhi_Minv, velocity), the fields of `TaskSpace`."""
    W = task_frame_map(S)
    W_dot = task_frame_map(S_dot)

    # Main task y = (Phi, x): J_y = W J, Jdot_y = Wdot J + W Jdot, the first six rows of
    # J_bar and its rate. The constraint row is -grad(phi)^T J_p, and its derivative carries
    # the curvature term pdot^T Hess(phi) J_p through ndot = Hess(phi) pdot inside Wdot.
    J_y = W @ J
    Jdot_y = W_dot @ J + W @ Jdot

    M_inv = np.linalg.inv(M)
    MJt = M_inv @ np.ascontiguousarray(J_y.T)
    M_inv_dot = -M_inv @ Mdot @ M_inv
    MJt_dot = M_inv_dot @ np.ascontiguousarray(J_y.T) + M_inv @ np.ascontiguousarray(Jdot_y.T)
    Lambda_y = damped_spd_inverse(J_y @ MJt, max_condition)
    # (Near a singularity Lambda_y is large and its rate amplifies rounding by its square,
    # ~1e-9 already at cond(J_bar) ~ 1e3: this order of operations is the reference's.)
    Lambda_y_dot = -Lambda_y @ (Jdot_y @ MJt + J_y @ MJt_dot) @ Lambda_y

    # Null space (footnote 5): J_v = J_2 N with the dynamically consistent projector
    # N = I - M^-1 J_y^T Lambda_y J_y ([31]); only the row of q_v is needed.
    v = nullspace_joint
    J_pinv_v = MJt[v] @ Lambda_y  # row v of the dynamically consistent pseudo-inverse of J_y
    J_pinv_dot_v = MJt_dot[v] @ Lambda_y + MJt[v] @ Lambda_y_dot
    J_bar = np.empty((7, 7))
    J_bar_dot = np.empty((7, 7))
    J_bar[:NUM_TASK] = J_y
    J_bar_dot[:NUM_TASK] = Jdot_y
    J_bar[I_V] = -(J_pinv_v @ J_y)  # J_2 N with J_2 = e_v^T, eq. (9)
    J_bar[I_V, v] += 1.0
    J_bar_dot[I_V] = -(J_pinv_dot_v @ J_y + J_pinv_v @ Jdot_y)

    J_bar_inv, condition = damped_inverse(J_bar, max_condition)  # eq. (10)
    # (Exact for the true inverse; while the damped inverse is active it is approximate.)
    J_bar_inv_dot = -J_bar_inv @ J_bar_dot @ J_bar_inv

    A = np.ascontiguousarray(J_bar_inv[:, 1:])
    M_bar = A.T @ M @ A  # eq. (11)
    JPhi_Minv = np.ascontiguousarray(MJt[:, I_PHI])  # (M^-1 J_Phi^T)^T = J_Phi M^-1
    Lambda_Phi = 1.0 / (J_y[I_PHI] @ JPhi_Minv)  # eq. (14): (J_Phi M^-1 J_Phi^T)^-1
    return (W, W_dot, J_bar, J_bar_dot, J_bar_inv, J_bar_inv_dot, condition, M_inv, M_bar,
            Lambda_y, Lambda_Phi, JPhi_Minv, J_bar @ qdot)


@kernel
def task_space_terms_into(M, Mdot, J, Jdot, qdot, S, S_dot, nullspace_joint, max_condition,
                          W, W_dot, J_bar, J_bar_dot, J_bar_inv, J_bar_inv_dot, M_inv, M_bar,
                          Lambda_y, JPhi_Minv, velocity):
    """`task_space_terms` with its arrays written into those given (a `TaskSpace`'s), so
    that none is boxed into a Python object; returns (condition, Lambda_Phi)."""
    terms = task_space_terms(M, Mdot, J, Jdot, qdot, S, S_dot, nullspace_joint,
                             max_condition)
    W[:], W_dot[:], J_bar[:], J_bar_dot[:] = terms[0], terms[1], terms[2], terms[3]
    J_bar_inv[:], J_bar_inv_dot[:], M_inv[:] = terms[4], terms[5], terms[7]
    M_bar[:], Lambda_y[:], JPhi_Minv[:], velocity[:] = terms[8], terms[9], terms[11], terms[12]
    return terms[6], terms[10]


def compute_task_space(terms: RobotTerms, surface: SurfaceGeometry, nullspace_joint: int,
                       max_condition: float = 1e4) -> TaskSpace:
    """Builds J_bar (9), A (10) and the terms of (11), (14) at the state of `terms`
    (`task_space_terms`, on the surface frame at the TCP).

    `nullspace_joint` is the 0-based index of the joint q_v that parametrizes the self-motion.
    """
    ts = TaskSpace.empty()
    compute_task_space_into(ts, terms, surface, nullspace_joint, max_condition)
    return ts


def compute_task_space_into(ts: TaskSpace, terms: RobotTerms, surface: SurfaceGeometry,
                            nullspace_joint: int, max_condition: float = 1e4) -> None:
    """`compute_task_space` into the arrays of `ts` (e.g. from `TaskSpace.empty`)."""
    ts.phi, ts.S, S_dot = surface.local_frame(terms.p, terms.J[3:] @ terms.qdot)
    ts.condition, ts.Lambda_Phi = task_space_terms_into(
        terms.M, terms.Mdot, terms.J, terms.Jdot, terms.qdot, ts.S, S_dot, nullspace_joint,
        float(max_condition), ts.W, ts.Wdot, ts.J_bar, ts.J_bar_dot, ts.J_bar_inv,
        ts.J_bar_inv_dot, ts.M_inv, ts.M_bar, ts.Lambda_y, ts.JPhi_Minv, ts.velocity)


def external_task_forces(ts: TaskSpace, tau_ext: np.ndarray) -> np.ndarray:
    """(F_Phi, F_x, F_v)^ext of eq. (12) from external joint torques: tau_ext = -J_bar^T F^ext.

    For a wrench [m; f] exerted on the tool at the TCP by the environment (world frame),
    tau_ext = J^T wrench (`task_forces_of_wrench`)."""
    return -(ts.J_bar_inv.T @ tau_ext)


@kernel
def task_forces_of_wrench(J_bar_inv, J, wrench):
    """Eq. (12) for a TCP wrench: F^ext = -J_bar^-T J^T wrench."""
    return -(np.ascontiguousarray(J_bar_inv.T) @ (np.ascontiguousarray(J.T) @ wrench))


@warm_up
def _load_kernels(sample) -> None:
    # (compute_task_space, which made the sample, called task_space_terms_into.)
    terms, ts = sample.terms, sample.ts
    task_space_terms(terms.M, terms.Mdot, terms.J, terms.Jdot, terms.qdot, ts.S,
                     np.zeros((3, 3)), sample.nullspace_joint, 1e4)
    task_forces_of_wrench(ts.J_bar_inv, terms.J, np.array([0.0] * 5 + [10.0]))
    coriolis_x_product(ts.J_bar_inv, ts.J_bar_inv_dot, terms.M, np.ones(5),
                       np.ones(len(sample.q)))
    task_frame_map(ts.S)
    damped_inverse(ts.J_bar, 1e4)
    damped_spd_inverse(ts.Lambda_y, 1e4)
