"""`hfic control`: the controller half driven by the driver's statuses, a command for each.

The loop blocks in `DrakeLcm.HandleSubscriptions` (one thread: it holds the GIL), checks the
newest status (wire.check_status), advances the controller half's simulator to the status
time and publishes the command at once:

- until its first answer, it reads past the backlog of statuses queued while it was built
  (`_newest_statuses`; those passed over are counted stale), so that its first answer is to
  a current status and the robot's physics starts at once (its time zero is the utime the
  first command answers; answering an old status, the controller would then run every tick
  between in one go at its second status);
- time is the status utime: the controller's time zero is the utime of the first status it
  answers, and each status is the controller tick nearest to its utime (a status on a tick
  already run is skipped and counted; ticks passed over are run on the newer status);
- before it answers, it waits out the driver's start guard (the iiwa: 250 ms of status
  time after the first status it hears; not in lockstep, whose robot has none);
- the command is the controller's torque, clamped to the arm's torque limits, minus g(q) of
  the controllers' model (the driver adds its own gravity), on the Panda rate-limited to
  libfranka's 1000 Nm/s; clamps counted; a non-finite command is never sent (exit 1);
- it carries the utime of the status it answers (the drivers expire commands by it);
- a status whose utime does not increase is skipped and counted (drake-iiwa-driver sends -1
  for its first 200); if it is the status answered last, its command is sent again (the
  lockstep robot re-sends a status whose command it did not get: LCM can drop a message); a
  non-finite one is skipped and counted, `max_bad` of them in a row stop the controller; a
  wrong joint count or control mode stops it at once (exit 5); an undecodable message is
  counted and ignored;
- no status for `timeout` s: it publishes nothing more and stops (exit 4);
- it ends at the scenario's duration (the robot's last status) or on a fault.

The latency log holds, per tick, the wall time from the status received to the command
published, and its three phases: the status read (decoded, checked, through pydrake's
receiver, into the controller half's inputs), the controller half's tick, and the command
(clamped, gravity taken off, through pydrake's sender onto the bus). Off that path: once a
command is out, the desired motion and force of the next tick are computed ahead (sources.py
`prepare`: they are functions of time), and the tick's log row is written. With
`rt_priority` the loop runs at SCHED_FIFO with its memory locked (realtime.py), set after the
build and the warm-up.
"""

import dataclasses as dc
import gc
import math
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator, SimulatorStatus

from ..model.arm import NUM_JOINTS
from ..model.compiled import all_finite, kernel, read_only, warm_up
from ..scenario import schema as sc
from ..station import interrupts
from ..station.builder import MEASURED_FORCE_PORT, build_halves
from . import realtime
from .bus import DEFAULT_URL
from .robot import PeerLost, ProtocolFault, open_wire, print_flushed
from .wire import SKIP, STOP, ControllerWire, FixedInput, check_status

_TERMINATED = SimulatorStatus.ReturnReason.kReachedTerminationCondition
_SLICE_MS = 5  # HandleSubscriptions' wait between checks of the timeout and of signals
_WAITED = 2e-4  # [s] a poll that took this long waited for its message (not a backlog's)
PHASES = ("read", "controller", "command")  # of a tick's latency (the module docstring)


@dc.dataclass
class ControlOptions:
    url: str = DEFAULT_URL
    allow_network: bool = False
    status_channel: str | None = None
    command_channel: str | None = None
    lockstep: bool = False
    timeout: float = 0.5  # [s] wall without a status, once running: the robot is gone
    start_timeout: float = 120.0  # [s] wall for the first status
    max_bad: int = 20  # non-finite statuses in a row that stop the controller
    cpu: int | None = None  # run on this CPU only
    rt_priority: int | None = None  # SCHED_FIFO priority of the loop (None: not real time)


