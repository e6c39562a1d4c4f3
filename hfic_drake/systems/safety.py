"""Safety reflexes at run time, in the spirit of a real arm's controller.

Every controller tick the monitor checks the simulated arm against its limits: a joint
faster than its velocity limit, a commanded torque (before the torque limits clip it) over
its effort limit, the tool's contact force over the scenario's `safety.max_contact_force`,
and any of these values not finite. With `safety.on_limit: warn` every violation is kept
(as episodes: consecutive ticks over one limit) and reported after the run; with `stop` the
simulation ends at the first one (EventStatus.ReachedTermination), its log kept up to there.
A value that is not finite always ends the run: nothing after it means anything.

`exceedances` and `merge` are pure functions; `SafetyMonitor` is the thin LeafSystem.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from ..model.arm import NUM_JOINTS, joint_limits
from ..model.compiled import kernel, warm_up

MAX_EPISODES = 1000  # beyond, a new episode extends the last one of its limit


@dc.dataclass(frozen=True)
class Limits:
    velocity: np.ndarray  # (7,) [rad/s] |qdot_i| allowed
    torque: np.ndarray  # (7,) [Nm] |tau_i| allowed (the commanded torque)
    contact_force: float  # [N] |f| of the contact wrench allowed


@dc.dataclass(frozen=True)
class Violation:
    """One limit exceeded over consecutive ticks (an episode)."""

    kind: str  # "speed", "commanded torque", "contact force" or "non-finite <signal>"
    joint: int  # 1-based joint number; 0 for the contact force
    start: float  # [s] first tick over the limit
    end: float  # [s] last tick over it
    peak: float  # the largest |value| of the episode
    peak_time: float  # [s]
    limit: float
    unit: str

    @property
    def fatal(self) -> bool:
        return self.kind.startswith("non-finite")

    def describe(self) -> str:
        what = f"joint {self.joint} {self.kind}" if self.joint else self.kind
        if self.fatal:
            return f"{what} at t = {self.start:.4f} s"
        text = (f"{what} {self.peak:.4g} {self.unit} over its limit {self.limit:.4g} "
                f"{self.unit} at t = {self.peak_time:.4f} s")
        if self.end > self.start:
            text += f" (over it from {self.start:.4f} to {self.end:.4f} s)"
        return text

    def as_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                for k, v in dc.asdict(self).items()}


@kernel
def within_limits(state, torque, wrench, velocity, torque_limit, contact_force) -> bool:
    """The usual tick: every value finite and within its limit (a NaN fails every test)."""
    for i in range(NUM_JOINTS):
        if not (abs(state[NUM_JOINTS + i]) <= velocity[i] and abs(torque[i]) <= torque_limit[i]
                and math.isfinite(state[i])):
            return False
    force2 = wrench[3] ** 2 + wrench[4] ** 2 + wrench[5] ** 2
    return bool(math.sqrt(force2) <= contact_force and np.isfinite(wrench).all())


def exceedances(state: np.ndarray, torque: np.ndarray, wrench: np.ndarray,
                limits: Limits) -> list[tuple[str, int, float, float, str]]:
    """The limits exceeded at one tick: (kind, joint, |value|, limit, unit) each. `state` is
    (q, qdot), `torque` the commanded joint torques, `wrench` [m; f] on the tool."""
    if within_limits(state, torque, wrench, limits.velocity, limits.torque,
                     limits.contact_force):
        return []
    speed = np.abs(state[NUM_JOINTS:])
    force = float(np.linalg.norm(wrench[3:]))
    for name, signal in (("state", state), ("commanded torque", torque),
                         ("contact wrench", wrench)):
        bad = np.flatnonzero(~np.isfinite(signal))
        if len(bad):
            joint = int(bad[0] % NUM_JOINTS) + 1 if name != "contact wrench" else 0
            return [(f"non-finite {name}", joint, float("nan"), float("nan"), "")]
    out = []
    for i in np.flatnonzero(speed > limits.velocity):
        out.append(("speed", int(i) + 1, float(speed[i]), float(limits.velocity[i]),
                    "rad/s"))
    for i in np.flatnonzero(np.abs(torque) > limits.torque):
        out.append(("commanded torque", int(i) + 1, float(abs(torque[i])),
                    float(limits.torque[i]), "Nm"))
    if force > limits.contact_force:
        out.append(("contact force", 0, force, limits.contact_force, "N"))
    return out


def merge(episodes: tuple, current: list, t: float, period: float) -> tuple[tuple, list]:
    """Adds the exceedances of the tick at time `t` to `episodes`: an episode of the same
    limit that was over at the previous tick goes on, otherwise a new one starts. Returns the
    new episodes and the ones that started at this tick."""
    episodes = list(episodes)
    started = []
    for kind, joint, value, limit, unit in current:
        last = next((i for i in range(len(episodes) - 1, -1, -1)
                     if (episodes[i].kind, episodes[i].joint) == (kind, joint)), None)
        going_on = last is not None and (episodes[last].end >= t - 1.5 * period
                                         or len(episodes) >= MAX_EPISODES)
        if going_on:
            e = episodes[last]
            episodes[last] = dc.replace(e, end=t, **(
                {"peak": value, "peak_time": t} if value > e.peak else {}))
        else:
            episodes.append(Violation(kind, joint, t, t, value, t, limit, unit))
            started.append(episodes[-1])
    return tuple(episodes), started


class SafetyMonitor(LeafSystem):
    """Checks the limits every `period` (the controller tick) from t = 0.

    .. pydrake_system::

        name: SafetyMonitor
        input_ports:
        - state
        - commanded_torque
        - contact_wrench

    `state` is the arm's true (q, qdot), `commanded_torque` the controllers' torque before
    the torque limits, `contact_wrench` the tool's true contact wrench [m; f]. The abstract
    state holds the tuple of Violations; with `stop`, the first one ends the simulation."""

    def __init__(self, limits: Limits, period: float, stop: bool):
        super().__init__()
        self._limits, self._period, self._stop = limits, period, stop
        self._state = self.DeclareVectorInputPort("state", 2 * NUM_JOINTS)
        self._torque = self.DeclareVectorInputPort("commanded_torque", NUM_JOINTS)
        self._wrench = self.DeclareVectorInputPort("contact_wrench", 6)
        self._episodes = self.DeclareAbstractState(AbstractValue.Make(()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    def _update(self, context, state):
        current = exceedances(self._state.Eval(context), self._torque.Eval(context),
                              self._wrench.Eval(context), self._limits)
        if not current:
            return None
        episodes, started = merge(self.violations(context), current, context.get_time(),
                                  self._period)
        state.get_mutable_abstract_state(self._episodes).set_value(episodes)
        first = next((v for v in started if v.fatal or self._stop), None)
        if first is None:
            return None
        return EventStatus.ReachedTermination(self, first.describe())

    def violations(self, context) -> tuple:
        """The Violations so far (`context` is this system's)."""
        return context.get_abstract_state(self._episodes).get_value()


def add_safety_monitor(builder, safety, limits: dict, period: float, state, commanded_torque,
                       contact_wrench) -> SafetyMonitor:
    """Adds the monitor of scenario `safety` (scenario.Safety) with the arm's `limits`
    (arm.joint_limits) and connects it to the given output ports."""
    monitor = builder.AddNamedSystem("safety_monitor", SafetyMonitor(
        Limits(velocity=limits["velocity"], torque=limits["torque"],
               contact_force=safety.max_contact_force),
        period, stop=safety.on_limit == "stop"))
    builder.Connect(state, monitor.GetInputPort("state"))
    builder.Connect(commanded_torque, monitor.GetInputPort("commanded_torque"))
    builder.Connect(contact_wrench, monitor.GetInputPort("contact_wrench"))
    return monitor


@warm_up
def _load_kernels(sample) -> None:
    q, qdot = sample.q, sample.qdot
    limits = joint_limits(sample.dynamics.plant)
    within_limits(np.r_[q, qdot], sample.terms.g.copy(), np.array([0.0] * 5 + [10.0]),
                  limits["velocity"], limits["torque"], 100.0)
