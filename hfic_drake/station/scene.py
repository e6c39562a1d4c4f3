"""The scene: the plant (discrete at the torque-loop period, compliant contact) with the arm,
the tool and the welded surface, and what is read off its models (the surface's constraint
geometry, the tool's pad). The builder and the preflight checks both stand on it."""

import dataclasses as dc
import logging

import numpy as np
from pydrake.geometry import (CollisionFilterDeclaration, GeometrySet, ProximityProperties,
                              RoleAssign, Sphere)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from ..model.arm import ArmHandles, TCP_FRAME, TOOL_BODY, add_arm
from ..model.model_error import believed_surface
from ..model.surfaces import SurfaceGeometry, surface_from_shape
from ..scenario import schema as sc
from ..scenario.resources import make_parser
from ..systems.friction import add_joint_friction


def _without_half_space_notice(record: logging.LogRecord) -> bool:
    # SceneGraph's deformable-contact engine says so of every rigid half space (the table's
    # surface) each time a context is made; no scenario has deformable bodies, so the notice
    # only puts noise at the top of every run, test and sweep worker's log.
    return "half spaces are not currently supported for deformable contact" not in \
        record.getMessage()


logging.getLogger("drake").addFilter(_without_half_space_notice)

SURFACE_GEOMETRY = "surface"  # name of the contact geometry in the surface model files


@dc.dataclass(frozen=True)
class PadGeometry:
    """The tool's spherical contact pad: its centre in the TCP frame and its radius."""

    center_T: np.ndarray  # (3,) [m]
    radius: float  # [m]


def _pad_geometry_id(plant, scene_graph, tool):
    """The one sphere among the tool body's collision geometries: the pad."""
    inspector = scene_graph.model_inspector()
    spheres = [g for g in plant.GetCollisionGeometriesForBody(tool)
               if isinstance(inspector.GetShape(g), Sphere)]
    if len(spheres) != 1:
        raise sc.UserError(f"robot.tool_model: needs exactly one sphere collision "
                               f"geometry (the pad), got {len(spheres)}")
    return spheres[0]


def _pad_geometry(plant, scene_graph, tool, X_BT) -> PadGeometry:
    inspector = scene_graph.model_inspector()
    pad = _pad_geometry_id(plant, scene_graph, tool)
    return PadGeometry(center_T=X_BT.inverse().multiply(
        inspector.GetPoseInFrame(pad).translation()), radius=inspector.GetShape(pad).radius())


def _apply_pad_properties(plant, scene_graph, tool, robot: sc.Robot) -> None:
    """The pad's contact properties that the scenario sets replace the tool model's."""
    overrides = [(("hydroelastic", "hydroelastic_modulus"), robot.pad_hydroelastic_modulus),
                 (("material", "hunt_crossley_dissipation"), robot.pad_dissipation)]
    if all(value is None for _, value in overrides):
        return
    pad = _pad_geometry_id(plant, scene_graph, tool)
    properties = ProximityProperties(scene_graph.model_inspector().GetProximityProperties(pad))
    for (group, name), value in overrides:
        if value is not None:
            properties.UpdateProperty(group, name, value)
    scene_graph.AssignRole(plant.get_source_id(), pad, properties, RoleAssign.kReplace)


def add_surface_model(plant, scene_graph, spec) -> tuple[object, object]:
    """Welds the surface model at its pose; returns (model instance, contact geometry id)."""
    (instance,) = make_parser(plant, scene_graph).AddModels(url=spec.model)
    bodies = plant.GetBodyIndices(instance)
    if len(bodies) != 1:
        raise ValueError(f"surface.model {spec.model}: expected one link, got {len(bodies)}")
    body = plant.get_body(bodies[0])
    plant.WeldFrames(plant.world_frame(), body.body_frame(), spec.X_WS.GetDeterministicValue())
    inspector = scene_graph.model_inspector()
    ids = [g for g in plant.GetCollisionGeometriesForBody(body)
           if inspector.GetName(g).split("::")[-1] == SURFACE_GEOMETRY]
    if len(ids) != 1:
        raise ValueError(f"surface.model {spec.model}: needs one collision geometry named "
                         f"'{SURFACE_GEOMETRY}'")
    return instance, ids[0]


def _filter_arm_collisions(plant, scene_graph, handles, surface_instance) -> None:
    """Only the tool's pad touches the surface: the arm's own collision shapes (kept for
    clearance queries) are filtered against the surface and the tool."""

    def geometries(instance):
        return [g for b in plant.GetBodyIndices(instance)
                for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))]

    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(
            GeometrySet(geometries(handles.arm)),
            GeometrySet(geometries(surface_instance) + geometries(handles.tool))))


@dc.dataclass
class Scene:
    plant: MultibodyPlant
    scene_graph: object
    arm: ArmHandles
    surface: SurfaceGeometry  # the constraint geometry of the surface model (the real one)
    believed: SurfaceGeometry  # the one the controllers believe in (controller_model)
    tool: object  # the tool's body
    X_BT: RigidTransform  # the TCP in the tool's body frame
    pad: PadGeometry  # the tool's contact sphere
    joint_friction: bool  # whether the arm's joints carry Coulomb actuators (friction.py)


def drake_plant_config(scenario: sc.Scenario) -> MultibodyPlantConfig:
    """Drake's plant settings of `scenario`, stepped at the torque-loop period."""
    return MultibodyPlantConfig(time_step=1.0 / scenario.torque_loop_rate,
                                **dc.asdict(scenario.plant_config))


def add_scene(builder: DiagramBuilder, scenario: sc.Scenario) -> Scene:
    """The plant (discrete at the torque-loop period) with the arm, the tool and the welded
    surface, collision-filtered and finalized."""
    plant, scene_graph = AddMultibodyPlant(drake_plant_config(scenario), builder)
    robot = scenario.robot
    # With flexible joints the motors live in the torque loop: the links carry no rotor
    # inertia. With ideal torques the rigid joints carry the shaped motor inertia.
    flexible = isinstance(sc.torque_loop_of(scenario), sc.FlexibleJoint)
    handles = add_arm(plant, robot.arm, robot.tool_model,
                      0.0 if flexible else robot.motor_inertia_scale, scene_graph)
    surface_instance, surface_geometry = add_surface_model(plant, scene_graph, scenario.surface)
    _filter_arm_collisions(plant, scene_graph, handles, surface_instance)
    tool = plant.GetBodyByName(TOOL_BODY, handles.tool)
    _apply_pad_properties(plant, scene_graph, tool, robot)
    friction = add_joint_friction(plant, handles.arm, robot.joint_friction)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    X_WB = scenario.surface.X_WS.GetDeterministicValue()  # the surface body's frame
    X_WG = X_WB @ inspector.GetPoseInFrame(surface_geometry)
    X_BT = plant.GetFrameByName(TCP_FRAME, handles.tool).GetFixedPoseInBodyFrame()
    shape = inspector.GetShape(surface_geometry)
    surface = surface_from_shape(shape, X_WG, X_WB.rotation().matrix())
    return Scene(plant=plant, scene_graph=scene_graph, arm=handles, surface=surface,
                 believed=believed_surface(surface, shape, X_WG, X_WB,
                                           scenario.controller_model),
                 tool=tool, X_BT=X_BT, pad=_pad_geometry(plant, scene_graph, tool, X_BT),
                 joint_friction=friction)


