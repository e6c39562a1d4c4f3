"""`hfic robot`: the simulated robot as a driver (the robot half on the bus).

Every controller period the robot publishes a status (the robot half's measured state and
joint torque at that instant, utime = its own clock in microseconds), steps the plant once
with the command in force, takes the command that answers the status, and steps the rest of
the period with it: the plant steps of a period that follow its first see the command of
that period's status, as in `hfic run`'s diagram. What the driver applies is the command's
torque plus the driver's gravity (the robot's own model at the measured position), like
drake-franka-driver and drake-iiwa-driver.

Real time (the default): the robot is paced to the wall clock; a command is in time if it
arrives within `deadline` of its status (the rest of the period is the robot's own step);
otherwise the latest command stays in force (counted late; the Panda's status reports
`control_command_success_rate` over the last 100 ticks); a command older than the driver's
expiry (Panda 0.1 s, iiwa 50 ms, by status utime) gives the driver's fallback, a damped hold
at gravity compensation, counted and kept as fault phases. When the robot itself falls
behind the wall clock it says so (its lag).

Lockstep (`lockstep=True`): the robot waits for the command of every status, so the two
processes are deterministic and independent of load. (It has no start guard: lockstep is for
this simulated robot only, never a real driver.)

Start: until its first command the arm is held still (no physics); statuses repeat the
initial state (in real time at the period, utime advancing; in lockstep the first status
is re-sent every `resend` s). The physics' time zero is the utime of the status the first
command answers, which is the controller's time zero too. The iiwa driver's start guard:
a command within 250 ms of the first status stops the robot (drake-iiwa-driver aborts).

Reflexes: the robot half's safety monitor (safety.on_limit), and on the Panda libfranka's
torque-rate limit (a command whose torque changes faster than 1000 Nm/s stops the arm).
(Missed commands do not stop it: drake-franka-driver keeps libfranka fed with the last
command and then the fallback, as this robot does.)
"""

import dataclasses as dc
import gc
import math
import time
from collections import deque

import numpy as np
from pydrake.systems.analysis import Simulator, SimulatorStatus
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough

from ..model.arm import NUM_JOINTS
from ..scenario import schema as sc
from ..station import interrupts
from ..station.builder import (MEASURED_FORCE_PORT, Station, add_loggers, build_halves,
                               uses_observer)
from ..station.results import SimulationResult, StopKind
from ..station.simulation import collect
from . import realtime
from .bus import DEFAULT_URL, open_bus
from .wire import RobotWire, check_command, protocol_of

_TERMINATED = SimulatorStatus.ReturnReason.kReachedTerminationCondition
# The driver's fallback (a damped hold about the position where it began) [Nm/rad], [Nm s/rad]
HOLD_STIFFNESS, HOLD_DAMPING = 100.0, 10.0
SUCCESS_WINDOW = 100  # ticks of control_command_success_rate (libfranka's window)


class PeerLost(Exception):
    """The other process stopped answering (exit code 4)."""


class ProtocolFault(Exception):
    """A message the process cannot use, or a broken protocol rule (exit code 5)."""


@dc.dataclass
class RobotOptions:
    url: str = DEFAULT_URL
    allow_network: bool = False
    status_channel: str | None = None  # None: the protocol's default
    command_channel: str | None = None
    lockstep: bool = False
    timeout: float = 10.0  # [s] wall: lockstep gives up after this long without a command
    start_timeout: float = 120.0  # [s] wall: for the first command (the controller builds)
    deadline: float = 0.0007  # [s] wall, after its status: a command later is late
    resend: float = 0.1  # [s] wall: lockstep re-sends its first status this often
    cpu: int | None = None  # run on this CPU only


@dc.dataclass
class RobotStats:
    """What the driver side counted."""

    ticks: int = 0  # periods simulated
    prestart_statuses: int = 0
    resent_statuses: int = 0  # lockstep: statuses re-sent, unanswered after `resend` s
    late_ticks: int = 0  # no command for the tick's own status in time (real time)
    fallback_ticks: int = 0  # on the expiry fallback
    fallback_phases: list = dc.field(default_factory=list)  # [[start, end]] [s]
    bad_commands: int = 0  # undecodable or failing check_command
    first_bad_command: str = ""
    min_success_rate: float = 1.0
    behind_ticks: int = 0  # the robot started a tick more than a period late (real time)
    max_lag_ms: float = 0.0
    start_time: float = 0.0  # [s] physics time of the first command (0 unless it came late)
    reflex: str = ""


@dc.dataclass
class RobotRun:
    result: SimulationResult
    stats: RobotStats
    protocol: str
    lockstep: bool
    lost: str = ""  # the controller stopped answering (lockstep), or broke the protocol
    fault: bool = False  # ...the latter


