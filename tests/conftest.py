"""Shared fixtures and helpers: the controllers' arm model, seeded random states, and the
pad's contact law on the table."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, ContactModel
from pydrake.systems.framework import DiagramBuilder

from hfic_drake.arm import ArmDynamics, make_arm_model
from hfic_drake.resources import make_parser
from hfic_drake.scenario import Robot

ARM = Robot()
TOOL_URL = "package://hfic_drake/polishing_tool.sdf"
TABLE_URL = "package://hfic_drake/table.sdf"
TCP_OFFSET = 0.105  # [m] the TCP from the flange, along the tool axis


@pytest.fixture(scope="session")
def dynamics() -> ArmDynamics:
    plant, _ = make_arm_model(ARM.arm_model, ARM.tool_model, ARM.motor_inertia_scale)
    return ArmDynamics(plant)


@pytest.fixture
def rng():
    return np.random.default_rng(20230413)


def coriolis_of(dynamics: ArmDynamics, terms):
    """w -> C(q, qdot) w at the state of `terms` (what the hybrid controller passes its law)."""
    context = dynamics.create_context()
    dynamics.plant.SetPositions(context, terms.q)
    return lambda w: dynamics.coriolis_product(context, terms.qdot, w)


def random_configuration(rng, spread_deg: float = 25.0) -> np.ndarray:
    """A random configuration around the default polishing pose (well inside the limits)."""
    return np.deg2rad(np.array(ARM.q0_deg) + rng.uniform(-spread_deg, spread_deg, 7))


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
