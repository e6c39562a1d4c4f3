"""Running a scenario: `simulate` returns a `SimulationResult` of numpy logs.

The result is self-contained (it carries the effective scenario YAML, the versions of
hfic_drake and Drake that made it, and the surface-frame quantities computed from the logs),
saves to and loads from a single `.npz` file, and is what the metrics, the CLI and the
notebooks read; `produced_by()` says what made a loaded log. A run that ended early (a
safety stop, or a signal: `Interrupted`) keeps its log up to there and is marked `partial`,
with its `stop_reason`.
"""

import json
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator, SimulatorStatus
from tqdm import tqdm

from ..control.controllers import DIAGNOSTICS
from ..model.arm import NUM_JOINTS
from ..model.motion import DesiredMotion
from ..scenario.loader import dump_scenario
from ..scenario.schema import Scenario
from ..systems import visualization
from ..systems.sources import desired_logs
from . import interrupts
from .builder import Station, build_diagram
from .results import SimulationResult, StopKind, versions

_TERMINATED = SimulatorStatus.ReturnReason.kReachedTerminationCondition  # a safety stop
_CHUNK = 0.05  # [s] of simulated time between progress updates
_PROGRESS_AFTER = 2.0  # [s] of wall time before a progress bar appears


class Interrupted(Exception):
    """A run ended by a signal (interrupts.py); `result` is its partial log. A command of
    several runs sets `variant` and `where` (which run it was)."""

    def __init__(self, result: SimulationResult):
        super().__init__(result.stop_reason)
        self.result = result
        self.variant = ""
        self.where = ""


class TenthLines:
    """The progress bar (tqdm's update / set_postfix / close) of a run, or of a sweep, whose
    stderr is not a terminal (a log file, a pipe): one line each time another tenth is
    done, no redraws; `line(n, total, percent, wall_s)` words it."""

    def __init__(self, total: float, done: float, start: float, line):
        self.total, self.n, self._start, self._tenths, self._line = total, done, start, 0, line
        self.update(0.0)

    def update(self, step: float) -> None:
        self.n += step
        tenths = int(10.0 * self.n / self.total + 1e-9)
        if tenths > self._tenths:
            self._tenths = tenths
            print(self._line(self.n, self.total, 10 * tenths, time.perf_counter() - self._start),
                  file=sys.stderr, flush=True)

    def set_postfix(self, **_) -> None:
        pass  # (the line says what it says)

    def close(self) -> None:
        pass


def _simulated_line(n: float, total: float, percent: int, wall: float) -> str:
    return f"simulated {n:.2f}/{total:.2f} s ({percent} %), wall {wall:.1f} s"


def run_station(station: Station, duration: float, progress: bool = True,
                before_run=None) -> SimulationResult:
    """Simulates a built station for `duration` seconds and collects its logs.

    `before_run(simulator)` may adjust the simulator (e.g. start a Meshcat recording).
    A safety stop (safety.py) ends the run early: the result is `partial` with the
    violation as its `stop_reason`. SIGINT or SIGTERM under the command line's handlers
    (interrupts.py) ends it at the next chunk and raises Interrupted with the partial result."""
    simulator = Simulator(station.diagram)
    context = simulator.get_mutable_context()
    if before_run is not None:
        before_run(simulator)
    start = time.perf_counter()
    bar = None
    stop_reason, stop_kind, signal_name = "", StopKind.NONE, None
    with interrupts.deferred():
        status = simulator.Initialize()
        t = 0.0
        while t < duration - 1e-12 and status.reason() != _TERMINATED:
            signal_name = interrupts.requested()
            if signal_name:
                stop_reason = (f"interrupted by {signal_name} at t = {context.get_time():.3f} s "
                               f"of {duration:.3f} s")
                stop_kind = StopKind.SIGNAL
                break
            t = min(t + _CHUNK, duration)
            status = simulator.AdvanceTo(t)
            if bar is not None:
                bar.update(t - bar.n)
            elif progress and time.perf_counter() - start > _PROGRESS_AFTER:
                bar = (tqdm(total=duration, initial=t, unit="s", desc="simulated", leave=False,
                            mininterval=0.2, bar_format="{desc} {n:.2f}/{total:.2f} s |{bar}| "
                            "wall {elapsed} eta {remaining}")
                       if sys.stderr.isatty() else TenthLines(duration, t, start, _simulated_line))
        if status.reason() == _TERMINATED:
            stop_reason, stop_kind = f"safety stop: {status.message()}", StopKind.SAFETY
    wall = time.perf_counter() - start
    if bar is not None:
        bar.close()
    result = collect(station, context, wall, context.get_time(), stop_reason, stop_kind)
    if signal_name:
        raise Interrupted(result)
    return result


def simulate(scenario: Scenario, duration: float | None = None, meshcat=None,
             progress: bool = True, *, html=None, title: str | None = None, live: bool = False,
             on_built=None) -> SimulationResult:
    """Builds, runs and records `scenario` (for `duration` s, default the scenario's).

    With a `meshcat` the camera frames the arm, the tool, the surface and the path, and the
    run is recorded there (`live`: the browser also follows the run, which is slower);
    afterwards the recording is published for playback and, with `html`, saved as a
    standalone page at that path, titled `title`. `on_built(station)` sees the built diagram
    before the run (e.g. to write its Graphviz)."""
    station = build_diagram(scenario, meshcat=meshcat)
    try:
        if meshcat is not None:
            _frame(station, meshcat)
        if on_built is not None:
            on_built(station)
        hook = None if meshcat is None else visualization.recording_hook(
            meshcat, set_visualizations_while_recording=live)
        result = run_station(station, scenario.duration if duration is None else duration,
                             progress, before_run=hook)
        if meshcat is not None:
            if html is None:
                visualization.publish_recording(meshcat)
            else:
                visualization.record_to_html(meshcat, html, title)
    finally:
        station.release()  # (the diagram is freed: a long study builds thousands)
    return result


