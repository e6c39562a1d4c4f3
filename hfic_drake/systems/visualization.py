"""Meshcat helpers: the desired TCP path, an arrow of the desired force, recording to HTML.

Drake's own Meshcat is the viewer. The builder adds `MeshcatVisualizer` and
`ContactVisualizer` when a Meshcat is passed, and `add_desired_visuals` draws what the
controller is asked to do: the desired TCP path as a line and F^des as an arrow at the
desired TCP along the tool axis.

A playback page opens framed: `frame_camera` points the camera at the arm (the extent of its
links' shapes), the tool, the surface and the desired path (`scene_points`), and
`record_to_html` titles the page and labels what it draws (`legend`): F^des in red, the
contact force of Drake's ContactVisualizer in green (both 1 cm per newton:
`contact_visualizer_params`), its moment in blue, the desired path as a blue line.

A run is recorded by starting the recording before the simulation (`recording_hook` is a
`before_run` for `simulation.run_station`); every `SetTransform` / `SetProperty` that passes
its `time_in_recording` (MeshcatVisualizer and `DesiredForceArrow` do) is then stored in the
animation, and `record_to_html` publishes it and writes a standalone page (`StaticHtml`).
Objects themselves (`SetObject`, `SetLine`) are not animated: they are sent at once and
appear in the page as they are at export time, so the arrow is one fixed mesh whose pose,
length (the `scale` property) and visibility are animated.
"""

import html
import re
from pathlib import Path

import numpy as np
from pydrake.geometry import (Box, Capsule, Cylinder, Ellipsoid, Meshcat, MeshcatCone,
                              MeshcatParams, MeshcatVisualizerParams, Rgba, Role, Sphere)
from pydrake.multibody.meshcat import ContactVisualizerParams
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem

from ..model.motion import DesiredMotion

# Meshcat paths: relative paths live under "/drake", next to "/drake/visualizer" (which
# MeshcatVisualizer deletes and redraws at each initialization) but not inside it.
DESIRED_PATH = "desired/path"
DESIRED_FORCE = "desired/force"

PATH_COLOR = Rgba(0.10, 0.45, 0.95, 1.0)
FORCE_COLOR = Rgba(0.90, 0.10, 0.10, 0.9)
CONTACT_COLOR = Rgba(0.00, 0.70, 0.30, 1.0)  # the contact force: not F^des's red
# The rate of MeshcatVisualizer's default parameters (64 Hz): the arrow is drawn in step
# with the robot, and a recording at that frame rate captures every draw.
VISUALIZATION_PERIOD = MeshcatVisualizerParams().publish_period
FORCE_SCALE = 0.01  # [m/N] arrow length per newton of F^des
HIDDEN_BELOW = 0.05  # [N] a smaller F^des hides the arrow
# [m] along the desired TCP frame's x: the arrow is drawn beside the tool (the holder's
# radius is 0.03 m), since along the tool axis itself the tool would hide it.
ARROW_OFFSET = 0.06


def contact_visualizer_params() -> ContactVisualizerParams:
    """Drake's ContactVisualizer drawing the contact force at F^des's scale (Drake's default,
    10 N per metre, drew 10 N a metre long, out of the view) in its own colour; its moment
    arrows keep Drake's blue and 3 N m per metre."""
    return ContactVisualizerParams(newtons_per_meter=1.0 / FORCE_SCALE, color=CONTACT_COLOR,
                                   hydro_force_color=CONTACT_COLOR)


def start_meshcat(port: int | None = None, host: str = "localhost") -> Meshcat:
    """A Meshcat server on `host` (default: this machine only) and `port` (None: the first
    free port from 7000; 0: any free port); prints its URL.

    Use `pydrake.geometry.StartMeshcat()` instead on hosted notebooks (Deepnote, Colab),
    where it also sets up the proxy."""
    meshcat = Meshcat(MeshcatParams(host=host, port=port))
    print(f"Meshcat is at {meshcat.web_url()}", flush=True)
    return meshcat


