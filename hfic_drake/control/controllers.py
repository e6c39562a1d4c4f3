"""The controllers as LeafSystems: thin wrappers that read ports and call control_laws.

All four share one structure (`TaskSpaceController`): a discrete update at the controller
rate computes the joint torque from the sampled inputs and stores it as discrete state, which
the `actuation` output holds between ticks (a zero-order hold). The model terms and the task
space arrive from a `robot_model.RobotModel`, evaluated once per tick for every reader.

Every controller's ports are in its class docstring; what they carry:

- `robot_terms`, `task_space` (abstract): `RobotModel`'s outputs at the estimated state.
- `desired_motion` (24): `DesiredMotion.to_vector()` of the desired TCP motion.
- `desired_force` (1): F^des(t) [N], pushed into the surface.
- `measured_wrench` (6): [m; f] exerted on the tool at the TCP by the environment, world frame.
- `enabled` (1), optional: while 0 the controller skips its ticks and holds its last torque
  (the activation blender, once it has handed over to the force controller, switches the
  approach's controller off; it switches it on a tick before the torque counts again).
  Unconnected: always enabled.
- `force_feedback` (1): the PI term F_PI of eq. (20), added to F_Phi^ctrl.
- `activation` (1): alpha of the activation blending, for the conditional integration of
  the conventional force loop.
- `actuation` (7): the commanded joint torque [Nm].
- `diagnostics` (`DIAGNOSTICS`): per tick cond(J_bar), F_Phi^ctrl, the rigid-contact force
  (14) predicted for the commanded torque, and phi(p_TCP).
- `external_task_force` (7): (F_Phi, F_x, F_v)^ext of eq. (12) from `measured_wrench`; it
  feeds the PI loop of eq. (20).

Each controller is registered for its scenario entry (`@controller_for(schema.X)`) and knows
how to build itself from it (`from_spec`) and, if it regulates the force, how its force loop
is wired around it (`wire_force_loop`); the builder calls `make_controller` and those
methods, so a new controller is its entry in the schema, its law and its class here
(docs/architecture.md).
"""

import dataclasses as dc

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..model.arm import NUM_JOINTS, RobotTerms
from ..model.compiled import all_finite
from ..model.motion import DesiredMotion
from ..model.task_space import TaskSpace, task_forces_of_wrench
from ..scenario import schema as sc
from . import laws as law
from .callbacks import weak
from .force_pi import ForcePIController
from .laws import ImpedanceSettings
from .robot_model import abstract_model_value

DIAGNOSTICS = ("jbar_condition", "F_Phi_ctrl", "F_Phi_predicted", "phi")

_SYSTEMS = {}  # scenario controller entry -> its TaskSpaceController


def controller_for(tag: type):
    """Registers the decorated TaskSpaceController as the system of the scenario's controller
    entry `tag` (a dataclass of `schema.Controller`)."""

    def register(cls):
        _SYSTEMS[tag] = cls
        return cls

    return register


def make_controller(spec, settings: ImpedanceSettings, period: float) -> "TaskSpaceController":
    """The LeafSystem of the controller entry `spec` (one of schema.Controller)."""
    if type(spec) not in _SYSTEMS:
        raise TypeError(f"unsupported controller {type(spec).__name__}")
    return _SYSTEMS[type(spec)].from_spec(spec, settings, period)


