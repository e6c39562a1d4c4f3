"""Meshcat helpers: the desired TCP path, an arrow of the desired force, recording to HTML.

Drake's own Meshcat is the viewer. The builder adds `MeshcatVisualizer` and
`ContactVisualizer` when a Meshcat is passed, and `add_desired_visuals` draws what the
controller is asked to do: the desired TCP path as a line and F^des as an arrow at the
desired TCP along the tool axis.

A run is recorded by starting the recording before the simulation (`recording_hook` is a
`before_run` for `simulation.run_station`); every `SetTransform` / `SetProperty` that passes
its `time_in_recording` (MeshcatVisualizer and `DesiredForceArrow` do) is then stored in the
animation, and `record_to_html` publishes it and writes a standalone page (`StaticHtml`).
Objects themselves (`SetObject`, `SetLine`) are not animated: they are sent at once and
appear in the page as they are at export time, so the arrow is one fixed mesh whose pose,
length (the `scale` property) and visibility are animated.
"""

from pathlib import Path

import numpy as np
from pydrake.geometry import (Cylinder, Meshcat, MeshcatCone, MeshcatParams,
                              MeshcatVisualizerParams, Rgba)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from .control_laws import DesiredMotion

# Meshcat paths: relative paths live under "/drake", next to "/drake/visualizer" (which
# MeshcatVisualizer deletes and redraws at each initialization) but not inside it.
DESIRED_PATH = "desired/path"
DESIRED_FORCE = "desired/force"

PATH_COLOR = Rgba(0.10, 0.45, 0.95, 1.0)
FORCE_COLOR = Rgba(0.90, 0.10, 0.10, 0.9)
# The rate of MeshcatVisualizer's default parameters (64 Hz): the arrow is drawn in step
# with the robot, and a recording at that frame rate captures every draw.
VISUALIZATION_PERIOD = MeshcatVisualizerParams().publish_period
FORCE_SCALE = 0.01  # [m/N] arrow length per newton of F^des
HIDDEN_BELOW = 0.05  # [N] a smaller F^des hides the arrow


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
    surface) with its tip at the TCP; the shaft is `scale` metres per newton long.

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
                 publish_period: float = VISUALIZATION_PERIOD):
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
                                                      np.zeros(3)))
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
                       RigidTransform([0.0, 0.0, -(self._head + 0.5 * length)]), t)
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


def publish_recording(meshcat: Meshcat) -> None:
    """Stops the recording and sends it to the browsers as an animation (played once)."""
    meshcat.StopRecording()
    meshcat.PublishRecording()


def record_to_html(meshcat: Meshcat, path) -> int:
    """After a recorded run: publishes the recording and writes Meshcat's standalone page
    (`StaticHtml`, viewable offline) to `path`; returns its size in bytes."""
    publish_recording(meshcat)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = meshcat.StaticHtml().encode("utf-8")
    path.write_bytes(data)
    return len(data)
