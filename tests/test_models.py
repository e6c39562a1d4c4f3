"""Checks of the model files in models/: arm, polishing tool, table and cylinder.

Expected numbers come from /work/shared/MODEL_FACTS.md (KUKA LWR IV+: kuka-isir kinematics
and CAD inertias, CentroEPiaggio limits) and from the tool/work-piece specification.
"""

import json
import logging
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import HalfSpace, TriangleSurfaceMesh, VolumeMesh
from pydrake.math import RigidTransform
from pydrake.multibody.tree import ModelInstanceIndex, RevoluteJoint

from conftest import TABLE_URL, TCP_OFFSET, TOOL_URL, new_plant, pad_insets

ARM_URL = "package://hfic_drake/kuka_lwr4plus.sdf"
# The resolutions chosen by benchmarks/mesh_convergence.py --write.
MESH_STUDY = json.loads(
    (Path(__file__).parent.parent / "benchmarks" / "mesh_convergence.json").read_text())
CYLINDER_URL = "package://hfic_drake/cylinder.sdf"

# MODEL_FACTS "Limits" table (CentroEPiaggio lwr_description), degrees / deg/s / Nm.
LIMITS_DEG = {
    "lwr_joint_1": (170.0, 110.0, 176.0),
    "lwr_joint_2": (120.0, 110.0, 176.0),
    "lwr_joint_3": (170.0, 128.0, 100.0),
    "lwr_joint_4": (120.0, 128.0, 100.0),
    "lwr_joint_5": (170.0, 204.0, 100.0),
    "lwr_joint_6": (120.0, 184.0, 38.0),
    "lwr_joint_7": (170.0, 184.0, 38.0),
}
AXES = {
    "lwr_joint_1": (0, 0, 1),
    "lwr_joint_2": (0, -1, 0),
    "lwr_joint_3": (0, 0, 1),
    "lwr_joint_4": (0, 1, 0),
    "lwr_joint_5": (0, 0, 1),
    "lwr_joint_6": (0, -1, 0),
    "lwr_joint_7": (0, 0, 1),
}
# MODEL_FACTS link masses (kuka-isir CAD), base first.
LINK_MASSES = [1.2103, 2.3034, 2.3034, 2.3034, 2.3034, 1.6006, 1.4930, 0.1087]
FLANGE_Z = 1.1785


class ArmWithTool:
    def __init__(self):
        builder, plant, scene_graph, parser = new_plant()
        (self.arm,) = parser.AddModels(url=ARM_URL)
        (self.tool,) = parser.AddModels(url=TOOL_URL)
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("lwr_link_0", self.arm))
        plant.WeldFrames(
            plant.GetFrameByName("lwr_flange", self.arm),
            plant.GetFrameByName("tool_body", self.tool),
        )
        plant.Finalize()
        self.plant = plant
        self.scene_graph = scene_graph
        self.context = plant.CreateDefaultContext()

    def frame_origin(self, q, frame_name, model):
        self.plant.SetPositions(self.context, self.arm, q)
        frame = self.plant.GetFrameByName(frame_name, model)
        return frame.CalcPoseInWorld(self.context).translation()


@pytest.fixture(scope="module")
def arm_tool():
    return ArmWithTool()


def _geometry_by_name(plant, scene_graph, body, name):
    inspector = scene_graph.model_inspector()
    for geometry_id in plant.GetCollisionGeometriesForBody(body):
        if inspector.GetName(geometry_id).split("::")[-1] == name:
            return geometry_id
    raise AssertionError(f"no collision geometry named {name!r} on {body.name()}")


def _hydroelastic_kind(scene_graph, geometry_id):
    """'rigid' / 'compliant' from the inspector: the `hydroelastic` group must carry a
    `compliance_type`; pydrake cannot unwrap that C++ enum, so the kind is read from the
    hydroelastic representation SceneGraph built for it (rigid: surface mesh, compliant:
    volume mesh)."""
    inspector = scene_graph.model_inspector()
    props = inspector.GetProximityProperties(geometry_id)
    assert props.HasProperty("hydroelastic", "compliance_type")
    mesh = inspector.maybe_get_hydroelastic_mesh(geometry_id)
    if isinstance(inspector.GetShape(geometry_id), HalfSpace):
        # No mesh: a rigid half-space is analytic; a compliant one would need a slab.
        assert not props.HasProperty("hydroelastic", "slab_thickness")
        return "rigid"
    if isinstance(mesh, TriangleSurfaceMesh):
        return "rigid"
    if isinstance(mesh, VolumeMesh):
        return "compliant"
    raise AssertionError(f"geometry has no hydroelastic representation: {mesh!r}")