def _frame(station: Station, meshcat) -> None:
    visualization.frame_camera(meshcat, visualization.scene_points(
        station.plant, station.q0, station.trajectory,
        inspector=station.robot_half.GetSubsystemByName("scene_graph").model_inspector()))


def replay_to_html(station: Station, result: SimulationResult, meshcat, html,
                   title: str | None = None) -> int:
    """The playback page of a saved run without simulating it again: `station` (built with
    `meshcat` from the log's scenario) is drawn at the log's joint angles, frame by frame at
    the visualizer's rate, and recorded as `simulate` records a run; returns the page's size
    in bytes. The desired path and F^des are drawn as in the run; the contact-force arrows
    are not (the log keeps the net wrench, not the plant's contact results)."""
    _frame(station, meshcat)
    context = station.diagram.CreateDefaultContext()
    plant_context = station.plant.GetMyMutableContextFromRoot(context)
    period = visualization.VISUALIZATION_PERIOD
    meshcat.DeleteRecording()
    meshcat.StartRecording(1.0 / period, False)
    station.diagram.ExecuteInitializationEvents(context)
    for t in np.arange(0.0, result.t[-1] + 1e-9, period):
        context.SetTime(t)
        station.plant.SetPositions(plant_context, [np.interp(t, result.t, q) for q in result.q.T])
        station.diagram.ForcedPublish(context)
    return visualization.record_to_html(meshcat, html, title, contact=False)


def collect(station: Station, context, wall: float, duration: float, stop_reason: str,
            stop_kind: StopKind) -> SimulationResult:
    """The SimulationResult of a station's logs in `context`. A station without the
    controller's own logs (the robot process of drivers/: `measured_wrench`, `diagnostics`)
    records them as NaN; without logs of the desired motion and force (the robot process
    again) they are the sources' functions of time at the logged times."""

    def log(name, width=0):
        if name not in station.loggers:
            return None, np.full((N, width), np.nan)
        logger = station.loggers[name]
        return logger.FindLog(context).sample_times(), logger.FindLog(context).data().T

    N = 0
    t, x = log("state")
    n = NUM_JOINTS
    q, v = x[:, :n], x[:, n:]
    dynamics = station.dynamics
    model_context = dynamics.plant.CreateDefaultContext()
    N = len(t)
    p, R, V = np.zeros((N, 3)), np.zeros((N, 3, 3)), np.zeros((N, 6))
    for i in range(N):
        dynamics.plant.SetPositions(model_context, q[i])
        X = dynamics.tcp_pose(model_context)
        p[i], R[i] = X.translation(), X.rotation().matrix()
        V[i] = dynamics.tcp_jacobian(model_context) @ v[i]
    surface = station.surface
    wrench = log("contact_wrench")[1]
    normals = np.array([surface.gradient(pi) for pi in p])
    pad = station.pad
    pad_gap = np.array([surface.phi(pi + Ri @ pad.center_T) for pi, Ri in zip(p, R)]) \
        - pad.radius
    coords = np.array([surface.coordinates(pi) for pi in p])
    if "desired_motion" in station.loggers:
        desired_log, force_log = log("desired_motion")[1], log("desired_force")[1]
    else:
        desired_log, force_log = desired_logs(station.trajectory, station.force_profile, t)
    desired = DesiredMotion.from_vector(desired_log)
    coords_des = np.array([surface.coordinates(pi) for pi in desired.p])
    scenario_yaml = dump_scenario(station.scenario)
    monitor = station.robot_half.GetSubsystemByName("safety_monitor")
    violations = monitor.violations(monitor.GetMyContextFromRoot(context))
    return SimulationResult(
        scenario_yaml=scenario_yaml, controller=type(station.controller).__name__,
        t=t, q=q, v=v, tau_commanded=log("commanded_torque")[1],
        tau_applied=log("applied_torque")[1], p_tcp=p, R_tcp=R, V_tcp=V,
        contact_wrench=wrench, measured_wrench=log("measured_wrench", 6)[1],
        normal_force=np.einsum("ij,ij->i", wrench[:, 3:], normals),
        phi=coords[:, 2], pad_gap=pad_gap, surface_uv=coords[:, :2], p_desired=desired.p,
        R_desired=desired.R, V_desired=np.concatenate([desired.w, desired.v], axis=1),
        surface_uv_desired=coords_des[:, :2], F_desired=force_log[:, 0],
        diagnostics=log("diagnostics", len(DIAGNOSTICS))[1],
        activation=(log("activation")[1][:, 0] if "activation" in station.loggers
                    else np.zeros(N)),
        torque_limits=station.limits["torque"], velocity_limits=station.limits["velocity"],
        path_start_time=station.trajectory.path_start_time,
        path_end_time=station.trajectory.end_time, duration=duration, wall_time_s=wall,
        realtime_factor=duration / wall if wall > 0 else float("inf"),
        violations_json=json.dumps([v.as_dict() for v in violations]),
        partial=bool(stop_reason), stop_reason=stop_reason, stop_kind=stop_kind, **versions())
