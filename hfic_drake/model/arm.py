"""An arm (a scenario's `robot.arm` entry) with its polishing tool: loading it into a plant,
and its rigid-body terms.

`add_arm` is shared by the simulated plant and by the controllers' own model plant, so both
see the same kinematics and inertia. `RobotTerms` are the quantities of the seed's eq. (1)
and the TCP kinematics at one state; `ArmDynamics.evaluate` computes them
(`robot_model.RobotModel` once per tick for every system that needs the model).
"""

import dataclasses as dc

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, JointActuatorIndex

from ..scenario.resources import make_parser
from ..scenario.schema import Arm, NUM_JOINTS
from .rigid_body_terms import RigidBodyTerms

TOOL_BODY = "tool_body"
TCP_FRAME = "tcp"


@dc.dataclass(frozen=True)
class ArmHandles:
    arm: object  # ModelInstanceIndex
    tool: object  # ModelInstanceIndex


def add_arm(plant: MultibodyPlant, arm: Arm, tool_model: str, motor_inertia_scale: float,
            scene_graph=None) -> ArmHandles:
    """Adds the arm of entry `arm` (its base frame welded to the world origin) and the tool
    welded to its flange frame, turned by the entry's tool_mount_deg about the flange's z.

    The model's rotor inertias are scaled by `motor_inertia_scale` (B_theta / B): under the
    joint torque controller the link side feels the shaped motor inertia B_theta, which a
    rigid-joint plant lumps into the joints as reflected inertia."""
    parser = make_parser(plant, scene_graph)
    (instance,) = parser.AddModels(url=arm.model)
    (tool,) = parser.AddModels(url=tool_model)
    for i in range(plant.num_actuators()):  # (per-instance index lists need Finalize)
        actuator = plant.get_mutable_joint_actuator(JointActuatorIndex(i))
        if actuator.model_instance() == instance:
            actuator.set_default_rotor_inertia(actuator.default_rotor_inertia()
                                               * motor_inertia_scale)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(arm.base_frame, instance))
    plant.WeldFrames(plant.GetFrameByName(arm.flange_frame, instance),
                     plant.GetFrameByName(TOOL_BODY, tool),
                     RigidTransform(RotationMatrix.MakeZRotation(np.deg2rad(arm.tool_mount_deg))))
    return ArmHandles(arm=instance, tool=tool)


def make_arm_model(arm: Arm, tool_model: str,
                   motor_inertia_scale: float) -> tuple[MultibodyPlant, ArmHandles]:
    """A continuous plant of arm + tool only: the controllers' and observers' model."""
    plant = MultibodyPlant(time_step=0.0)
    handles = add_arm(plant, arm, tool_model, motor_inertia_scale)
    plant.Finalize()
    if plant.num_positions() != NUM_JOINTS or plant.num_actuators() != NUM_JOINTS:
        raise ValueError(f"{arm.model}: expected a {NUM_JOINTS}-joint arm with an actuator "
                         f"per joint, got {plant.num_positions()} positions and "
                         f"{plant.num_actuators()} actuators")
    return plant, handles


def joint_limits(plant: MultibodyPlant) -> dict[str, np.ndarray]:
    """Position [rad], velocity [rad/s] and torque [Nm] limits, upper bounds (symmetric)."""
    return dict(
        position_lower=plant.GetPositionLowerLimits(),
        position_upper=plant.GetPositionUpperLimits(),
        velocity=plant.GetVelocityUpperLimits(),
        torque=np.array([a.effort_limit() for a in map(plant.get_joint_actuator,
                                                       plant.GetJointActuatorIndices())
                         if not a.has_controller()]),  # (the motors, not friction.py's)
    )


@dc.dataclass
class RobotTerms:
    """Rigid-body terms at (q, qdot), in the seed's notation of eq. (1):
    M qdd + C qdot + g = tau + tau_ext, with the Christoffel C, so Mdot = C + C^T.

    The TCP twist is V = J qdot with V = [omega; v] (Drake's spatial velocity order) in the
    world frame, and dV/dt = J qdd + Jdot qdot."""

    q: np.ndarray
    qdot: np.ndarray
    M: np.ndarray  # (7, 7)
    Mdot: np.ndarray  # (7, 7) dM/dt along qdot
    C: np.ndarray  # (7, 7) C(q, qdot), Christoffel: C(q, qdot) w = C(q, w) qdot
    C_qdot: np.ndarray  # (7,) C(q, qdot) qdot
    g: np.ndarray  # (7,) gravity torque, g = dV_g/dq
    p: np.ndarray  # (3,) TCP position in world
    R: np.ndarray  # (3, 3) TCP orientation in world
    J: np.ndarray  # (6, 7) TCP spatial-velocity Jacobian [J_omega; J_p], world frame
    Jdot: np.ndarray  # (6, 7) its time derivative along qdot

    @classmethod
    def empty(cls, n: int = NUM_JOINTS) -> "RobotTerms":
        """Terms of an n-joint arm with their arrays allocated, unset: the per-context value
        that `ArmDynamics.evaluate_into` fills at every tick (no allocation then)."""
        return cls(q=np.empty(n), qdot=np.empty(n), M=np.empty((n, n)), Mdot=np.empty((n, n)),
                   C=np.empty((n, n)), C_qdot=np.empty(n), g=np.empty(n), p=np.empty(3),
                   R=np.empty((3, 3)), J=np.empty((6, n)), Jdot=np.empty((6, n)))

    @property
    def CT_qdot(self) -> np.ndarray:
        """C^T qdot = Mdot qdot - C qdot (the momentum observer's term)."""
        return self.Mdot @ self.qdot - self.C_qdot


_ORIGIN = np.zeros(3)  # the TCP in its own frame


class ArmDynamics:
    """The controllers' model of a plant of arm + tool (e.g. from `make_arm_model`): its
    RobotTerms per tick (`evaluate`, by `rigid_body_terms.RigidBodyTerms`, Pinocchio's
    algorithms on a translation of the plant) and the TCP kinematics on Drake contexts
    (the inverse kinematics and the logs).

    `inertias` (body name -> SpatialInertia, model_error.model_inertias) replace the true
    ones in the contexts of `create_context` and in the terms of `evaluate` (the
    controllers' model error); the plant's default context stays true."""

    def __init__(self, plant: MultibodyPlant, inertias: dict | None = None):
        self.plant = plant
        self._inertias = dict(inertias or {})
        self._tcp = plant.GetFrameByName(TCP_FRAME)
        self._world = plant.world_frame()
        self.pinocchio_terms = RigidBodyTerms(plant, self.create_context(), TCP_FRAME)

    def create_context(self):
        context = self.plant.CreateDefaultContext()
        for name, M in self._inertias.items():
            self.plant.GetBodyByName(name).SetSpatialInertiaInBodyFrame(context, M)
        return context

    def tcp_pose(self, context) -> RigidTransform:
        return self.plant.CalcRelativeTransform(context, self._world, self._tcp)

    def tcp_jacobian(self, context) -> np.ndarray:
        return self.plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, self._tcp, _ORIGIN, self._world, self._world)

    def evaluate(self, q, qdot) -> RobotTerms:
        """All terms at (q, qdot), Mdot and Jdot exact."""
        terms = RobotTerms.empty(len(q))
        self.evaluate_into(terms, q, qdot)
        return terms

    def evaluate_into(self, terms: RobotTerms, q, qdot) -> None:
        """`evaluate` into the arrays of `terms` (e.g. from `RobotTerms.empty`)."""
        terms.q[:] = q
        terms.qdot[:] = qdot
        self.pinocchio_terms.evaluate_into(terms, terms.q, terms.qdot)