# 1 -------------------------------------------------------------------------------------
def test_arm_masses_and_limits(arm_tool):
    plant, arm = arm_tool.plant, arm_tool.arm
    masses = [
        plant.GetBodyByName(f"lwr_link_{i}", arm).default_mass() for i in range(8)
    ]
    np.testing.assert_allclose(masses, LINK_MASSES, rtol=1e-12)
    assert sum(masses) == pytest.approx(13.6, rel=0.01)
    assert sum(masses) == pytest.approx(13.6262, rel=1e-9)

    actuators = {
        plant.get_joint_actuator(index).joint().name(): plant.get_joint_actuator(index)
        for index in plant.GetJointActuatorIndices(arm)
    }
    assert sorted(actuators) == sorted(LIMITS_DEG)
    for name, (pos_deg, vel_deg, effort) in LIMITS_DEG.items():
        joint = plant.GetJointByName(name, arm)
        assert isinstance(joint, RevoluteJoint)
        i = int(name[-1])
        assert joint.parent_body().name() == f"lwr_link_{i - 1}"
        assert joint.child_body().name() == f"lwr_link_{i}"
        np.testing.assert_allclose(joint.position_lower_limits(), [-np.radians(pos_deg)], rtol=1e-6)
        np.testing.assert_allclose(joint.position_upper_limits(), [np.radians(pos_deg)], rtol=1e-6)
        np.testing.assert_allclose(joint.velocity_lower_limits(), [-np.radians(vel_deg)], rtol=1e-6)
        np.testing.assert_allclose(joint.velocity_upper_limits(), [np.radians(vel_deg)], rtol=1e-6)
        np.testing.assert_allclose(actuators[name].effort_limit(), effort, rtol=1e-6)
        # No joint damping in the model: the drive is modelled elsewhere.
        np.testing.assert_array_equal(joint.default_damping_vector(), [0.0])


# 2 -------------------------------------------------------------------------------------
def test_forward_kinematics_at_zero(arm_tool):
    q0 = np.zeros(7)
    np.testing.assert_allclose(
        arm_tool.frame_origin(q0, "lwr_flange", arm_tool.arm), [0, 0, FLANGE_Z], atol=1e-9
    )
    np.testing.assert_allclose(
        arm_tool.frame_origin(q0, "tcp", arm_tool.tool), [0, 0, FLANGE_Z + TCP_OFFSET], atol=1e-9
    )
    # Joint frames at q = 0 (kuka-isir segment split).
    z_links = [0.0, 0.102, 0.3105, 0.502, 0.7105, 0.902, 1.1005, 1.1785]
    for i, z in enumerate(z_links):
        np.testing.assert_allclose(
            arm_tool.frame_origin(q0, f"lwr_link_{i}", arm_tool.arm), [0, 0, z], atol=1e-9
        )


# 3 -------------------------------------------------------------------------------------
def test_joint_axes(arm_tool):
    plant, arm = arm_tool.plant, arm_tool.arm
    for name, axis in AXES.items():
        np.testing.assert_allclose(plant.GetJointByName(name, arm).revolute_axis(), axis, atol=1e-12)

    # +0.1 rad about -y tilts the upright arm toward -x.
    q = np.zeros(7)
    q[1] = 0.1
    lever = FLANGE_Z - 0.3105  # joint 2 axis -> flange
    flange = arm_tool.frame_origin(q, "lwr_flange", arm)
    np.testing.assert_allclose(
        flange, [-lever * np.sin(0.1), 0, 0.3105 + lever * np.cos(0.1)], atol=1e-9
    )
    assert flange[0] < 0

    # +0.1 rad about +y at joint 4 tilts the forearm toward +x.
    q = np.zeros(7)
    q[3] = 0.1
    lever = FLANGE_Z - 0.7105
    np.testing.assert_allclose(
        arm_tool.frame_origin(q, "lwr_flange", arm),
        [lever * np.sin(0.1), 0, 0.7105 + lever * np.cos(0.1)],
        atol=1e-9,
    )

    # Roll joints spin the tool about its own axis; the TCP stays on it.
    q = np.array([0.3, 0.0, -0.4, 0.0, 0.5, 0.0, 0.7])
    np.testing.assert_allclose(
        arm_tool.frame_origin(q, "tcp", arm_tool.tool), [0, 0, FLANGE_Z + TCP_OFFSET], atol=1e-9
    )


