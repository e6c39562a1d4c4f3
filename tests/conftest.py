"""Shared fixtures and helpers: the controllers' arm model, seeded random states, the test
surfaces and impedance settings, the observer's closed-loop rig (a joint PD on the arm), and
the pad's contact law on the table."""

import dataclasses as dc
import functools

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (AddMultibodyPlant, AddMultibodyPlantSceneGraph,
                                     ContactModel, ExternallyAppliedSpatialForce,
                                     MultibodyPlantConfig)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder, LeafSystem, ValueProducer
from pydrake.trajectories import PiecewisePolynomial

from hfic_drake.control import laws as law
from hfic_drake.control.laws import ImpedanceSettings
from hfic_drake.model.arm import (ArmDynamics, RobotTerms, TCP_FRAME, TOOL_BODY, add_arm,
                                  make_arm_model)
from hfic_drake.model.surfaces import CylinderGeometry, PlaneGeometry, SphereGeometry
from hfic_drake.scenario.resources import make_parser
from hfic_drake.scenario.schema import Lwr4Plus, Panda, Robot

ARM = Robot()
ARMS = {"lwr4plus": Lwr4Plus(), "panda": Panda()}  # every arm entry, for the law tests
TOOL_URL = "package://hfic_drake/polishing_tool.sdf"
TABLE_URL = "package://hfic_drake/table.sdf"
TCP_OFFSET = 0.105  # [m] the TCP from the flange, along the tool axis


@functools.cache
def arm_dynamics(name: str) -> ArmDynamics:
    """The controllers' model of arm ARMS[name] with the tool (as the default robot)."""
    plant, _ = make_arm_model(ARMS[name], ARM.tool_model, ARM.motor_inertia_scale)
    return ArmDynamics(plant)


@pytest.fixture(scope="session")
def dynamics() -> ArmDynamics:
    return arm_dynamics("lwr4plus")


@pytest.fixture
def rng():
    return np.random.default_rng(20230413)


def random_configuration(rng, spread_deg: float = 25.0, arm=ARM.arm) -> np.ndarray:
    """A random configuration around the arm's q0, its polishing pose (well inside the
    limits)."""
    return np.deg2rad(np.array(arm.q0_deg) + rng.uniform(-spread_deg, spread_deg, 7))


def new_plant():
    """(builder, continuous plant with scene graph, strict parser)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    parser = make_parser(plant, scene_graph)
    parser.SetStrictParsing()  # Any parser warning becomes an error.
    return builder, plant, scene_graph, parser


def pad_depth_for_force(force, E=3.0e6, R=0.025):
    """Inverse of Drake's linear sphere field on a rigid half-space,
    F = pi E (d^2 - 2 d^3 / (3 R)), by Newton iteration."""
    d = np.sqrt(force / (np.pi * E))
    for _ in range(20):
        f = np.pi * E * (d**2 - 2 * d**3 / (3 * R)) - force
        d -= f / (np.pi * E * (2 * d - 2 * d**2 / R))
    return d


def pad_insets(depths=(0.8e-3, 1.2e-3, 1.6e-3)):
    """The pad pressed to each depth into the table (static, tool pointing down): returns
    d - d_law(F) for each, the constant by which the mesh sits inside the sphere."""
    builder, plant, scene_graph, parser = new_plant()
    (tool,) = parser.AddModels(url=TOOL_URL)
    (table,) = parser.AddModels(url=TABLE_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table_top", table))
    plant.set_contact_model(ContactModel.kHydroelasticWithFallback)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    insets = []
    for d in depths:
        # Tool pointing down (+z of tool_body along world -z), tip at z = -d.
        X_WT = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0, 0, TCP_OFFSET - d])
        plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("tool_body", tool), X_WT)
        results = plant.get_contact_results_output_port().Eval(plant_context)
        assert results.num_hydroelastic_contacts() == 1
        assert results.num_point_pair_contacts() == 0
        force = abs(results.hydroelastic_contact_info(0).F_Ac_W().translational()[2])
        insets.append(d - pad_depth_for_force(force))
    return insets


SURFACES = {
    "plane": PlaneGeometry([0.55, 0.0, 0.25], np.eye(3)),
    "cylinder": CylinderGeometry([0.55, 0.0, 0.15], [1.0, 0.0, 0.0], 0.1, [0.0, 0.0, 1.0]),
}
NULLSPACE_JOINT = 2


def controller_settings() -> ImpedanceSettings:
    """The experiments' impedance (Table I) about the default pose."""
    return ImpedanceSettings(K_x=law.stiffness_matrix(1500.0, 300.0), damping_ratio=0.7,
                             nullspace_joint=NULLSPACE_JOINT,
                             q_v_des=np.deg2rad(ARM.arm.q0_deg[NULLSPACE_JOINT]),
                             nullspace_stiffness=20.0, nullspace_damping=5.0)


