"""The generalized-momentum observer of external joint torques (De Luca et al. 2006;
Haddadin, De Luca, Albu-Schaeffer 2017), and the TCP wrench it implies.

With p = M(q) qdot and the seed's eq. (1), M qdd + C qdot + g = tau + tau_ext, the momentum
obeys (Mdot = C + C^T)

    pdot = tau + C(q, qdot)^T qdot - g(q) + tau_ext = beta + tau_ext,

so the residual

    r(t) = K_O [ p(t) - p(0) - int_0^t (beta + r) ds ]

satisfies r_dot = K_O (tau_ext - r): r is tau_ext through a first-order low-pass of
bandwidth K_O [1/s], with no joint acceleration and no inverse of M needed.

Discretization (period T, samples k = 0, 1, ...)
------------------------------------------------
Write beta = tau + h with h(q, qdot) = C^T qdot - g. Over one step the momentum balance is
exact:

    p_k+1 - p_k = int_{t_k}^{t_k+1} (tau + h) ds + int_{t_k}^{t_k+1} tau_ext ds,

so the mean external torque over the step is

    tau_ext_hat_k = (p_k+1 - p_k) / T - tau_step_k - (h_k + h_k+1) / 2,

with the integral of the smooth state term h by the trapezoid rule (second order in T), and
tau_step_k the mean measured torque over the step: the trapezoid (tau_k + tau_k+1) / 2 for a
continuously varying torque signal, or tau_k+1 alone for a zero-order-hold torque refreshed
at the sampling instants ("zoh", see `MomentumObserverSystem`: the trapezoid would be skewed by
half a sample, an error T/2 dtau/dt). Holding tau_ext at that mean over the step and
integrating r_dot = K_O (tau_ext - r) exactly (zero-order hold) gives

    r_k+1 = a r_k + (1 - a) tau_ext_hat_k,    a = exp(-K_O T)   (per joint).

Why it is stable: the only dynamics are the filter's pole z = a, and 0 < a < 1 for every
K_O > 0 and T > 0, so the update is a convex combination of the old estimate and the new
measurement -- unconditionally stable, without overshoot, and with unit DC gain (a constant
tau_ext is recovered without bias). The forward-Euler form of the integral,
r_k+1 = r_k + K_O T (tau_ext_hat_k - r_k), has the pole 1 - K_O T instead: it rings for
K_O T > 1 and diverges for K_O T > 2 (K_O > 2000 1/s at 1 kHz). At K_O T << 1 both agree,
a = 1 - K_O T + O((K_O T)^2); as K_O -> infinity, r_k+1 -> tau_ext_hat_k (the unfiltered,
noisiest estimate). Summed over the steps, r_n = K_O' [p_n - p_0 - sum_k<n (tau_step_k +
(h_k + h_k+1) / 2 + r_k) T] with K_O' = (1 - a) / T -> K_O as K_O T -> 0: the seed's formula
with the integral by the rectangle rule in r and a gain that saturates at 1 / T. The
estimate at t_k+1 is the mean over [t_k, t_k+1], and as a low-pass of bandwidth K_O it lags
a changing tau_ext by about 1 / K_O.

The pure functions below are the math; `MomentumObserverSystem` is the LeafSystem around them.
"""

import numpy as np
from pydrake.systems.framework import LeafSystem

from ..control.robot_model import abstract_model_value
from ..model.arm import NUM_JOINTS, RobotTerms
from ..model.compiled import all_finite, kernel, read_only, warm_up