# 4 -------------------------------------------------------------------------------------
def test_spatial_inertias_valid(arm_tool):
    plant = arm_tool.plant
    names = [(f"lwr_link_{i}", arm_tool.arm) for i in range(8)] + [("tool_body", arm_tool.tool)]
    for name, model in names:
        body = plant.GetBodyByName(name, model)
        M = body.default_spatial_inertia()
        assert M.IsPhysicallyValid(), name
        assert body.CalcSpatialInertiaInBodyFrame(arm_tool.context).IsPhysicallyValid(), name
    tool = plant.GetBodyByName("tool_body", arm_tool.tool)
    assert tool.default_mass() == pytest.approx(0.45, rel=1e-12)
    # CoM on the tool axis between the mount face and the pad centre.
    com = tool.default_com()
    assert com[0] == 0 and com[1] == 0 and 0.04 < com[2] < 0.08


# 5 -------------------------------------------------------------------------------------
def test_pad_is_compliant(arm_tool):
    plant, scene_graph = arm_tool.plant, arm_tool.scene_graph
    pad = _geometry_by_name(plant, scene_graph, plant.GetBodyByName("tool_body"), "pad")
    assert _hydroelastic_kind(scene_graph, pad) == "compliant"
    props = scene_graph.model_inspector().GetProximityProperties(pad)
    assert props.GetProperty("hydroelastic", "hydroelastic_modulus") == pytest.approx(3.0e6)
    assert props.GetProperty("material", "hunt_crossley_dissipation") == pytest.approx(30.0)
    friction = props.GetProperty("material", "coulomb_friction")
    assert friction.static_friction() == pytest.approx(0.3)
    assert friction.dynamic_friction() == pytest.approx(0.3)
    # The mesh resolution is the convergence study's choice.
    assert props.GetProperty("hydroelastic", "resolution_hint") == \
        MESH_STUDY["pad_resolution_hint"]
    # The holder has no collision geometry; the pad is the tool's only proximity shape.
    assert len(plant.GetCollisionGeometriesForBody(plant.GetBodyByName("tool_body"))) == 1
    # The arm's collision shapes are filtered among themselves (and the base has none).
    inspector = scene_graph.model_inspector()
    arm_ids = [
        g
        for i in range(8)
        for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(f"lwr_link_{i}"))
    ]
    assert len(arm_ids) == 8
    for a in arm_ids:
        for b in arm_ids:
            if a != b:
                assert inspector.CollisionFiltered(a, b)


def _work_piece(url, link):
    builder, plant, scene_graph, parser = new_plant()
    (model,) = parser.AddModels(url=url)
    body = plant.GetBodyByName(link, model)
    plant.WeldFrames(plant.world_frame(), body.body_frame(), RigidTransform())
    plant.Finalize()
    diagram = builder.Build()
    return diagram, plant, scene_graph, body


def _check_rigid_surface(plant, scene_graph, body):
    surface = _geometry_by_name(plant, scene_graph, body, "surface")
    assert _hydroelastic_kind(scene_graph, surface) == "rigid"
    props = scene_graph.model_inspector().GetProximityProperties(surface)
    friction = props.GetProperty("material", "coulomb_friction")
    assert friction.static_friction() == pytest.approx(0.3)
    assert friction.dynamic_friction() == pytest.approx(0.3)
    return surface


