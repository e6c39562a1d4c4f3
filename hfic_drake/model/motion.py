"""The vocabulary of desired motion: the sample a trajectory gives each tick
(`DesiredMotion`), the rotation error and exponential between orientations, and the
minimum-jerk blend that paths, force profiles and the activation share."""

import dataclasses as dc
import math

import numpy as np

from .compiled import kernel, warm_up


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


@kernel
def orientation_error(R: np.ndarray, R_des: np.ndarray) -> np.ndarray:
    """Rotation vector e (world frame) with R = exp([e]x) R_des; |e| < pi."""
    R_err = R @ R_des.T
    trace = R_err[0, 0] + R_err[1, 1] + R_err[2, 2]
    angle = math.acos(min(max(0.5 * (trace - 1.0), -1.0), 1.0))
    axis_sin = 0.5 * np.array([R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0],
                               R_err[1, 0] - R_err[0, 1]])
    if angle < 1e-6:
        return axis_sin  # sin(angle) ~ angle
    if math.pi - angle < 1e-6:
        raise FloatingPointError("orientation error of pi: the rotation axis is undefined")
    return axis_sin * (angle / math.sin(angle))


def min_jerk(tau: float) -> float:
    """The quintic 10 t^3 - 15 t^4 + 6 t^5 on [0, 1], clamped: zero rate and acceleration at
    both ends."""
    t = min(max(tau, 0.0), 1.0)
    return t ** 3 * (10.0 + t * (-15.0 + 6.0 * t))


def min_jerk_integral(tau: float) -> float:
    """Integral of min_jerk from 0 to tau (tau in [0, 1])."""
    return tau ** 4 * (2.5 + tau * (-3.0 + tau))


def exp_so3(e: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(e)
    if angle < 1e-12:
        return np.eye(3)
    k = e / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


@warm_up
def _load_kernels(sample) -> None:
    # The trajectories call it on C-order arrays and on Drake's rotation matrices, in
    # Fortran order.
    R_C, R_F = np.ascontiguousarray(sample.terms.R), np.asfortranarray(sample.terms.R)
    for R, R_des in ((R_C, R_C), (R_C, R_F), (R_F, R_F)):
        orientation_error(R, R_des)