PLANT_STEP = 1.0 / 3000.0
PERIOD = 1e-3
Q0 = np.deg2rad(ARM.arm.q0_deg)
# [m; f] on the tool at the TCP, world frame [Nm, N].
WRENCH = np.array([0.3, -0.2, 0.5, 5.0, -3.0, 10.0])
KP = np.array([600.0, 600.0, 300.0, 300.0, 100.0, 50.0, 30.0])
KD = np.array([40.0, 40.0, 20.0, 20.0, 5.0, 3.0, 2.0])


# --- Test rig: a joint-space PD with gravity compensation tracking a sinusoid. -----------------

@dc.dataclass
class _GravityScratch:
    context: object
    g: np.ndarray = None


class JointPDGravity(LeafSystem):
    """tau = g(q) + K_p (q_d - q) + K_d (qdot_d - qdot), discrete at `period` (test driver).

    Inputs `estimated_state` (14) and `desired_state` (14); output `actuation` (7)."""

    def __init__(self, model_plant, kp, kd, period):
        super().__init__()
        self._plant, self._kp, self._kd = model_plant, kp, kd
        self._state = self.DeclareVectorInputPort("estimated_state", 14)
        self._desired = self.DeclareVectorInputPort("desired_state", 14)
        self._model = self.DeclareCacheEntry(
            description="gravity torque at the estimated state",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    _GravityScratch(model_plant.CreateDefaultContext())),
                calc=self._calc_gravity),
            prerequisites_of_calc={self.input_port_ticket(self._state.get_index())})
        self._tau = self.DeclareDiscreteState(7)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("actuation", self._tau)

    def _calc_gravity(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        self._plant.SetPositions(scratch.context, self._state.Eval(context)[:7])
        scratch.g = -self._plant.CalcGravityGeneralizedForces(scratch.context)

    def _update(self, context, discrete_state):
        x, x_d = self._state.Eval(context), self._desired.Eval(context)
        g = self._model.Eval(context).g
        discrete_state.set_value(
            self._tau, g + self._kp * (x_d[:7] - x[:7]) + self._kd * (x_d[7:] - x[7:]))


def sinusoid(q0, amplitude, omega, duration, hold=0.0) -> PiecewisePolynomial:
    """q_d = q0 + A (sin(w s + phi_i) - sin(phi_i)), s = t - hold (q0 before), per joint
    phases phi_i, as a cubic Hermite trajectory of [q; qdot]; peak rate A w."""
    phases = 0.7 * np.arange(7)
    times = np.arange(0.0, duration + 0.01, 0.002)
    s = np.maximum(times - hold, 0.0)[None, :]
    moving = (times >= hold)[None, :]
    q = q0[:, None] + amplitude * (np.sin(omega * s + phases[:, None])
                                   - np.sin(phases[:, None]))
    qdot = moving * amplitude * omega * np.cos(omega * s + phases[:, None])
    return PiecewisePolynomial.CubicHermite(times, q, qdot)


def add_plant(builder):
    """The simulated arm + tool (not finalized): discrete, 3 kHz, lagged contact."""
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=PLANT_STEP, discrete_contact_approximation="lagged"),
        builder)
    handles = add_arm(plant, ARM.arm, ARM.tool_model, ARM.motor_inertia_scale,
                      scene_graph)
    return plant, scene_graph, handles