def test_table_surface():
    diagram, plant, scene_graph, body = _work_piece(TABLE_URL, "table_top")
    surface = _check_rigid_surface(plant, scene_graph, body)
    inspector = scene_graph.model_inspector()
    assert isinstance(inspector.GetShape(surface), HalfSpace)
    # The half-space's boundary is the top face through the frame origin, normal +z.
    X_BG = inspector.GetPoseInFrame(surface)
    np.testing.assert_allclose(X_BG.translation(), [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(X_BG.rotation().matrix()[:, 2], [0, 0, 1], atol=1e-12)
    assert body.default_spatial_inertia().IsPhysicallyValid()


def test_cylinder_surface():
    diagram, plant, scene_graph, body = _work_piece(CYLINDER_URL, "cylinder")
    surface = _check_rigid_surface(plant, scene_graph, body)
    inspector = scene_graph.model_inspector()
    shape = inspector.GetShape(surface)
    assert shape.radius() == pytest.approx(0.10)
    assert shape.length() == pytest.approx(0.6)
    props = inspector.GetProximityProperties(surface)
    assert props.GetProperty("hydroelastic", "resolution_hint") == \
        MESH_STUDY["cylinder_resolution_hint"]
    # Axis (geometry z) along world +x with an identity weld; centre at the frame origin.
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    X_WG = query.GetPoseInWorld(surface)
    np.testing.assert_allclose(X_WG.rotation().matrix()[:, 2], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(X_WG.translation(), [0, 0, 0], atol=1e-12)
    assert body.default_spatial_inertia().IsPhysicallyValid()


def test_all_models_load_without_warnings(caplog):
    """Strict parsing turns any parser warning into an error; also no logged warnings."""
    with caplog.at_level(logging.WARNING):
        builder, plant, scene_graph, parser = new_plant()
        for url in (ARM_URL, TOOL_URL, TABLE_URL, CYLINDER_URL):
            parser.AddModels(url=url)
        plant.Finalize()
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    names = {plant.GetModelInstanceName(ModelInstanceIndex(i)) for i in range(plant.num_model_instances())}
    assert {"kuka_lwr4plus", "polishing_tool", "table", "cylinder"} <= names


def test_pad_force_follows_the_sphere_law():
    """Pressed into the table, the pad follows F = pi E (d'^2 - 2 d'^3 / (3 R)) with
    d' = d - delta: the tetrahedral mesh (resolution hint 7.5 mm, Drake's same refinement
    as 5 mm) is inscribed in the sphere, so its surface sits a constant delta inside, of the
    order of the facet sag R (1 - cos(h / (2 R))) = 125 um for h = 5 mm."""
    insets = pad_insets()
    assert 0.0 < min(insets) and max(insets) < 0.25e-3
    assert max(insets) - min(insets) < 0.03e-3, insets


@pytest.mark.parametrize("url, mass, tcp_z, com_z", [
    ("package://hfic_drake/polishing_tool.sdf", 0.45, 0.105, 0.0444444),
    ("package://hfic_drake/polishing_tool_long_heavy.sdf", 1.5, 0.205, 0.093)])
def test_tools_mass_centre_and_tcp_match_their_specification(url, mass, tcp_z, com_z):
    """The sensitivity study's long heavy tool and the default tool: total mass, centre of
    mass on the axis, TCP at the pad tip (pad centre + radius), a physical inertia."""
    builder, plant, scene_graph, parser = new_plant()
    (tool,) = parser.AddModels(url=url)
    plant.Finalize()
    body = plant.GetBodyByName("tool_body", tool)
    inertia = body.default_spatial_inertia()
    assert body.default_mass() == pytest.approx(mass)
    np.testing.assert_allclose(inertia.get_com(), [0.0, 0.0, com_z], atol=1e-6)
    assert inertia.CalcRotationalInertia().CouldBePhysicallyValid()
    tcp = plant.GetFrameByName("tcp", tool).GetFixedPoseInBodyFrame().translation()
    (pad,) = plant.GetCollisionGeometriesForBody(body)
    inspector = scene_graph.model_inspector()
    pad_z = inspector.GetPoseInFrame(pad).translation()[2]
    np.testing.assert_allclose(tcp, [0.0, 0.0, tcp_z], atol=1e-12)
    assert pad_z + inspector.GetShape(pad).radius() == pytest.approx(tcp_z)


def test_small_cylinder_is_the_cylinder_at_half_the_radius():
    radii = {}
    for url in (CYLINDER_URL, "package://hfic_drake/cylinder_small.sdf"):
        builder, plant, scene_graph, parser = new_plant()
        (model,) = parser.AddModels(url=url)
        plant.Finalize()
        (body,) = [plant.get_body(b) for b in plant.GetBodyIndices(model)]
        (surface,) = plant.GetCollisionGeometriesForBody(body)
        shape = scene_graph.model_inspector().GetShape(surface)
        radii[url] = (shape.radius(), shape.length())
    assert radii["package://hfic_drake/cylinder_small.sdf"] == (0.05, 0.6)
    assert radii[CYLINDER_URL] == (0.10, 0.6)