@dc.dataclass
class ControlStats:
    ticks: int = 0
    stale_statuses: int = 0  # a backlog's, passed over before the first answer
    guard_statuses: int = 0  # heard during the start guard
    nonincreasing: int = 0  # statuses whose utime did not increase
    resent_commands: int = 0  # the status answered last came again: its command re-sent
    undecodable: int = 0
    bad_statuses: int = 0  # skipped (non-finite)
    first_bad_status: str = ""
    superseded: int = 0  # statuses a newer one replaced before they were read
    same_tick: int = 0  # statuses on a tick already run
    passed_ticks: int = 0  # ticks no status of their own arrived for
    torque_clamps: int = 0  # joint-ticks clamped to the torque limits
    rate_limits: int = 0  # joint-ticks rate-limited (Panda)
    stop: str = ""  # why it stopped before the duration
    silence_s: float = 0.0  # [s] wall from the last message heard to the stop (robot lost)


@dc.dataclass
class ControlRun:
    stats: ControlStats
    t: np.ndarray  # (N,) [s] the ticks answered
    utime: np.ndarray  # (N,) of their statuses
    latency_us: np.ndarray  # (N,) status received -> command published [us]
    phases_us: np.ndarray  # (N, 3) of which: status read, controller half, command [us]
    command: np.ndarray  # (N, 7) the torque sent (gravity excluded) [Nm]
    measured_wrench: np.ndarray  # (N, 6) what the controllers saw
    diagnostics: np.ndarray  # (N, 4)
    code: int = 0  # 0, or the exit code of the fault that stopped it (drivers/__init__)

    def latency_summary(self) -> dict:
        """Percentiles of the latency [us], the ticks over 1 ms, and the p50 and p99 of each
        phase."""
        lat = self.latency_us
        if not len(lat):
            return {}
        summary = {"p50_us": float(np.percentile(lat, 50)),
                   "p99_us": float(np.percentile(lat, 99)),
                   "p99.9_us": float(np.percentile(lat, 99.9)), "max_us": float(lat.max()),
                   "over_1ms": int((lat > 1000.0).sum()), "ticks": int(len(lat))}
        for j, phase in enumerate(PHASES):
            for p in (50, 99):
                summary[f"{phase}_p{p}_us"] = float(np.percentile(self.phases_us[:, j], p))
        return summary

    def save(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, t=self.t, utime=self.utime, latency_us=self.latency_us,
                            phases_us=self.phases_us, command=self.command,
                            measured_wrench=self.measured_wrench, diagnostics=self.diagnostics)
        return path


class _Log:
    """The per-tick rows, preallocated (no allocation in the loop)."""

    def __init__(self, ticks: int):
        self.n = 0
        self.t, self.utime, self.latency = (np.zeros(ticks), np.zeros(ticks, dtype=np.int64),
                                            np.zeros(ticks))
        self.phases = np.zeros((ticks, len(PHASES)))
        self.command, self.wrench = np.zeros((ticks, NUM_JOINTS)), np.zeros((ticks, 6))
        self.diagnostics = np.zeros((ticks, 4))

    def run(self, stats: ControlStats, code: int) -> ControlRun:
        n = self.n
        return ControlRun(stats=stats, t=self.t[:n], utime=self.utime[:n],
                          latency_us=self.latency[:n] * 1e6, phases_us=self.phases[:n] * 1e6,
                          command=self.command[:n],
                          measured_wrench=self.wrench[:n], diagnostics=self.diagnostics[:n],
                          code=code)