class TaskSpaceController(LeafSystem):
    """Base of the controllers: the common ports (the module docstring says what they carry)
    and the periodic update.

    Subclasses implement `_control(context, discrete_state, terms, ts, desired, F_des,
    F_ext)` returning (tau, F_ctrl) and may declare more state (listed in `_own_state` when
    only the periodic ticks may advance it, not the initialization)."""

    @classmethod
    def from_spec(cls, spec, settings: ImpedanceSettings, period: float):
        """The controller of the scenario entry `spec` (its fields, if any, as arguments)."""
        return cls(settings, period, **{f.name: getattr(spec, f.name)
                                        for f in dc.fields(spec)})

    def wire_force_loop(self, builder, measured_force, desired_force):
        """A force controller's (schema.FORCE_CONTROLLERS) loop: given the measured
        constraint force F_Phi^ext and F^des (output ports), adds and connects what the loop
        needs, and returns the input port that takes alpha of the activation blending (the
        loop's conditional integration)."""
        raise NotImplementedError(f"{type(self).__name__} does not regulate the force")

    def __init__(self, settings: ImpedanceSettings, period: float):
        super().__init__()
        self._settings = settings
        self._period = period
        n = NUM_JOINTS
        self._terms_port = self.DeclareAbstractInputPort(
            "robot_terms", abstract_model_value(RobotTerms))
        self._task_space_port = self.DeclareAbstractInputPort(
            "task_space", abstract_model_value(TaskSpace))
        self._motion_port = self.DeclareVectorInputPort("desired_motion", DesiredMotion.SIZE)
        self._force_port = self.DeclareVectorInputPort("desired_force", 1)
        self._wrench_port = self.DeclareVectorInputPort("measured_wrench", 6)
        self._enabled_port = self.DeclareVectorInputPort("enabled", 1)

        self._tau_index = self.DeclareDiscreteState(n)
        self._diag_index = self.DeclareDiscreteState(len(DIAGNOSTICS))
        # The first torque is computed at initialization from the initial state (so the
        # plant never steps with an unset command), then every period from t = 0 on the
        # time grid k T of the plant, the observer, the blender and the loggers. (An offset
        # of one period put the ticks at T + k T, an ulp away from k T at about one tick in
        # three; at half of those the controller ran before the plant's step of that
        # instant and saw the state one step old.)
        self._own_state = ()  # discrete states that only the ticks advance (subclasses)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("actuation", self._tau_index)
        self.DeclareStateOutputPort("diagnostics", self._diag_index)
        self._external_force_port = self.DeclareVectorOutputPort(
            "external_task_force", BasicVector(n), weak(self._calc_external_task_force),
            prerequisites_of_calc={self.input_port_ticket(self._terms_port.get_index()),
                                   self.input_port_ticket(self._task_space_port.get_index()),
                                   self.input_port_ticket(self._wrench_port.get_index())})

    # --- Ports. --------------------------------------------------------------------------------

    def _calc_external_task_force(self, context, output):
        terms, ts = self._terms_port.Eval(context), self._task_space_port.Eval(context)
        wrench = self._wrench_port.Eval(context)
        output.SetFromVector(task_forces_of_wrench(ts.J_bar_inv, terms.J, wrench))

    def _initialize(self, context, discrete_state):
        """The command before the first tick, which recomputes it at t = 0: the torque and
        the diagnostics only, a controller's own loop state advances at the ticks."""
        self._update(context, discrete_state)
        for index in self._own_state:
            discrete_state.set_value(index, context.get_discrete_state(index).get_value())

    def _update(self, context, discrete_state):
        if self._enabled_port.HasValue(context) and self._enabled_port.Eval(context)[0] == 0.0:
            return
        terms, ts = self._terms_port.Eval(context), self._task_space_port.Eval(context)
        desired = self._motion_port.Eval(context)  # DesiredMotion.to_vector()
        F_des = self._force_port.Eval(context)[0]
        F_ext = self._external_force_port.Eval(context)  # (cached: the PI loop reads it too)
        tau, F_ctrl = self._control(context, discrete_state, terms, ts, desired, F_des, F_ext)
        if not all_finite(tau):
            raise FloatingPointError(
                f"{self.get_name()}: non-finite torque at t = {context.get_time():.4f} s "
                f"(cond(J_bar) = {ts.condition:.3g}): {tau}")
        discrete_state.set_value(self._tau_index, tau)
        law.tick_diagnostics(ts.J_bar, ts.J_bar_dot, ts.JPhi_Minv, ts.Lambda_Phi, terms.qdot,
                             terms.g, terms.C_qdot, tau, F_ext, ts.condition, F_ctrl[0], ts.phi,
                             discrete_state.get_mutable_value(self._diag_index))

    def _control(self, context, discrete_state, terms, ts, desired, F_des, F_ext):
        raise NotImplementedError


@controller_for(sc.CartesianImpedance)
class CartesianImpedanceController(TaskSpaceController):
    """Gravity-compensated Cartesian impedance, seed eq. (3)-(4), stiff along the normal too:
    it closes contact by a set-point below the surface.

    .. pydrake_system::

        name: CartesianImpedanceController
        input_ports:
        - robot_terms
        - task_space
        - desired_motion
        - desired_force
        - measured_wrench
        - enabled (optional)
        output_ports:
        - actuation
        - diagnostics
        - external_task_force
    """

    def __init__(self, settings, period, normal_stiffness: float):
        super().__init__(settings, period)
        self._normal_stiffness = normal_stiffness

    def _control(self, context, discrete_state, terms, ts, desired, F_des, F_ext):
        return law.impedance_torque(terms, ts, desired, self._normal_stiffness, 0.0,
                                    self._settings, self._normal_stiffness)


@controller_for(sc.GravityCompensation)
class GravityCompensationController(TaskSpaceController):
    """tau = g(q): eq. (3) with no impedance force.

    .. pydrake_system::

        name: GravityCompensationController
        input_ports:
        - robot_terms
        - task_space
        - desired_motion
        - desired_force
        - measured_wrench
        - enabled (optional)
        output_ports:
        - actuation
        - diagnostics
        - external_task_force
    """

    def _control(self, context, discrete_state, terms, ts, desired, F_des, F_ext):
        return terms.g.copy(), np.zeros(NUM_JOINTS)