class _Gravity:
    """g(q) of a plant's default context (the driver's model: the true arm and tool)."""

    def __init__(self, plant):
        self._plant, self._context = plant, plant.CreateDefaultContext()

    def __call__(self, q) -> np.ndarray:
        self._plant.SetPositions(self._context, q)
        return -self._plant.CalcGravityGeneralizedForces(self._context)


def check_wire_scenario(scenario: sc.Scenario) -> None:
    """The scenario's controllers must read what the driver messages carry."""
    if not uses_observer(scenario):
        raise sc.UserError(
            f"sensing.force_source: !{type(scenario.sensing.force_source).__name__} is not on "
            "the drivers' messages (they carry joint positions, velocities and torques); "
            "between processes use !MomentumObserver")


def open_wire(wire_class, scenario: sc.Scenario, options) -> tuple:
    """The scenario's wire (`RobotWire` or `ControllerWire`) on the bus of `options`, on its
    channels (the protocol's by default), once the scenario is checked for it; and the line
    that names the protocol, URL and channels for the start-up message."""
    check_wire_scenario(scenario)
    protocol = protocol_of(scenario)
    status = options.status_channel or protocol.status_channel
    command = options.command_channel or protocol.command_channel
    wire = wire_class(protocol, open_bus(options.url, options.allow_network), status, command)
    return wire, (f"{protocol.driver} protocol on {options.url}, status {status}, command "
                  f"{command}{', lockstep' if options.lockstep else ''}")


def robot_station(scenario: sc.Scenario) -> Station:
    """The robot half with its loggers, its command an input. (The log's desired motion and
    force, what the controller is asked to do, are functions of time: `collect` evaluates
    them at the logged times after the run, not a source every tick.)"""
    halves = build_halves(scenario)
    plan, scene = halves.plan, halves.scene
    builder = DiagramBuilder()
    robot = builder.AddSystem(halves.robot)
    command = builder.AddNamedSystem("command", PassThrough(NUM_JOINTS))
    builder.Connect(command.get_output_port(), robot.GetInputPort("actuation"))
    builder.ExportInput(command.get_input_port(), "actuation")
    loggers = add_loggers(builder, scenario.log_rate, {
        "state": robot.GetOutputPort("state"), "commanded_torque": command.get_output_port(),
        "applied_torque": robot.GetOutputPort("applied_torque"),
        "contact_wrench": robot.GetOutputPort("contact_wrench")})
    diagram = builder.Build()
    diagram.set_name("hfic_robot")
    return Station(scenario=scenario, diagram=diagram, plant=scene.plant,
                   controller=halves.controller_system, dynamics=plan.dynamics,
                   surface=scene.surface, believed_surface=scene.believed,
                   trajectory=plan.trajectory, force_profile=plan.force_profile, q0=plan.q0,
                   loggers=loggers, limits=halves.limits, pad=scene.pad,
                   robot_half=halves.robot, controller_half=halves.controller)


class _Driver:
    """The driver's side of the ticks: the commands received, the torque it applies."""

    def __init__(self, wire: RobotWire, gravity: _Gravity, stats: RobotStats, expiry: float,
                 max_torque_rate: float):
        self.wire, self.gravity, self.stats = wire, gravity, stats
        self.expiry_us, self.max_rate = round(expiry * 1e6), max_torque_rate
        self.latest = None  # the newest valid command
        self.previous = None  # the command before it (for the torque rate)
        self.on_time = deque(maxlen=SUCCESS_WINDOW)
        self.hold = None  # the fallback's position, while on it

    def receive(self, timeout_ms: int, newest_allowed: int) -> None:
        for data in self.wire.poll(timeout_ms):
            try:
                msg = self.wire.decode(data)
                problem = check_command(self.wire.protocol, msg)
            except ValueError as e:
                problem = f"undecodable ({e})"
            if not problem and msg.utime > newest_allowed:
                problem = f"utime {msg.utime} answers no status sent (latest {newest_allowed})"
            if problem:
                self.stats.bad_commands += 1
                self.stats.first_bad_command = self.stats.first_bad_command or problem
                continue
            if self.latest is None or msg.utime > self.latest.utime:
                self.previous, self.latest = self.latest, self.wire.read(data, msg)

    def wait(self, utime: int, until: float) -> bool:
        """Receives until the command answering `utime` is in or the wall clock passes
        `until`; whether it came by then. (LCM waits in whole milliseconds: with no message
        the last wait may end up to 1 ms past `until`; a command is on time if it was in
        by `until`. Blocking, not spinning: the machine is shared.)"""
        self.receive(0, utime)  # (at least once: a robot behind the wall clock still hears)
        while not (self.latest is not None and self.latest.utime == utime):
            left = until - time.perf_counter()
            if left <= 0.0:
                return False
            self.receive(max(1, min(100, int(left * 1e3))), utime)
            if self.latest is not None and self.latest.utime == utime:
                return time.perf_counter() <= until
        return True

    def torque(self, utime: int, t: float, q, v) -> np.ndarray:
        """What the driver applies at the status `utime` (physics time t) with the measured
        q, v: the latest command plus gravity, or the fallback once it expired."""
        latest = self.latest
        if latest is not None and utime - latest.utime <= self.expiry_us:
            if self.hold is not None:
                self.stats.fallback_phases[-1][1] = t
                self.hold = None
            if self.previous is not None and math.isfinite(self.max_rate):
                dt = (latest.utime - self.previous.utime) * 1e-6
                rate = np.abs(latest.torque - self.previous.torque) / dt
                joint = int(np.argmax(rate))
                if rate[joint] > self.max_rate * (1.0 + 1e-6) + 1e-9:
                    self.stats.reflex = (
                        f"torque-rate reflex at t = {t:.4f} s: joint {joint + 1} commanded "
                        f"{rate[joint]:.4g} Nm/s > {self.max_rate:g} Nm/s")
            return latest.torque + self.gravity(q)
        if self.hold is None:
            self.hold = np.array(q)
            self.stats.fallback_phases.append([t, t])
        self.stats.fallback_ticks += 1
        self.stats.fallback_phases[-1][1] = t
        return self.gravity(q) + HOLD_STIFFNESS * (self.hold - q) - HOLD_DAMPING * v

    def record(self, came: bool) -> None:
        """Whether the command of a tick's status came in time."""
        self.on_time.append(came)

    def success_rate(self) -> float:
        # (An integer count over the window's length: the division np.mean made.)
        return sum(self.on_time) / len(self.on_time) if self.on_time else 1.0


