"""Inverse kinematics of the TCP: places the robot at a trajectory's start.

A damped least-squares Newton iteration on the 6-D pose error, with the redundancy used to
stay close to the seed configuration, and joint limits enforced by clamping. It is small and
deterministic, which is all a start configuration needs.
"""

import numpy as np

from .arm import ArmDynamics
from .motion import orientation_error


class UnreachableError(ValueError):
    """No joint configuration within the limits reaches the requested TCP pose."""


def solve_tcp_pose(dynamics: ArmDynamics, context, p_des: np.ndarray, R_des: np.ndarray,
                   q_seed: np.ndarray, tolerance: float = 1e-9,
                   max_iterations: int = 200) -> np.ndarray:
    """Joint angles with TCP pose (p_des, R_des), starting from and staying near q_seed.

    Raises UnreachableError when the iteration does not converge within the limits."""
    plant = dynamics.plant
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    q = np.clip(np.asarray(q_seed, dtype=float), lower, upper)
    damping = 1e-6  # keeps steps bounded near singular poses
    for _ in range(max_iterations):
        plant.SetPositions(context, q)
        X = dynamics.tcp_pose(context)
        error = np.concatenate([orientation_error(R_des, X.rotation().matrix()),
                                p_des - X.translation()])
        if np.linalg.norm(error) < tolerance:
            return q
        J = dynamics.tcp_jacobian(context)
        J_damped = J.T @ np.linalg.inv(J @ J.T + damping * np.eye(6))
        null_step = (np.eye(len(q)) - np.linalg.pinv(J) @ J) @ (q_seed - q)
        step = J_damped @ np.clip(error, -0.2, 0.2) + 0.5 * null_step
        q = np.clip(q + step, lower, upper)
    raise UnreachableError(
        f"the TCP pose p = {np.round(p_des, 4)} m (tool normal to the surface) is not "
        f"reachable within the joint limits from the seed q = "
        f"{np.round(np.rad2deg(q_seed), 1)} deg (remaining error {np.linalg.norm(error):.2e})")