def run_control(scenario: sc.Scenario, options: ControlOptions, log=None) -> ControlRun:
    """Runs the controller half against the bus until the duration or a fault (`code`);
    a signal ends it with its log (stats.stop says so; KeyboardInterrupt is not raised)."""
    log = log or print_flushed
    realtime.check(options.cpu, options.rt_priority)
    realtime.pin(options.cpu)
    wire, where = open_wire(ControllerWire, scenario, options)
    protocol = wire.protocol
    halves = build_halves(scenario)
    diagram = halves.controller
    _warm_up(halves, 1.0 / scenario.controller_rate)
    sources = [diagram.GetSubsystemByName(name)
               for name in ("desired_motion_source", "desired_force_source")]
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    state_input = FixedInput(diagram.GetInputPort("estimated_state"), context)
    torque_input = FixedInput(diagram.GetInputPort(MEASURED_FORCE_PORT[True]), context)
    actuation = diagram.GetOutputPort("actuation")
    wrench_port, diagnostics_port = (diagram.GetOutputPort("measured_wrench"),
                                     diagram.GetOutputPort("diagnostics"))
    dynamics = halves.plan.dynamics
    model_context = dynamics.create_context()  # (the controllers' inertias)
    limit = halves.limits["torque"]
    T = 1.0 / scenario.controller_rate
    guard_us = 0 if options.lockstep else round(protocol.start_guard * 1e6)
    max_step = protocol.max_torque_rate * T
    rate_limited = math.isfinite(max_step)
    stats = ControlStats()
    rows = _Log(int(scenario.duration / T) + 2)
    log(f"control: {where}; waiting for the robot ...")
    first_utime = last_utime = u_start = None
    tick = -1
    previous = answered = None  # the last torque sent, and the utime it answered
    bad_in_row = 0
    code = 0
    last_heard = start = time.perf_counter()
    x = np.zeros(2 * NUM_JOINTS)
    for source in sources:
        source.prepare(0.0)  # (the first tick's; the first status may be a later tick)
    realtime.make_realtime(options.rt_priority)
    gc.disable()
    try:
        with interrupts.deferred():
            while True:
                if interrupts.requested():
                    stats.stop = f"interrupted by {interrupts.requested()}"
                    code = 130
                    break
                received = wire.poll(_SLICE_MS)
                arrived = time.perf_counter()
                if not received:
                    quiet = arrived - last_heard
                    if last_utime is None and arrived - start > options.start_timeout:
                        raise PeerLost(f"no status in {options.start_timeout:g} s")
                    if last_utime is not None and quiet > options.timeout:
                        stats.silence_s = quiet
                        raise PeerLost(f"no status for {options.timeout:g} s (the last at "
                                       f"t = {_t(last_utime, u_start):.3f} s)")
                    continue
                last_heard = arrived
                if tick < 0:  # (before the first answer: the newest of a backlog)
                    received = _newest_statuses(wire, received, stats)
                msg = data = None
                for i in range(len(received) - 1, -1, -1):  # the newest one that decodes
                    try:
                        msg, data = wire.decode(received[i]), received[i]
                    except ValueError:
                        stats.undecodable += 1
                        continue
                    stats.superseded += i
                    break
                if msg is None:
                    continue
                kind, what = check_status(protocol, msg)
                if kind == STOP:
                    raise ProtocolFault(f"status: {what}")
                if kind == SKIP:
                    stats.bad_statuses += 1
                    stats.first_bad_status = stats.first_bad_status or what
                    bad_in_row += 1
                    if bad_in_row >= options.max_bad:
                        raise ProtocolFault(f"{bad_in_row} unusable statuses in a row; the "
                                            f"first: {stats.first_bad_status}")
                    continue
                bad_in_row = 0
                if last_utime is not None and msg.utime <= last_utime:
                    stats.nonincreasing += 1
                    if previous is not None and msg.utime == answered:
                        # (a lockstep robot re-sends a status whose command it did not get)
                        wire.send(previous, answered)
                        stats.resent_commands += 1
                    continue
                last_utime = msg.utime
                if first_utime is None:
                    first_utime = msg.utime
                if u_start is None:
                    if msg.utime - first_utime < guard_us:
                        stats.guard_statuses += 1
                        continue
                    u_start = msg.utime
                k = round((msg.utime - u_start) * 1e-6 / T)
                if k <= tick:
                    stats.same_tick += 1
                    continue
                stats.passed_ticks += max(0, k - tick - 1) if tick >= 0 else 0
                t = k * T
                if t >= scenario.duration - 1e-9:
                    break
                status = wire.read(data, msg)
                x[:NUM_JOINTS], x[NUM_JOINTS:] = status.q, status.v
                state_input.set(x)
                torque_input.set(status.tau)
                if tick < 0:
                    context.SetTime(t)
                    simulator.Initialize()
                tick = k
                ticking = time.perf_counter()
                if simulator.AdvanceTo(t + 0.5 * T).reason() == _TERMINATED:
                    raise FloatingPointError("the controller half stopped at t = "
                                             f"{t:.4f} s")
                tau = actuation.Eval(context)
                ticked = time.perf_counter()
                if not all_finite(tau):
                    raise FloatingPointError(f"non-finite command at t = {t:.4f} s: {tau}")
                clamped, count = clamp(tau, -limit, limit)
                stats.torque_clamps += count
                dynamics.plant.SetPositions(model_context, status.q)
                command = clamped + dynamics.plant.CalcGravityGeneralizedForces(model_context)
                if previous is not None and rate_limited:
                    command, count = clamp(command, previous - max_step, previous + max_step)
                    stats.rate_limits += count
                wire.send(command, msg.utime)
                previous, answered = command, msg.utime
                i = rows.n
                sent = time.perf_counter()
                rows.latency[i] = sent - arrived
                rows.phases[i] = ticking - arrived, ticked - ticking, sent - ticked
                rows.t[i], rows.utime[i], rows.command[i] = t, msg.utime, command
                rows.wrench[i] = wrench_port.Eval(context)
                rows.diagnostics[i] = diagnostics_port.Eval(context)
                rows.n += 1
                stats.ticks += 1
                for source in sources:
                    source.prepare((k + 1) * T)
    except PeerLost as e:
        stats.stop, code = f"the robot: {e}", 4
    except ProtocolFault as e:
        stats.stop, code = f"protocol fault: {e}", 5
    except FloatingPointError as e:
        stats.stop, code = f"numerical fault: {e}", 1
    finally:
        gc.enable()
    return rows.run(stats, code)