def run_robot(scenario: sc.Scenario, options: RobotOptions, log=None) -> RobotRun:
    """Runs the robot half as a driver until the scenario's duration or a stop; the log is
    the run's (the controller's own quantities, measured_wrench and diagnostics, NaN: they
    are in the controller's log). Before the first command PeerLost or ProtocolFault is
    raised (nothing simulated); after it, a lost controller, a reflex or a signal ends the
    run with its log (`lost`, `result.stop_kind`)."""
    log = log or print_flushed
    realtime.check(options.cpu, None)
    realtime.pin(options.cpu)
    wire, where = open_wire(RobotWire, scenario, options)
    protocol = wire.protocol
    station = robot_station(scenario)
    diagram = station.diagram
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    robot = station.robot_half
    robot_context = robot.GetMyContextFromRoot(context)
    measured_state = robot.GetOutputPort("measured_state")
    measured_torque = robot.GetOutputPort(MEASURED_FORCE_PORT[True])
    commanded_port = diagram.GetInputPort("actuation")
    gravity = _Gravity(station.dynamics.plant)
    stats = RobotStats()
    driver = _Driver(wire, gravity, stats, protocol.expiry, protocol.max_torque_rate)
    T = 1.0 / scenario.controller_rate
    h = 1.0 / scenario.torque_loop_rate
    period_us = round(T * 1e6)
    duration = scenario.duration
    applied = gravity(station.q0)  # before the first command: held
    commanded_port.FixValue(context, applied)

    sent = []  # the last status's values (a re-send repeats them)
    no_torque = np.zeros(NUM_JOINTS)

    def status(utime: int, moving: bool) -> np.ndarray:
        x = measured_state.Eval(robot_context).copy()
        sent[:] = [utime, x[:NUM_JOINTS], x[NUM_JOINTS:], measured_torque.Eval(robot_context),
                   driver.latest.torque if driver.latest else no_torque,
                   no_torque, driver.success_rate(), moving]
        wire.send(*sent)
        return x

    def wait_lockstep(utime: int, since: float, what: str) -> None:
        """Waits for the command of `utime`, re-sending the status every `resend` s (a
        subscription's queue holds one message and drops newer ones while it is full)."""
        give_up = since + options.timeout
        while not driver.wait(utime, min(time.perf_counter() + options.resend, give_up)):
            if time.perf_counter() >= give_up:
                raise PeerLost(f"no command for {what} in {options.timeout:g} s")
            wire.send(*sent)
            stats.resent_statuses += 1

    log(f"robot: {where}; waiting for the controller ...")
    start = time.perf_counter()
    with interrupts.deferred():
        # Held still until the first command.
        n, u0 = 0, 0
        while True:
            if interrupts.requested():
                raise KeyboardInterrupt(interrupts.requested())
            status(n * period_us, moving=False)
            stats.prestart_statuses += 1
            now = time.perf_counter()
            if options.lockstep:
                came = driver.wait(0, now + options.resend)  # (re-sent below until answered)
            else:
                came = driver.wait(n * period_us, max(now, start + n * T) + options.deadline)
                came = came or driver.latest is not None  # (a late first answer starts too)
            if came:
                break
            if now - start > options.start_timeout:
                raise PeerLost(f"no command in {options.start_timeout:g} s")
            if not options.lockstep:
                n += 1
                _sleep_until(start + n * T)
    u_start = driver.latest.utime
    if (not options.lockstep and protocol.start_guard > 0.0
            and u_start - u0 < protocol.start_guard * 1e6):
        raise ProtocolFault(
            f"start guard: a command answered the status {u_start * 1e-3:.0f} ms after the "
            f"first; {protocol.driver} aborts on a command within "
            f"{protocol.start_guard * 1e3:.0f} ms of its first status")
    stop_reason, stop_kind, lost = "", StopKind.NONE, None
    gc.disable()
    try:
        with interrupts.deferred():
            t = (n * period_us - u_start) * 1e-6
            stats.start_time = t
            x = measured_state.Eval(robot_context)
            applied = driver.torque(u_start + round(t * 1e6), t, x[:NUM_JOINTS],
                                    x[NUM_JOINTS:])
            commanded_port.FixValue(context, applied)  # (the log's first sample has it)
            context.SetTime(t)
            simulator.Initialize()
            wall0 = time.perf_counter() - t  # the wall clock of physics time zero
            log(f"robot: the first command answered the status at utime {u_start}; "
                f"running {duration:.3f} s")
            first, step = True, None
            while t < duration - 1e-9:
                if interrupts.requested():
                    raise _Interrupt
                utime = u_start + round(t * 1e6)
                if not first:
                    lag = time.perf_counter() - (wall0 + t)
                    if not options.lockstep:
                        if lag > T:
                            stats.behind_ticks += 1
                        stats.max_lag_ms = max(stats.max_lag_ms, lag * 1e3)
                        _sleep_until(wall0 + t)
                    x = status(utime, moving=True)
                    tick_wall = time.perf_counter()
                    # The plant's step at t with the command in force.
                    step = simulator.AdvanceTo(t + 0.5 * h)
                    if step.reason() == _TERMINATED:
                        break
                    if options.lockstep:
                        wait_lockstep(utime, tick_wall, f"the status at t = {t:.3f} s")
                        came = True
                    else:
                        came = driver.wait(utime, tick_wall + options.deadline)
                    driver.record(came)
                    stats.late_ticks += not came
                    stats.min_success_rate = min(stats.min_success_rate,
                                                 driver.success_rate())
                    applied = driver.torque(utime, t, x[:NUM_JOINTS], x[NUM_JOINTS:])
                    if stats.reflex:
                        stop_reason, stop_kind = stats.reflex, StopKind.SAFETY
                        break
                commanded_port.FixValue(context, applied)
                if first:  # (the first status's command also drives the step at t)
                    step = simulator.AdvanceTo(t + 0.5 * h)
                    first = False
                    if step.reason() == _TERMINATED:
                        break
                # (To the tick's time on Drake's grid, k T: t + T can be an ulp past it,
                # and the status would then show the sensors' samples of that tick.)
                t = min((round(t / T) + 1) * T, duration)
                step = simulator.AdvanceTo(t)
                stats.ticks += 1
                if step.reason() == _TERMINATED:
                    break
            if step is not None and step.reason() == _TERMINATED:
                stop_reason, stop_kind = f"safety stop: {step.message()}", StopKind.SAFETY
            if not stop_reason:  # the final status, at the duration: the controller ends on it
                status(u_start + round(context.get_time() * 1e6), moving=False)
    except _Interrupt:
        stop_reason = (f"interrupted by {interrupts.requested()} at t = "
                       f"{context.get_time():.3f} s of {duration:.3f} s")
        stop_kind = StopKind.SIGNAL
    except (PeerLost, ProtocolFault) as e:
        stop_reason, stop_kind, lost = f"the controller: {e}", StopKind.DRIVER, e
    finally:
        gc.enable()
    wall = time.perf_counter() - start
    result = collect(station, context, wall, context.get_time(), stop_reason, stop_kind)
    return RobotRun(result=result, stats=stats, protocol=protocol.name,
                    lockstep=options.lockstep, lost=str(lost or ""),
                    fault=isinstance(lost, ProtocolFault))


def print_flushed(line: str) -> None:
    print(line, flush=True)  # (another process may be waiting for it in a log file)


class _Interrupt(Exception):
    pass


def _sleep_until(wall: float) -> None:
    """Sleeps to a little before `wall`, then spins (sleep alone overshoots by ~0.1 ms)."""
    left = wall - time.perf_counter()
    if left > 3e-4:
        time.sleep(left - 2e-4)
    while time.perf_counter() < wall:
        pass
