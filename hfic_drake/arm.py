"""The LWR IV+ with its polishing tool: loading it into a plant, and its rigid-body terms.

`add_arm` is shared by the simulated plant and by the controllers' own model plant, so both
see the same kinematics and inertia. `RobotTerms` are the quantities of the seed's eq. (1)
and the TCP kinematics at one state; `ArmDynamics.evaluate` computes them from a plant
context (the controllers keep that context in a cache entry).
"""

import dataclasses as dc

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, JointActuatorIndex, SpatialInertia

from .resources import make_parser

NUM_JOINTS = 7
ARM_BASE_LINK = "lwr_link_0"
FLANGE_FRAME = "lwr_flange"
TOOL_BODY = "tool_body"
TCP_FRAME = "tcp"


@dc.dataclass(frozen=True)
class ArmHandles:
    arm: object  # ModelInstanceIndex
    tool: object  # ModelInstanceIndex


def add_arm(plant: MultibodyPlant, arm_model: str, tool_model: str,
            motor_inertia_scale: float, scene_graph=None) -> ArmHandles:
    """Adds the arm (base welded to the world origin) and the tool welded to the flange.

    The model's rotor inertias are scaled by `motor_inertia_scale` (B_theta / B): under the
    joint torque controller the link side feels the shaped motor inertia B_theta, which a
    rigid-joint plant lumps into the joints as reflected inertia."""
    parser = make_parser(plant, scene_graph)
    (arm,) = parser.AddModels(url=arm_model)
    (tool,) = parser.AddModels(url=tool_model)
    for i in range(plant.num_actuators()):  # (per-instance index lists need Finalize)
        actuator = plant.get_mutable_joint_actuator(JointActuatorIndex(i))
        if actuator.model_instance() == arm:
            actuator.set_default_rotor_inertia(actuator.default_rotor_inertia()
                                               * motor_inertia_scale)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(ARM_BASE_LINK, arm))
    plant.WeldFrames(plant.GetFrameByName(FLANGE_FRAME, arm),
                     plant.GetFrameByName(TOOL_BODY, tool), RigidTransform())
    return ArmHandles(arm=arm, tool=tool)


def make_arm_model(arm_model: str, tool_model: str,
                   motor_inertia_scale: float) -> tuple[MultibodyPlant, ArmHandles]:
    """A continuous plant of arm + tool only: the controllers' and observers' model."""
    plant = MultibodyPlant(time_step=0.0)
    handles = add_arm(plant, arm_model, tool_model, motor_inertia_scale)
    plant.Finalize()
    if plant.num_positions() != NUM_JOINTS or plant.num_actuators() != NUM_JOINTS:
        raise ValueError(f"{arm_model}: expected a {NUM_JOINTS}-joint arm with an actuator "
                         f"per joint, got {plant.num_positions()} positions and "
                         f"{plant.num_actuators()} actuators")
    return plant, handles


def joint_limits(plant: MultibodyPlant) -> dict[str, np.ndarray]:
    """Position [rad], velocity [rad/s] and torque [Nm] limits, upper bounds (symmetric)."""
    return dict(
        position_lower=plant.GetPositionLowerLimits(),
        position_upper=plant.GetPositionUpperLimits(),
        velocity=plant.GetVelocityUpperLimits(),
        torque=np.array([plant.get_joint_actuator(i).effort_limit()
                         for i in plant.GetJointActuatorIndices()]),
    )


@dc.dataclass
class RobotTerms:
    """Rigid-body terms at (q, qdot), in the seed's notation of eq. (1):
    M qdd + C qdot + g = tau + tau_ext.

    The TCP twist is V = J qdot with V = [omega; v] (Drake's spatial velocity order) in the
    world frame, and dV/dt = J qdd + Jdot qdot."""

    q: np.ndarray
    qdot: np.ndarray
    M: np.ndarray  # (7, 7)
    C: np.ndarray  # (7, 7) Coriolis matrix with Mdot = C + C^T (Christoffel symbols)
    g: np.ndarray  # (7,) gravity torque, g = dV_g/dq
    p: np.ndarray  # (3,) TCP position in world
    R: np.ndarray  # (3, 3) TCP orientation in world
    J: np.ndarray  # (6, 7) TCP spatial-velocity Jacobian [J_omega; J_p], world frame
    Jdot: np.ndarray  # (6, 7) its time derivative along qdot

    @property
    def Mdot(self) -> np.ndarray:
        return self.C + self.C.T