def _newest_statuses(wire, received: list, stats: ControlStats) -> list:
    """What `received` leaves once the backlog behind it is read: LCM hands a backlog out one
    message per blocking poll (a poll with no wait does not see it), so this polls up to 1 ms
    at a time until a poll finds nothing (then `received` was the newest) or waits for what
    it finds (it arrived after the backlog); the statuses passed over are counted stale."""
    while True:
        polled = time.perf_counter()
        newer = wire.poll(1)
        if not newer:
            return received
        stats.stale_statuses += len(received)
        received = newer
        if time.perf_counter() - polled >= _WAITED:
            return received


@kernel
def clamp(x, low, high):
    """x clamped to [low, high] entry by entry (np.clip's values: each entry is x's, low's
    or high's), and how many entries were clamped."""
    y = np.empty(x.size)
    count = 0
    for i in range(x.size):
        if x[i] < low[i]:
            y[i], count = low[i], count + 1
        elif x[i] > high[i]:
            y[i], count = high[i], count + 1
        else:
            y[i] = x[i]
    return y, count


@warm_up
def _load_kernels(sample) -> None:
    bound = np.ones(len(sample.q))
    for x in (sample.q, read_only(sample.q)):  # (a sum; the actuation port's value)
        clamp(x, -bound, bound)


def _warm_up(halves, T: float) -> None:
    """Two ticks on a throwaway context at the initial state: the first tick's one-time
    costs (about 0.1 s: caches, compiled code) must not fall on a status."""
    simulator = Simulator(halves.controller)
    context = simulator.get_mutable_context()
    halves.controller.GetInputPort("estimated_state").FixValue(
        context, np.concatenate([halves.plan.q0, np.zeros(NUM_JOINTS)]))
    halves.controller.GetInputPort(MEASURED_FORCE_PORT[True]).FixValue(context, halves.plan.g0)
    simulator.Initialize()
    simulator.AdvanceTo(1.5 * T)


def _t(utime, u_start) -> float:
    return 0.0 if u_start is None else (utime - u_start) * 1e-6