def _path_points(trajectory, n: int, lift: float) -> np.ndarray:
    """(3, n) desired TCP positions from t = 0 to the end, `lift` back along the tool axis."""
    points = []
    for t in np.linspace(0.0, trajectory.end_time, n):
        p, R = trajectory.pose(t)
        points.append(p - lift * R[:, 2])
    return np.array(points).T


def add_desired_path(meshcat: Meshcat, trajectory, n: int = 400, lift: float | None = None,
                     path: str = DESIRED_PATH, rgba: Rgba = PATH_COLOR,
                     line_width: float = 3.0) -> np.ndarray:
    """Draws the desired TCP path of a `trajectories.DesiredTrajectory` as a line of `n`
    samples of `trajectory.pose(t)`, 0 <= t <= end_time; returns the (3, n) vertices.

    The set-point of a pressing scenario lies `trajectory.depth` below the surface, so the
    line is drawn `lift` (default: depth + 2 mm) back along the tool axis to stay visible."""
    if n < 2:
        raise ValueError(f"add_desired_path: n must be at least 2, got {n}")
    lift = trajectory.depth + 0.002 if lift is None else lift
    vertices = _path_points(trajectory, n, lift)
    meshcat.SetLine(path, vertices, line_width, rgba)
    return vertices


class DesiredForceArrow(LeafSystem):
    """Draws F^des as an arrow at the desired TCP, pointing along the tool axis (into the
    surface) with its tip `offset` beside the TCP along the desired frame's x (so that the
    tool does not hide it); the shaft is `scale` metres per newton long.

    .. pydrake_system::

        name: DesiredForceArrow
        input_ports:
        - desired_motion
        - desired_force

    - `desired_motion` (24): `control_laws.DesiredMotion.to_vector()`.
    - `desired_force` (1): F^des [N].

    It publishes every `publish_period` s (and on forced publishes); each
    draw passes the time to Meshcat, so an active recording stores it.
    """

    def __init__(self, meshcat: Meshcat, path: str = DESIRED_FORCE, scale: float = FORCE_SCALE,
                 radius: float = 0.004, head_length: float = 0.02, rgba: Rgba = FORCE_COLOR,
                 publish_period: float = VISUALIZATION_PERIOD, offset: float = ARROW_OFFSET):
        super().__init__()
        if not (scale > 0 and radius > 0 and head_length > 0 and publish_period > 0):
            raise ValueError("DesiredForceArrow: scale, radius, head_length and "
                             "publish_period must be positive")
        self._meshcat = meshcat
        self._path = path
        self._scale = scale
        self._radius = radius
        self._head = head_length
        self._rgba = rgba
        self._offset = offset
        self._motion = self.DeclareVectorInputPort("desired_motion",
                                                   BasicVector(DesiredMotion.SIZE))
        self._force = self.DeclareVectorInputPort("desired_force", BasicVector(1))
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)
        self.DeclareForcedPublishEvent(self._draw)

    @property
    def path(self) -> str:
        return self._path

    def _initialize(self, context):
        """(Re)creates the arrow's meshes: a unit-length shaft scaled along z, and a head."""
        m, path = self._meshcat, self._path
        m.Delete(path)
        # The shaft node spans z in [-(head + length), -head]: a unit cylinder centred at
        # the node, which the draw moves to -(head + length / 2) and scales by length.
        m.SetObject(f"{path}/shaft", Cylinder(self._radius, 1.0), self._rgba)
        # MeshcatCone has its apex at the origin and opens along +z: turned about x, its
        # apex is the arrow's tip at the TCP and its base at z = -head.
        m.SetObject(f"{path}/head", MeshcatCone(self._head, 2.0 * self._radius,
                                                2.0 * self._radius), self._rgba)
        m.SetTransform(f"{path}/head", RigidTransform(RollPitchYaw(np.pi, 0.0, 0.0),
                                                      [self._offset, 0.0, 0.0]))
        m.SetProperty(path, "visible", False)
        self._draw(context)

    def _draw(self, context):
        t = context.get_time()
        motion = DesiredMotion.from_vector(self._motion.Eval(context))
        force = float(self._force.Eval(context)[0])
        m, path = self._meshcat, self._path
        visible = force > HIDDEN_BELOW
        length = max(self._scale * force, 1e-6)
        u, _, vt = np.linalg.svd(motion.R)  # orthonormal to rounding, as RotationMatrix needs
        X_WA = RigidTransform(RotationMatrix(u @ vt), motion.p)
        m.SetTransform(path, X_WA, t)
        m.SetTransform(f"{path}/shaft",
                       RigidTransform([self._offset, 0.0, -(self._head + 0.5 * length)]), t)
        m.SetProperty(f"{path}/shaft", "scale", [1.0, 1.0, length], t)
        m.SetProperty(path, "visible", visible, t)