@controller_for(sc.HybridForceImpedance)
class HybridForceImpedanceController(TaskSpaceController):
    """The seed's hybrid force-impedance controller, eq. (15)-(19); the optional PI term (20)
    arrives on `force_feedback` from a `ForcePIController`.

    .. pydrake_system::

        name: HybridForceImpedanceController
        input_ports:
        - robot_terms
        - task_space
        - desired_motion
        - desired_force
        - measured_wrench
        - enabled (optional)
        - force_feedback
        output_ports:
        - actuation
        - diagnostics
        - external_task_force
    """

    def __init__(self, settings, period, velocity_coupling: bool = True,
                 external_force_coupling: bool = True, force_pi: sc.ForcePI | None = None):
        """`force_pi`: the gains of the PI loop (20) that `wire_force_loop` adds (None:
        zero, off)."""
        super().__init__(settings, period)
        self._velocity_coupling = velocity_coupling
        self._external_force_coupling = external_force_coupling
        self._force_pi = sc.ForcePI() if force_pi is None else force_pi
        self._feedback_port = self.DeclareVectorInputPort("force_feedback", 1)

    def wire_force_loop(self, builder, measured_force, desired_force):
        """The PI loop (20), `force_pi`: F_Phi^ext and F^des in, F_PI into `force_feedback`;
        its integral takes the activation."""
        g = self._force_pi
        pi = builder.AddNamedSystem("force_pi", ForcePIController(
            kp=g.kp, ki=g.ki, period=self._period, integral_limit=g.integral_limit,
            contact_threshold=g.contact_threshold))
        builder.Connect(measured_force, pi.GetInputPort("measured_force"))
        builder.Connect(desired_force, pi.GetInputPort("desired_force"))
        builder.Connect(pi.GetOutputPort("force_feedback"), self._feedback_port)
        return pi.GetInputPort("activation")

    def _control(self, context, discrete_state, terms, ts, desired, F_des, F_ext):
        F_pi = self._feedback_port.Eval(context)[0]
        return law.hybrid_torque(terms, ts, desired, F_des, F_ext, F_pi, self._settings,
                                 self._velocity_coupling, self._external_force_coupling)


@dc.dataclass(kw_only=True)
class ForceLoopGains:
    kp: float
    ki: float
    kd: float
    derivative_cutoff_hz: float
    integral_limit: float
    contact_threshold: float


@controller_for(sc.Conventional)
class ConventionalController(TaskSpaceController):
    """The baseline of the seed, eq. (3)-(6): Cartesian impedance with zero stiffness along
    the normal plus an explicit PID force loop on the measured normal force (the derivative
    acts on a first-order low-passed force). Gravity compensation only: no inertia,
    Coriolis or coupling compensation.

    Extra input `activation` (1): alpha of the activation blending (1 without an approach);
    the integral advances by alpha e dt, so it does not wind up while the impedance
    controller closes contact. Extra discrete state: [integral of the force error,
    low-passed force error].

    .. pydrake_system::

        name: ConventionalController
        input_ports:
        - robot_terms
        - task_space
        - desired_motion
        - desired_force
        - measured_wrench
        - enabled (optional)
        - activation
        output_ports:
        - actuation
        - diagnostics
        - external_task_force
    """

    @classmethod
    def from_spec(cls, spec: sc.Conventional, settings, period):
        return cls(settings, period, force_loop=ForceLoopGains(
            kp=spec.kp, ki=spec.ki, kd=spec.kd, derivative_cutoff_hz=spec.derivative_cutoff_hz,
            integral_limit=spec.integral_limit, contact_threshold=spec.contact_threshold),
            normal_damping_stiffness=spec.normal_damping_stiffness)

    def wire_force_loop(self, builder, measured_force, desired_force):
        """The PID loop is inside the controller (it reads `measured_wrench`); its integral
        takes the activation on `activation`."""
        return self._activation_port

    def __init__(self, settings, period, force_loop: ForceLoopGains,
                 normal_damping_stiffness: float = 0.0):
        """`normal_damping_stiffness`: the stiffness the normal damping is designed for (the
        normal has no spring; 0 leaves it undamped, scenario.Conventional)."""
        super().__init__(settings, period)
        g = force_loop
        self._loop_gains = np.array([g.kp, g.kd, g.ki, g.contact_threshold, g.integral_limit])
        self._normal_damping_stiffness = normal_damping_stiffness
        # Discrete first-order low-pass, exact for a held input: y += (1 - e^{-w T})(u - y).
        self._alpha = law.lowpass_gain(force_loop.derivative_cutoff_hz, period)
        self._loop_index = self.DeclareDiscreteState(2)
        self._own_state = (self._loop_index,)
        self._activation_port = self.DeclareVectorInputPort("activation", 1)

    def _control(self, context, discrete_state, terms, ts, desired, F_des, F_ext):
        loop = law.conventional_loop_step(
            context.get_discrete_state(self._loop_index).get_value(), F_ext[0], F_des,
            self._activation_port.Eval(context)[0], self._period, self._alpha,
            self._loop_gains)
        F_normal = loop[2]
        discrete_state.set_value(self._loop_index, loop[:2])
        return law.impedance_torque(terms, ts, desired, 0.0, F_normal, self._settings,
                                    self._normal_damping_stiffness)