class ArmDynamics:
    """Evaluates RobotTerms on a plant of arm + tool (e.g. from `make_arm_model`).

    Contexts are passed in, never stored, so that clones of a diagram context stay
    independent; `create_contexts` makes the pair a caller keeps (in a cache entry).
    `tool_mass_scale` scales the tool's spatial inertia in those contexts (a model error)."""

    def __init__(self, plant: MultibodyPlant, tool_mass_scale: float = 1.0):
        self.plant = plant
        self._tool_mass_scale = tool_mass_scale
        self.plant_ad = plant.ToAutoDiffXd()
        self._tcp = plant.GetFrameByName(TCP_FRAME)
        self._tcp_ad = self.plant_ad.GetFrameByName(TCP_FRAME)
        self._world = plant.world_frame()
        self._world_ad = self.plant_ad.world_frame()

    def create_contexts(self):
        context, context_ad = self.plant.CreateDefaultContext(), self.plant_ad.CreateDefaultContext()
        if self._tool_mass_scale != 1.0:  # (the autodiff twin only serves kinematics)
            tool = self.plant.GetBodyByName(TOOL_BODY)
            M = tool.default_spatial_inertia()
            tool.SetSpatialInertiaInBodyFrame(context, SpatialInertia(
                M.get_mass() * self._tool_mass_scale, M.get_com(), M.get_unit_inertia()))
        return context, context_ad

    def tcp_pose(self, context) -> RigidTransform:
        return self.plant.CalcRelativeTransform(context, self._world, self._tcp)

    def tcp_jacobian(self, context) -> np.ndarray:
        return self.plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, self._tcp, np.zeros(3), self._world, self._world)

    def coriolis_matrix(self, context, q, qdot) -> np.ndarray:
        """C(q, qdot) from the bias term: C w = b(w, qdot) with the symmetric bilinear form
        b of the Christoffel symbols, and b(u, w) = (bias(u + w) - bias(u - w)) / 4."""
        plant = self.plant
        n = len(qdot)
        C = np.empty((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = 1.0
            plant.SetVelocities(context, qdot + e)
            plus = plant.CalcBiasTerm(context)
            plant.SetVelocities(context, qdot - e)
            C[:, j] = 0.25 * (plus - plant.CalcBiasTerm(context))
        plant.SetVelocities(context, qdot)
        return C

    def jacobian_derivative(self, context_ad, q, qdot) -> np.ndarray:
        """Jdot = dJ/dq . qdot, exactly, by forward-mode autodiff along qdot."""
        q_ad = InitializeAutoDiff(q, qdot.reshape(-1, 1)).reshape(-1)
        self.plant_ad.SetPositions(context_ad, q_ad)
        J_ad = self.plant_ad.CalcJacobianSpatialVelocity(
            context_ad, JacobianWrtVariable.kV, self._tcp_ad, np.zeros(3, dtype=AutoDiffXd) +
            AutoDiffXd(0.0), self._world_ad, self._world_ad)
        return ExtractGradient(J_ad.reshape(-1)).reshape(J_ad.shape)

    def evaluate(self, context, context_ad, q, qdot) -> RobotTerms:
        """All terms at (q, qdot); `context` is left at (q, qdot)."""
        q = np.asarray(q, dtype=float)
        qdot = np.asarray(qdot, dtype=float)
        plant = self.plant
        plant.SetPositions(context, q)
        plant.SetVelocities(context, qdot)
        X = self.tcp_pose(context)
        return RobotTerms(
            q=q, qdot=qdot,
            M=plant.CalcMassMatrix(context),
            C=self.coriolis_matrix(context, q, qdot),
            g=-plant.CalcGravityGeneralizedForces(context),
            p=X.translation(), R=X.rotation().matrix(),
            J=self.tcp_jacobian(context),
            Jdot=self.jacobian_derivative(context_ad, q, qdot),
        )