def add_desired_visuals(builder, meshcat: Meshcat, trajectory, desired_motion,
                        desired_force, force_scale: float = FORCE_SCALE,
                        publish_period: float = VISUALIZATION_PERIOD) -> DesiredForceArrow:
    """Draws the desired path of `trajectory` now, and adds a `DesiredForceArrow` named
    "desired_force_arrow" fed by the output ports `desired_motion` (24) and
    `desired_force` (1); returns the arrow system."""
    add_desired_path(meshcat, trajectory)
    arrow = builder.AddNamedSystem("desired_force_arrow", DesiredForceArrow(
        meshcat, scale=force_scale, publish_period=publish_period))
    builder.Connect(desired_motion, arrow.GetInputPort("desired_motion"))
    builder.Connect(desired_force, arrow.GetInputPort("desired_force"))
    return arrow


def recording_hook(meshcat: Meshcat, frames_per_second: float = 1.0 / VISUALIZATION_PERIOD,
                   set_visualizations_while_recording: bool = False):
    """A `before_run(simulator)` for `simulation.run_station` that clears any previous
    recording and starts a new one. With `set_visualizations_while_recording` False the
    browser is not updated during the run (faster); play it back with `record_to_html` or
    `meshcat.PublishRecording()`."""

    def before_run(simulator):
        meshcat.DeleteRecording()
        meshcat.StartRecording(frames_per_second, set_visualizations_while_recording)

    return before_run


# The view: from the front left of the arm and above it, so that the path on the surface in
# front of the arm is not hidden by the links; Meshcat's default camera is a perspective one
# of 75 degrees vertical field of view.
VIEW_DIRECTION = np.array([0.45, -1.0, 0.55])  # from the target to the camera, world
_TAN_HALF_FOV = np.tan(np.deg2rad(75.0) / 2)  # vertical; horizontal: times the aspect...
_ASPECT = 4.0 / 3.0  # ...taken as 4:3, so that a wider window (16:10, 3:2) holds it too
_MARGIN = 1.2  # the points' extent times this fills the view


def _box_corners(shape) -> np.ndarray:
    """(8, 3) corners of a shape's bounding box in its own frame ((1, 3) of its origin for a
    mesh, whose extent is not read here)."""
    if isinstance(shape, Box):
        half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
    elif isinstance(shape, (Cylinder, Capsule)):
        cap = shape.radius() if isinstance(shape, Capsule) else 0.0
        half = np.array([shape.radius(), shape.radius(), shape.length() / 2 + cap])
    elif isinstance(shape, Sphere):
        half = np.full(3, shape.radius())
    elif isinstance(shape, Ellipsoid):
        half = np.array([shape.a(), shape.b(), shape.c()])
    else:
        return np.zeros((1, 3))
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    return signs * half