def add_driver(builder, plant, handles, desired_source):
    model, _ = make_arm_model(ARM.arm, ARM.tool_model, ARM.motor_inertia_scale)
    pd = builder.AddNamedSystem("pd", JointPDGravity(model, KP, KD, PERIOD))
    builder.Connect(desired_source.get_output_port(), pd.GetInputPort("desired_state"))
    builder.Connect(plant.get_state_output_port(handles.arm),
                    pd.GetInputPort("estimated_state"))
    builder.Connect(pd.GetOutputPort("actuation"), plant.get_actuation_input_port(handles.arm))
    return pd


def applied_tcp_wrench(plant, wrench) -> ExternallyAppliedSpatialForce:
    F = ExternallyAppliedSpatialForce()
    F.body_index = plant.GetBodyByName(TOOL_BODY).index()
    F.p_BoBq_B = plant.GetFrameByName(TCP_FRAME).GetFixedPoseInBodyFrame().translation()
    F.F_Bq_W = SpatialForce(wrench[:3], wrench[3:])
    return F


# The test surfaces and a sphere (a surface no scenario uses, for generality).
EVERY_SURFACE = dict(SURFACES, sphere=SphereGeometry([0.55, 0.0, 0.1], 0.15))


class ExactModel:
    """The exact per-system evaluation: C column by column from the bias term by
    polarization, C e_j = (bias(qdot + e_j) - bias(qdot - e_j)) / 4, and Jdot by forward
    autodiff of J along qdot."""

    def __init__(self, dynamics: ArmDynamics):
        self.plant = dynamics.plant
        self.context = dynamics.create_context()
        self.plant_ad = self.plant.ToAutoDiffXd()
        self.context_ad = self.plant_ad.CreateDefaultContext()

    def coriolis_matrix(self, q, qdot):
        plant, context = self.plant, self.context
        plant.SetPositions(context, q)
        C = np.empty((7, 7))
        for j, e in enumerate(np.eye(7)):
            plant.SetVelocities(context, qdot + e)
            plus = plant.CalcBiasTerm(context)
            plant.SetVelocities(context, qdot - e)
            C[:, j] = 0.25 * (plus - plant.CalcBiasTerm(context))
        return C

    def jacobian_derivative(self, q, qdot):
        plant = self.plant_ad
        plant.SetPositions(self.context_ad, InitializeAutoDiff(q, qdot.reshape(-1, 1))
                           .reshape(-1))
        world = plant.world_frame()
        J = plant.CalcJacobianSpatialVelocity(
            self.context_ad, JacobianWrtVariable.kV, plant.GetFrameByName(TCP_FRAME),
            np.full(3, AutoDiffXd(0.0)), world, world)
        return ExtractGradient(J.reshape(-1)).reshape(J.shape)

    def terms(self, q, qdot):
        """(RobotTerms, C) with every term from the exact evaluation."""
        C = self.coriolis_matrix(q, qdot)
        plant, context = self.plant, self.context
        plant.SetPositions(context, q)
        plant.SetVelocities(context, qdot)
        tcp, world = plant.GetFrameByName(TCP_FRAME), plant.world_frame()
        X = plant.CalcRelativeTransform(context, world, tcp)
        terms = RobotTerms(
            q=q, qdot=qdot, M=plant.CalcMassMatrix(context), Mdot=C + C.T, C=C, C_qdot=C @ qdot,
            g=-plant.CalcGravityGeneralizedForces(context), p=X.translation(),
            R=X.rotation().matrix(),
            J=plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, tcp,
                                                np.zeros(3), world, world),
            Jdot=self.jacobian_derivative(q, qdot))
        return terms, C
