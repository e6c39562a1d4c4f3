"""Checks of a scenario against its model files, before any diagram is built.

`validate_scenario` checks what a scenario says on its own (ranges, lengths, choices); this
module checks what needs the models: the URLs resolve and parse, the arm has its 7 joints,
q0 is within the joint limits, the surface tag matches the surface model's geometry, the
surface's pose suits the arm (a plane faces up: `SurfaceGeometry.pose_problem`), the path
stays where its geometry allows (inside the table's top, between the cylinder's ends, on the
sphere's upper half: `SurfaceGeometry.path_exits`), and the null-space joint keeps J_bar (9)
regular at q0. Every failure is a UserError naming the source, the field and what is
allowed.

The parsed models are cached per URL: a compare or a fuzz test checks many variants.
"""

import functools
import typing
from pathlib import Path

import numpy as np
import pydrake.geometry as drake_geometry
from pydrake.geometry import Box, Role, SceneGraph
from pydrake.multibody.parsing import PackageMap
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from ..model.arm import ArmDynamics, joint_limits, make_arm_model
from ..model.paths import make_path
from ..model.surfaces import surface_from_shape
from ..model.task_space import compute_task_space
from ..scenario import schema as sc
from ..scenario.loader import apply_scenario_text, read_scenario, scenario_source
from ..scenario.resources import register_package
from ..scenario.schema import Scenario
from .scene import add_surface_model, drake_plant_config

# The Drake shapes each surface tag's geometry (scene.SURFACE_GEOMETRY of the model file)
# may have, as the schema names them.
_SHAPES = {kind: tuple(getattr(drake_geometry, name) for name in kind.SHAPES)
           for kind in typing.get_args(sc.Surface)}
_PATH_SAMPLES = 2000  # points of the path checked against the surface's extent


def _resolve(field: str, url: str, source: str) -> None:
    package_map = PackageMap()
    register_package(package_map)
    try:
        path = Path(package_map.ResolveUrl(url))
    except Exception as e:  # Drake raises RuntimeError with its own wording
        raise sc.UserError(f"{source}: '{field}' = {url!r} does not resolve: {e}") \
            from None
    if not path.is_file():
        raise sc.UserError(f"{source}: '{field}' = {url!r}: no such file {path}")


@functools.lru_cache(maxsize=8)
def _arm(kind: type, model: str, base_frame: str, flange_frame: str, tool_mount_deg: float,
         tool_model: str) -> tuple[ArmDynamics, dict]:
    """(Keyed by the arm entry's model and frames: an entry itself is not hashable.)"""
    arm = kind(model=model, base_frame=base_frame, flange_frame=flange_frame,
               tool_mount_deg=tool_mount_deg)
    plant, _ = make_arm_model(arm, tool_model, 0.0)
    return ArmDynamics(plant), joint_limits(plant)


@functools.lru_cache(maxsize=8)
def _surface_geometry(model: str):
    """(shape, X_BG, top) of the model's `surface` collision geometry in its body frame;
    `top` is the (width, depth) of a plane's extent: its box, or for a half-space the box
    of the body's visual (a half-space has none of its own; None if there is no one box)."""
    plant, scene_graph = MultibodyPlant(0.0), SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance, geometry = add_surface_model(plant, scene_graph, sc.Plane(model=model))
    inspector = scene_graph.model_inspector()
    shape = inspector.GetShape(geometry)
    boxes = [shape] if isinstance(shape, Box) else [
        inspector.GetShape(g) for g in inspector.GetGeometries(
            inspector.GetFrameId(geometry), Role.kIllustration)
        if isinstance(inspector.GetShape(g), Box)]
    top = (boxes[0].width(), boxes[0].depth()) if len(boxes) == 1 else None
    return shape, inspector.GetPoseInFrame(geometry), top


def _models(s: sc.Scenario, source: str):
    robot, arm = s.robot, s.robot.arm
    for field, url in (("robot.arm.model", arm.model),
                       ("robot.tool_model", robot.tool_model),
                       ("surface.model", s.surface.model)):
        _resolve(field, url, source)
    try:
        dynamics, limits = _arm(type(arm), arm.model, arm.base_frame, arm.flange_frame,
                                arm.tool_mount_deg, robot.tool_model)
    except (RuntimeError, ValueError) as e:
        raise sc.UserError(f"{source}: 'robot.arm' / 'robot.tool_model' "
                               f"({arm.model}, {robot.tool_model}) do not make the "
                               f"arm with its tool: {e}") from None
    try:
        shape, X_BG, top = _surface_geometry(s.surface.model)
    except (RuntimeError, ValueError) as e:
        raise sc.UserError(f"{source}: 'surface.model' = {s.surface.model!r} is not a "
                               f"surface model (one link with a collision geometry named "
                               f"'surface'): {e}") from None
    return dynamics, limits, shape, X_BG, top


def _check_plant_config(s: sc.Scenario, source: str) -> None:
    try:
        AddMultibodyPlant(drake_plant_config(s), DiagramBuilder())
    except RuntimeError as e:
        raise sc.UserError(f"{source}: 'plant_config': {e}") from None