def scene_points(plant, q0, trajectory, n: int = 50, inspector=None) -> np.ndarray:
    """(N, 3) points a view should hold: the origin of every body of `plant` at the joint
    angles `q0` (the arm, the tool, the surface), with `inspector` (the scene graph's) the
    corners of every illustration shape of the bodies that move (the links reach beyond
    their origins: the Panda's elbow stands above its frames), and `n` samples of the desired
    path."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    fixed = {b.index() for b in plant.GetBodiesWeldedTo(plant.world_body())}
    points = []  # (body 0 is the world)
    for body in (plant.get_body(BodyIndex(i)) for i in range(1, plant.num_bodies())):
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        points.append(X_WB.translation()[None, :])
        if inspector is None or body.index() in fixed:
            continue
        for g in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()),
                                         Role.kIllustration):
            X_WG = X_WB @ inspector.GetPoseInFrame(g)
            points.append((X_WG.rotation().matrix() @ _box_corners(inspector.GetShape(g)).T).T
                          + X_WG.translation())
    return np.vstack(points + [_path_points(trajectory, n, 0.0).T])


def frame_camera(meshcat: Meshcat, points: np.ndarray,
                 direction: np.ndarray = VIEW_DIRECTION) -> tuple[np.ndarray, np.ndarray]:
    """Points Meshcat's camera from along `direction` (its up vector as near world z as it
    can be, as SetCameraPose makes it) at the centre of `points` (N, 3) seen from there,
    just far enough for all of them to be in view; returns (camera, target)."""
    back = direction / np.linalg.norm(direction)  # the camera's -forward
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    uvw = points @ np.column_stack([right, up, back])  # image-plane and depth coordinates
    centre = 0.5 * (uvw.min(axis=0) + uvw.max(axis=0))
    uvw -= centre
    target = np.column_stack([right, up, back]) @ centre
    # A point at depth w (towards the camera) and offset (u, v) is in view from distance d
    # if |u| <= (d - w) tan(fov_h / 2) and |v| <= (d - w) tan(fov_v / 2).
    distance = max(0.1, np.max(uvw[:, 2] + _MARGIN * np.maximum(
        np.abs(uvw[:, 0]) / (_ASPECT * _TAN_HALF_FOV), np.abs(uvw[:, 1]) / _TAN_HALF_FOV)))
    camera = target + distance * back
    meshcat.SetCameraPose(camera, target)
    return camera, target


def publish_recording(meshcat: Meshcat) -> None:
    """Stops the recording and sends it to the browsers as an animation (played once)."""
    meshcat.StopRecording()
    meshcat.PublishRecording()


def _css(rgba: Rgba) -> str:
    return "#" + "".join(f"{round(255 * c):02x}" for c in (rgba.r(), rgba.g(), rgba.b()))


def legend(contact: bool = True) -> str:
    """What the page draws besides the models, in its corner (docs/cli.md, "Playback"): the
    contact force only where it is drawn (a run's page, not a replayed log's)."""
    lines = [f'<span style="color:{_css(FORCE_COLOR)}">&#9660;</span> F_des, the desired '
             f'force ({100 * FORCE_SCALE:g} cm per N)']
    if contact:
        lines.append(f'<span style="color:{_css(CONTACT_COLOR)}">&#9650;</span> contact force '
                     f'on the tool, from the contact up its axis ({100 * FORCE_SCALE:g} cm per '
                     'N; blue: its moment)')
    lines.append(f'<span style="color:{_css(PATH_COLOR)}">&#8212;</span> desired TCP path')
    return ('<div id="hfic-legend" style="position:fixed;left:8px;bottom:8px;z-index:10;'
            'padding:4px 8px;background:rgba(255,255,255,0.8);font:12px sans-serif;'
            'border-radius:4px;line-height:1.5">' + "<br>".join(lines) + "</div>")


def record_to_html(meshcat: Meshcat, path, title: str | None = None,
                   contact: bool = True) -> int:
    """After a recorded run: publishes the recording and writes Meshcat's standalone page
    (`StaticHtml`, viewable offline) to `path`, titled `title` (e.g. the scenario and the
    variant) in the browser's tab, with the legend of what it draws (`contact`: the contact
    force too); returns its size in bytes."""
    publish_recording(meshcat)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    page = meshcat.StaticHtml()
    if title is not None:
        page = re.sub(r"<title>[^<]*</title>", f"<title>{html.escape(title)}</title>", page,
                      count=1)
    end = page.rfind("</body>")
    page = page[:end] + legend(contact) + page[end:]
    data = page.encode("utf-8")
    path.write_bytes(data)
    return len(data)
