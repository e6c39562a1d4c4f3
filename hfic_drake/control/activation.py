"""Smooth activation blending between impedance control (closing contact) and force control.

The seed (Sec. III, end): the force controller is used only once contact is established;
to avoid discontinuous torques, an activation variable alpha moves continuously from 0 to 1
and selects the controller smoothly. Here alpha follows a minimum-jerk profile over
`blend_time` (continuous with its first two derivatives), started once the measured normal
force has stayed above `threshold` for `dwell`; when it has stayed below `loss_threshold`
for `loss_timeout`, alpha returns to 0 the same way. The commanded torque is
tau = (1 - alpha) tau_impedance + alpha tau_force.

The LeafSystem is `ActivationBlender` (its ports in its docstring).
"""

import dataclasses as dc

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..model.compiled import kernel, warm_up
from ..model.motion import min_jerk
from .callbacks import weak

# Discrete state layout: [alpha at the start of the current transition, target (0 or 1),
# start time of the transition, time since the switching condition has held (or -1),
# alpha at the last tick (held until the next one, like the controllers' torques)].
_ALPHA0, _TARGET, _T_START, _T_CONDITION, _ALPHA = range(5)


@dc.dataclass(frozen=True)
class ActivationSettings:
    threshold: float  # [N] contact is made above this force...
    dwell: float  # [s] ...held this long
    blend_time: float  # [s] duration of a transition
    loss_threshold: float  # [N] contact is lost below this force...
    loss_timeout: float  # [s] ...held this long


def activation_value(alpha0: float, target: float, t_start: float, t: float,
                     blend_time: float) -> float:
    """alpha(t) of a transition from alpha0 toward target that started at t_start."""
    return alpha0 + (target - alpha0) * min_jerk((t - t_start) / blend_time)


def activation_step(state, force: float, t: float, period: float,
                    s: ActivationSettings) -> np.ndarray:
    """One tick of the switching logic on `state` (an array or a list of its floats); returns
    the next state (see the layout above)."""
    alpha0, target, t_start, t_condition, _ = state
    alpha = activation_value(alpha0, target, t_start, t, s.blend_time)
    switching = (force > s.threshold) if target == 0.0 else (force < s.loss_threshold)
    t_condition = (t_condition + period if t_condition >= 0.0 else 0.0) if switching else -1.0
    wait = s.dwell if target == 0.0 else s.loss_timeout
    if t_condition >= wait - 1e-12:
        return np.array([alpha, 1.0 - target, t, -1.0, alpha])
    return np.array([alpha0, target, t_start, t_condition, alpha])


def impedance_enabled(state: np.ndarray) -> float:
    """0 once the hand-over is complete (alpha = 1 with no transition under way), else 1."""
    return 0.0 if state[_ALPHA] == 1.0 and state[_TARGET] == 1.0 else 1.0


@kernel
def blended_torque(alpha: float, tau_impedance, tau_force, out) -> None:
    """out = (1 - alpha) tau_impedance + alpha tau_force."""
    out[:] = (1.0 - alpha) * tau_impedance + alpha * tau_force


class ActivationBlender(LeafSystem):
    """Blends the approach's impedance torque into the force controller's by alpha.

    .. pydrake_system::

        name: ActivationBlender
        input_ports:
        - measured_force
        - impedance_actuation
        - force_actuation
        output_ports:
        - actuation
        - activation
        - impedance_enabled

    - `measured_force` (1): F_Phi^ext [N], the measured constraint force.
    - `impedance_actuation` (7), `force_actuation` (7): the two controllers' torques [Nm].
    - `actuation` (7): the blended torque, with alpha of the last tick (computed from the
      inputs, no extra delay; constant between ticks like the controllers' torques).
    - `activation` (1): alpha in [0, 1].
    - `impedance_enabled` (1): 0 once the hand-over is complete (alpha = 1 with no transition
      under way), else 1; it feeds the impedance controller's `enabled` input. That controller
      ticks at the same instants and so reads the previous tick's value: on a fallback it
      resumes at the tick after the switch, where alpha first drops below 1 (at the switching
      tick itself alpha is still exactly 1 and its held torque has weight 0), so the blended
      torque is the one an always-running impedance controller would give.
    """

    def __init__(self, settings: ActivationSettings, period: float):
        super().__init__()
        self._settings = settings
        self._period = period
        self._force = self.DeclareVectorInputPort("measured_force", 1)
        self._impedance = self.DeclareVectorInputPort("impedance_actuation", 7)
        self._force_control = self.DeclareVectorInputPort("force_actuation", 7)
        initial = np.array([0.0, 0.0, 0.0, -1.0, 0.0])
        self._state = self.DeclareDiscreteState(initial)
        # alpha and the enabled flag of the last tick as their own states: held outputs
        # without a Python call each (the update writes them with the state they derive from).
        self._alpha_index = self.DeclareDiscreteState([initial[_ALPHA]])
        self._enabled_index = self.DeclareDiscreteState([impedance_enabled(initial)])
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "actuation", BasicVector(7), weak(self._calc_actuation),
            prerequisites_of_calc={self.input_port_ticket(self._impedance.get_index()),
                                   self.input_port_ticket(self._force_control.get_index()),
                                   self.discrete_state_ticket(self._state)})
        self.DeclareStateOutputPort("activation", self._alpha_index)
        self.DeclareStateOutputPort("impedance_enabled", self._enabled_index)

    def _alpha(self, context) -> float:
        """alpha of the last tick: the blended torque is held between ticks."""
        return context.get_discrete_state(self._state).get_value()[_ALPHA]

    def _update(self, context, discrete_state):
        # (As Python floats: the same doubles, with cheaper scalar arithmetic than numpy's.)
        state = context.get_discrete_state(self._state).get_value().tolist()
        force = self._force.Eval(context).item(0)
        state = activation_step(state, force, context.get_time(), self._period, self._settings)
        discrete_state.set_value(self._state, state)
        discrete_state.get_mutable_vector(self._alpha_index).SetAtIndex(0, state[_ALPHA])
        discrete_state.get_mutable_vector(self._enabled_index).SetAtIndex(
            0, impedance_enabled(state))

    def _calc_actuation(self, context, output):
        blended_torque(self._alpha(context), self._impedance.Eval(context),
                       self._force_control.Eval(context), output.get_mutable_value())


@warm_up
def _load_kernels(sample) -> None:
    blended_torque(0.5, sample.terms.g, sample.terms.g, np.empty(len(sample.q)))
