"""The optional PI force loop of the seed, eq. (20), as its own LeafSystem.

The integral is discrete state, advanced at the controller rate. Anti-windup clamps
|k_I int e| to `integral_limit`; while the measured force is below `contact_threshold` (no
contact) the integral is held at zero, so it restarts clean on the next touch. With
k_P = k_I = 0 the output is exactly zero.
"""

from pydrake.systems.framework import BasicVector, LeafSystem

from .callbacks import weak
from .laws import advance_integral, force_pi


class ForcePIController(LeafSystem):
    """The PI force loop (20) at the controller rate.

    .. pydrake_system::

        name: ForcePIController
        input_ports:
        - measured_force
        - desired_force
        - activation
        output_ports:
        - force_feedback

    - `measured_force` (1): F_Phi^ext, the measured constraint force (the controller's
      `external_task_force`, first component) [N].
    - `desired_force` (1): F^des(t) [N].
    - `activation` (1): alpha of the activation blending (1 without an approach): the integral
      advances by alpha e dt, so it does not wind up while the impedance controller closes
      contact (conditional integration).
    - `force_feedback` (1): F_PI = -k_P e - k_I int e, e = F_Phi^ext - F^des, to be added to
      F_Phi^ctrl (the hybrid controller's `force_feedback` input).
    """

    def __init__(self, kp: float, ki: float, period: float, integral_limit: float,
                 contact_threshold: float):
        super().__init__()
        self._kp, self._ki, self._period = kp, ki, period
        self._integral_limit = integral_limit
        self._contact_threshold = contact_threshold
        self._measured = self.DeclareVectorInputPort("measured_force", 1)
        self._desired = self.DeclareVectorInputPort("desired_force", 1)
        self._activation = self.DeclareVectorInputPort("activation", 1)
        self._integral_index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "force_feedback", BasicVector(1), weak(self._calc_feedback),
            prerequisites_of_calc={self.input_port_ticket(self._measured.get_index()),
                                   self.input_port_ticket(self._desired.get_index()),
                                   self.discrete_state_ticket(self._integral_index)})

    def _forces(self, context) -> tuple[float, float]:
        return self._measured.Eval(context)[0], self._desired.Eval(context)[0]

    def _update(self, context, discrete_state):
        F_meas, F_des = self._forces(context)
        integral = advance_integral(
            context.get_discrete_state(self._integral_index).get_value()[0], F_meas - F_des,
            self._period, self._activation.Eval(context)[0], F_meas,
            self._contact_threshold, self._ki, self._integral_limit)
        discrete_state.get_mutable_vector(self._integral_index).SetAtIndex(0, integral)

    def _calc_feedback(self, context, output):
        F_meas, F_des = self._forces(context)
        integral = context.get_discrete_state(self._integral_index).get_value()[0]
        output.SetAtIndex(0, force_pi(F_meas, F_des, integral, self._kp, self._ki))
