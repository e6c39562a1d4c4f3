"""The controllers' wrong model of the arm and of the surface (scenario `controller_model`).

The simulated plant keeps the model file's inertias; the controllers and the observer
evaluate their model in a context whose link and tool inertias are those of
`model_inertias` (`arm.ArmDynamics.create_context` sets them), so the error reaches the
controllers only. Likewise the plant holds the real surface and the controllers' constraint
Phi(q) and planned path use `believed_surface`. Built once, before the run: no per-tick cost.
"""

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RotationalInertia, SpatialInertia

from ..scenario.schema import ControllerModel
from .arm import ArmHandles, TOOL_BODY
from .surfaces import SurfaceGeometry, surface_from_shape


def _scaled(M: SpatialInertia, mass_scale: float, inertia_scale: float,
            com_offset=np.zeros(3)) -> SpatialInertia:
    """`M` (about the body origin) with its mass and its rotational inertia about the centre
    of mass scaled, and its centre of mass moved by `com_offset` (body frame)."""
    com = M.get_com()
    I = M.Shift(com).CalcRotationalInertia().CopyToFullMatrix3() * inertia_scale
    return SpatialInertia.MakeFromCentralInertia(
        M.get_mass() * mass_scale, com + np.asarray(com_offset, dtype=float),
        RotationalInertia(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))


def link_error_factors(model: ControllerModel, num_links: int) -> np.ndarray:
    """(num_links, 2): each link's drawn (mass, inertia) factor, 1 + std z with z standard
    normal clipped to +-3, from `link_error_seed` (the same draws for the same seed)."""
    z = np.random.default_rng(model.link_error_seed).standard_normal((num_links, 2))
    return 1.0 + model.link_error_std * np.clip(z, -3.0, 3.0)


def model_inertias(plant: MultibodyPlant, handles: ArmHandles,
                   model: ControllerModel) -> dict[str, SpatialInertia]:
    """Body name -> the spatial inertia the controllers' model gives it, for every body whose
    model differs from the true one (the arm's links and the tool); empty when exact."""
    inertias = {}
    if model.link_mass_scale != 1.0 or model.link_inertia_scale != 1.0 or \
            model.link_error_std > 0.0:
        bodies = [plant.get_body(i) for i in plant.GetBodyIndices(handles.arm)]
        for body, (mass, inertia) in zip(bodies, link_error_factors(model, len(bodies))):
            inertias[body.name()] = _scaled(body.default_spatial_inertia(),
                                            model.link_mass_scale * mass,
                                            model.link_inertia_scale * inertia)
    tool = plant.GetBodyByName(TOOL_BODY, handles.tool)
    M = tool.default_spatial_inertia()
    if any(model.tool_com_offset):
        inertias[TOOL_BODY] = _scaled(M, model.tool_mass_scale, model.tool_mass_scale,
                                      model.tool_com_offset)
    elif model.tool_mass_scale != 1.0:  # (mass and unit inertia: rotational inertia scaled)
        inertias[TOOL_BODY] = SpatialInertia(M.get_mass() * model.tool_mass_scale,
                                             M.get_com(), M.get_unit_inertia())
    return inertias


def believed_surface(surface: SurfaceGeometry, shape, X_WG: RigidTransform, X_WB: RigidTransform,
                     model: ControllerModel) -> SurfaceGeometry:
    """The surface the controllers believe in: `surface` (the shape `shape` at X_WG, on a body
    at X_WB) rotated by `surface_tilt_deg` about its first tangent t1 through its point
    p0 = point(0, 0), then moved `surface_offset` along its (tilted) outward normal n (the
    real surface lies `surface_offset` beyond it at p0, in the direction -n the tool pushes). `surface`
    itself when both are zero."""
    if model.surface_offset == 0.0 and model.surface_tilt_deg == 0.0:
        return surface
    p0 = surface.point(0.0, 0.0)
    R = surface.frame(p0)
    tilt = RotationMatrix(AngleAxis(np.deg2rad(model.surface_tilt_deg), R[:, 0]))
    # X = translation(p0 + offset n') * tilt * translation(-p0), applied to both poses, n'
    # the tilted normal: the believed surface passes `surface_offset` above p0.
    X = RigidTransform(p0 + model.surface_offset * (tilt @ R[:, 2])) @ \
        RigidTransform(tilt) @ RigidTransform(-p0)
    return surface_from_shape(shape, X @ X_WG, (X @ X_WB).rotation().matrix())