def _check_q0(s: sc.Scenario, limits: dict, source: str) -> np.ndarray:
    arm = s.robot.arm
    q0 = np.deg2rad(arm.q0_deg)
    lower, upper = np.rad2deg(limits["position_lower"]), np.rad2deg(limits["position_upper"])
    for i, q in enumerate(arm.q0_deg):
        if not lower[i] <= q <= upper[i]:
            raise sc.UserError(
                f"{source}: 'robot.arm.q0_deg[{i}]' = {q} deg is beyond joint {i + 1}'s "
                f"limits; allowed [{lower[i]:.1f}, {upper[i]:.1f}] deg (from {arm.model})")
    return q0


def _surface(s: sc.Scenario, shape, X_BG, top, source: str):
    spec = s.surface
    tag = type(spec).__name__
    if not isinstance(shape, _SHAPES[type(spec)]):
        fits = [t.__name__ for t, kind in _SHAPES.items() if isinstance(shape, kind)]
        shapes = [name for kind in _SHAPES for name in kind.SHAPES]
        raise sc.UserError(
            f"{source}: 'surface' is !{tag} but the 'surface' geometry of {spec.model} is a "
            f"{type(shape).__name__}; " + (f"write !{fits[0]}" if fits else
                                            "use a model with a " + ", ".join(shapes)))
    X_WB = spec.X_WS.GetDeterministicValue()  # (as the builder poses it)
    surface = surface_from_shape(shape, X_WB @ X_BG, X_WB.rotation().matrix(), top)
    problem = surface.pose_problem()
    if problem:
        raise sc.UserError(f"{source}: 'surface.X_WS' {problem}")
    return surface


def _check_path(s: sc.Scenario, surface, source: str) -> None:
    """Every point of the path (the approach ends at its start) lies where the surface's
    geometry allows a path."""
    try:
        path = make_path(s.path, surface, s.speed_scale)
    except ValueError as e:
        raise sc.UserError(f"{source}: {e}") from None
    times = np.linspace(0.0, path.duration, _PATH_SAMPLES if path.duration > 0 else 1)
    uv = np.array([path.uv(t) for t in times])
    i = surface.path_exits(uv)
    if i is not None:
        raise sc.UserError(
            f"{source}: 'path' leaves the surface: at t = {times[i]:.3f} s into the path it "
            f"is at (u, v) = ({uv[i, 0]:.4f}, {uv[i, 1]:.4f}); allowed {surface.extent()}")


def _check_nullspace(s: sc.Scenario, dynamics: ArmDynamics, surface, q0: np.ndarray,
                     source: str) -> None:
    """J_bar (9) at q0, with the task frame of the surface, against max_jbar_condition."""
    terms = dynamics.evaluate(q0, np.zeros(len(q0)))
    joint = s.robot.arm.nullspace_joint
    # J_y = W J with W orthogonal (task_space.task_frame_map): cond(J_y) = cond(J).
    condition = np.linalg.cond(terms.J)
    if condition > s.max_jbar_condition:  # (also a bad seed of the inverse kinematics)
        raise sc.UserError(
            f"{source}: 'robot.arm.q0_deg' = {s.robot.arm.q0_deg} is a kinematic singularity "
            f"(cond(J) = {condition:.3g} > max_jbar_condition = "
            f"{s.max_jbar_condition:.3g}), e.g. a stretched arm; bend the elbow (joint 4)")
    try:
        ts = compute_task_space(terms, surface, joint - 1, s.max_jbar_condition)
    except ValueError:  # the TCP on a cylinder's axis: no task frame to judge by
        return
    if ts.condition <= s.max_jbar_condition:
        return
    raise sc.UserError(
        f"{source}: 'robot.arm.nullspace_joint' = {joint} does not move in the arm's "
        f"self-motion at q0: cond(J_bar) = {ts.condition:.3g} > max_jbar_condition = "
        f"{s.max_jbar_condition:.3g}; choose a joint that does (the entry's default "
        f"{type(s.robot.arm)().nullspace_joint})")


def check_models(s: sc.Scenario, source: str = "scenario") -> None:
    """Checks `s` (already range-checked by validate_scenario) against its model files."""
    dynamics, limits, shape, X_BG, top = _models(s, source)
    _check_plant_config(s, source)
    q0 = _check_q0(s, limits, source)
    surface = _surface(s, shape, X_BG, top, source)
    _check_path(s, surface, source)
    _check_nullspace(s, dynamics, surface, q0, source)


def load_scenario(path: str | Path | None = None, scenario_text: str = "") -> Scenario:
    """`loader.read_scenario`, then every check against the model files (`check_models`), for
    every variant too (each fails now, not after other variants ran): the scenario a run can
    build."""
    scenario = read_scenario(path, scenario_text)
    source = scenario_source(path, scenario_text)
    check_models(scenario, source)
    for name, text in scenario.variants.items():
        variant_source = f"{source}: variants.{name}"
        check_models(apply_scenario_text(scenario, text, variant_source), variant_source)
    return scenario