@kernel
def generalized_momentum(M: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """p = M(q) qdot."""
    return M @ qdot


@kernel
def momentum_rate_model(g: np.ndarray, CT_qdot: np.ndarray,
                        include_coriolis: bool = True) -> np.ndarray:
    """h = C^T qdot - g: the state-dependent part of pdot, so that pdot = tau + h + tau_ext
    (beta = tau + h). `include_coriolis=False` drops C^T qdot (an ablation: the estimate
    then carries -C^T qdot as a spurious external torque while the arm moves)."""
    if include_coriolis:
        return CT_qdot - g
    return -g


def filter_pole(gain, period: float) -> np.ndarray:
    """a = exp(-K_O T), the pole of the zero-order-hold discretization (per joint)."""
    gain = np.broadcast_to(np.asarray(gain, dtype=float), (NUM_JOINTS,))
    if np.any(gain <= 0.0) or period <= 0.0:
        raise ValueError(f"observer gain and period must be positive, got {gain}, {period}")
    return np.exp(-gain * period)


def torque_over_step(tau_prev: np.ndarray, tau: np.ndarray, sampling: str) -> np.ndarray:
    """The mean measured torque over a step from its samples at both ends: "trapezoid" for
    a continuously varying torque, "zoh" for a zero-order hold refreshed at the sampling
    instants, whose sample at the end of a step is what acted during it (see
    `MomentumObserverSystem`)."""
    if sampling not in ("trapezoid", "zoh"):
        raise ValueError(f"torque sampling must be 'trapezoid' or 'zoh', got {sampling!r}")
    return mean_step_torque(np.asarray(tau_prev, dtype=float), np.asarray(tau, dtype=float),
                            sampling == "zoh")


@kernel
def mean_step_torque(tau_prev, tau, zoh):
    """`torque_over_step` with zoh = (sampling == "zoh")."""
    return tau.copy() if zoh else 0.5 * (tau_prev + tau)


@kernel
def external_torque_over_step(p_prev: np.ndarray, p: np.ndarray, h_prev: np.ndarray,
                              h: np.ndarray, tau_step: np.ndarray,
                              period: float) -> np.ndarray:
    """tau_ext_hat = (p - p_prev) / T - tau_step - (h_prev + h) / 2: the mean external
    torque over the step from the momentum balance (trapezoid rule for h = C^T qdot - g,
    `tau_step` from `torque_over_step`)."""
    return (p - p_prev) / period - tau_step - 0.5 * (h_prev + h)


@kernel
def observer_step(r: np.ndarray, tau_ext_step: np.ndarray, pole: np.ndarray) -> np.ndarray:
    """r_k+1 = a r_k + (1 - a) tau_ext_hat_k with a = `pole` (from `filter_pole`)."""
    return pole * r + (1.0 - pole) * tau_ext_step


@kernel
def wrench_from_joint_torque(J: np.ndarray, tau_ext: np.ndarray,
                             damping: float = 1e-3) -> np.ndarray:
    """W = pinv(J^T) tau_ext, damped: the TCP wrench [m; f] whose joint torque J^T W is
    closest to tau_ext (least squares). Singular values s of J are inverted as
    s / (s^2 + damping^2), so W stays bounded near singular poses; away from them the
    relative error is (damping / s_min)^2. With J = U S V^T that inverse is
    U S (S^2 + damping^2)^-1 V^T = (J J^T + damping^2 I)^-1 J: one 6x6 solve."""
    return np.linalg.solve(J @ J.T + damping ** 2 * np.eye(6), J @ tau_ext)


@kernel
def observer_update(M, qdot, Mdot, C_qdot, g, J, rotor_inertia, tau, memory, r, pole,
                    period, include_coriolis, zoh, wrench_damping):
    """One tick of the observer on arrays: p and h at the new sample (p = (M -
    diag(rotor_inertia)) qdot, C^T qdot = Mdot qdot - C qdot), the estimate r and its TCP
    wrench once a previous sample exists (memory = [p; h; tau; initialized]). Returns
    (estimated, r, wrench, memory) after the tick: `estimated` is false at the first tick
    (r and wrench unset), and the wrench is unset while r is not finite."""
    n = len(qdot)
    p = generalized_momentum(M, qdot) - rotor_inertia * qdot
    h = momentum_rate_model(g, Mdot @ qdot - C_qdot, include_coriolis)
    estimated = memory[-1] > 0.0
    wrench = np.zeros(6)
    if estimated:
        tau_step = mean_step_torque(memory[2 * n:3 * n], tau, zoh)
        r = observer_step(r, external_torque_over_step(memory[:n], p, memory[n:2 * n], h,
                                                       tau_step, period), pole)
        if np.isfinite(r).all():
            wrench = wrench_from_joint_torque(J, r, wrench_damping)
    memory_next = np.empty(3 * n + 1)
    memory_next[:n] = p
    memory_next[n:2 * n] = h
    memory_next[2 * n:3 * n] = tau
    memory_next[-1] = 1.0
    return estimated, r, wrench, memory_next


class MomentumObserverSystem(LeafSystem):
    """Generalized-momentum observer at a fixed rate; see the module docstring for the math.

    .. pydrake_system::

        name: MomentumObserverSystem
        input_ports:
        - robot_terms
        - measured_torque
        output_ports:
        - external_torque
        - external_wrench

    - `robot_terms` (abstract `arm.RobotTerms`): the model at the estimated state, from a
      `robot_model.RobotModel` (the controllers' evaluation of the same tick). With
      `rotor_inertia` the observer's links carry less inertia than that model:
      p = (M - diag(rotor_inertia)) qdot (C, g and J do not depend on it).
    - `measured_torque` (7): the link-side joint torque the plant receives [Nm] (in the
      builder: the saturated actuation).
    - `external_torque` (7): r = tau_ext_hat [Nm], the external joint torque of eq. (1).
    - `external_wrench` (6): [m; f] exerted on the tool at the TCP by the environment, world
      frame: W = pinv(J^T) r with the damped pseudo-inverse of `wrench_from_joint_torque`.
      It is what the controllers' `measured_wrench` input expects.

    Both outputs are discrete state (zero-order hold), advanced every `period` from t = 0.
    The first update only stores p(0), h(0) and tau(0); the first estimate appears at
    t = period. A controller ticking at the same instants sees the previous tick's estimate.

    Timing: keep the plant's output-port sampling on (MultibodyPlantConfig
    use_sampled_output_ports=True, Drake's default). The plant then takes its step at a
    shared instant before every other discrete update, so the state sampled at t_k is always
    the one after the plant's step at t_k. Without it the plant's events at n / 3000 s and
    the observer's at k / 1000 s fall one ulp apart at one instant in three, the sampled
    state jumps by a plant step, and the estimate is about ten times worse.

    `torque_sampling`: "zoh" when `measured_torque` is a zero-order hold refreshed at this
    observer's instants, e.g. the saturated actuation of a controller at the same period on
    rigid joints. The sample at t_k+1 is then the torque that acted over the whole step
    [t_k, t_k+1]. Use "trapezoid" for a torque that varies within the step: a real torque
    sensor, or a 3 kHz flexible-joint torque loop (there, feed the plant's
    `get_net_actuation_output_port()`, the torque its steps actually used).

    Discrete state: `external_torque` (7), `external_wrench` (6), and the memory
    [p_k; h_k; tau_k; initialized] (22).
    """

    def __init__(self, period: float, gain, include_coriolis: bool = True,
                 torque_sampling: str = "zoh", wrench_damping: float = 1e-3,
                 rotor_inertia=None):
        """`gain`: K_O [1/s], a scalar or one per joint. `include_coriolis=False` drops the
        C^T qdot term (ablation). `wrench_damping`: see `wrench_from_joint_torque`.
        `rotor_inertia` (7) [kg m^2]: the reflected rotor inertia that `robot_terms.M`
        carries but the observed links do not (flexible joints: the motors sit behind the
        torque loop); default none."""
        super().__init__()
        self._period = float(period)
        self._pole = filter_pole(gain, self._period)
        self._include_coriolis = include_coriolis
        torque_over_step(np.zeros(NUM_JOINTS), np.zeros(NUM_JOINTS), torque_sampling)
        self._zoh = torque_sampling == "zoh"
        self._wrench_damping = wrench_damping
        n = NUM_JOINTS
        self._rotor_inertia = (np.zeros(n) if rotor_inertia is None
                               else np.asarray(rotor_inertia, dtype=float))
        self._terms_port = self.DeclareAbstractInputPort(
            "robot_terms", abstract_model_value(RobotTerms))
        self._torque_port = self.DeclareVectorInputPort("measured_torque", n)
        self._r_index = self.DeclareDiscreteState(n)
        self._wrench_index = self.DeclareDiscreteState(6)
        self._memory_index = self.DeclareDiscreteState(3 * n + 1)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        self.DeclareStateOutputPort("external_torque", self._r_index)
        self.DeclareStateOutputPort("external_wrench", self._wrench_index)

    @property
    def gain(self) -> np.ndarray:
        """K_O per joint [1/s]."""
        return -np.log(self._pole) / self._period

    @property
    def period(self) -> float:
        return self._period

    # --- The update. ---------------------------------------------------------------------------

    def _update(self, context, discrete_state):
        terms = self._terms_port.Eval(context)
        memory = context.get_discrete_state(self._memory_index).get_value()
        estimated, r, wrench, memory = observer_update(
            terms.M, terms.qdot, terms.Mdot, terms.C_qdot, terms.g, terms.J,
            self._rotor_inertia, self._torque_port.Eval(context), memory,
            context.get_discrete_state(self._r_index).get_value(), self._pole, self._period,
            self._include_coriolis, self._zoh, self._wrench_damping)
        if estimated:
            if not all_finite(r):
                raise FloatingPointError(
                    f"{self.get_name()}: non-finite estimate at t = {context.get_time():.4f}")
            discrete_state.set_value(self._r_index, r)
            discrete_state.set_value(self._wrench_index, wrench)
        discrete_state.set_value(self._memory_index, memory)


@warm_up
def _load_kernels(sample) -> None:
    terms, qdot = sample.terms, sample.qdot
    n = len(qdot)
    observer_update(terms.M, qdot, terms.Mdot, terms.C_qdot, terms.g, terms.J, np.zeros(n),
                    terms.g.copy(), read_only(np.r_[np.zeros(3 * n), 1.0]),
                    read_only(np.zeros(n)),  # (memory and r: its discrete state)
                    np.full(n, 0.9), 1e-3, True, True, 1e-3)
    # The kernels observer_update calls, once from Python too (the tests call them so).
    generalized_momentum(terms.M, qdot)
    momentum_rate_model(terms.g, terms.CT_qdot, True)
    external_torque_over_step(qdot, qdot, qdot, qdot, qdot, 1e-3)
    observer_step(qdot, qdot, np.full(n, 0.9))
    mean_step_torque(qdot, qdot, True)
    wrench_from_joint_torque(terms.J, qdot, 1e-3)
