"""Sensors: the ground-truth contact wrench, and the 1 kHz sampling of joint signals."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem

from ..control.callbacks import weak
from ..model.surfaces import cross


class ContactWrenchSensor(LeafSystem):
    """The true contact wrench on the tool at the TCP, from the plant's contact results.

    .. pydrake_system::

        name: ContactWrenchSensor
        input_ports:
        - contact_results
        - body_poses
        output_ports:
        - wrench

    - `contact_results`: the plant's ContactResults.
    - `body_poses`: the plant's body poses (to find the TCP).
    - `wrench` (6): [m; f], the total contact spatial force exerted on the tool by everything
      it touches, shifted to the TCP and expressed in the world frame.
    """

    def __init__(self, tool_body_index, tool_geometry_ids, X_BT: RigidTransform):
        """`tool_geometry_ids`: the tool's collision geometries (hydroelastic contacts are
        reported per geometry); `X_BT`: the TCP in the tool body frame."""
        super().__init__()
        self._body = tool_body_index
        self._geometries = set(tool_geometry_ids)
        self._p_BT = X_BT.translation()
        self._contact = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        # A function of the inputs only: with the default (every source, time included) it
        # was recomputed after every time step and again after the plant's step.
        self.DeclareVectorOutputPort(
            "wrench", BasicVector(6), weak(self._calc),
            prerequisites_of_calc={self.input_port_ticket(self._contact.get_index()),
                                   self.input_port_ticket(self._poses.get_index())})

    def _calc(self, context, output):
        results = self._contact.Eval(context)
        X_WB = self._poses.Eval(context)[int(self._body)]
        p_WT = X_WB.multiply(self._p_BT)
        torque, force = np.zeros(3), np.zeros(3)

        def add(f_W, p_WC):
            nonlocal torque, force
            force = force + f_W
            torque = torque + cross(p_WC - p_WT, f_W)

        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            F = info.F_Ac_W()  # on the body of geometry M, at the centroid C
            if surface.id_M() in self._geometries:
                sign = 1.0
            elif surface.id_N() in self._geometries:
                sign = -1.0
            else:
                continue
            torque = torque + sign * F.rotational()
            add(sign * F.translational(), surface.centroid())
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            f = info.contact_force()  # on body B, at the contact point
            if info.bodyB_index() == self._body:
                add(f, info.contact_point())
            elif info.bodyA_index() == self._body:
                add(-f, info.contact_point())
        output.SetFromVector(np.concatenate([torque, force]))


def sample_noise(std: np.ndarray, seed: int, time: float, period: float) -> np.ndarray:
    """White Gaussian noise of the sample at `time`, drawn from
    `numpy.random.default_rng([seed, round(time / period)])`: a pure function of the seed and
    the tick, so runs repeat exactly and cloned contexts never share a generator."""
    if not np.any(std > 0.0):
        return np.zeros_like(std)
    return std * np.random.default_rng([seed, int(round(time / period))]).standard_normal(
        len(std))


class SampledSensor(LeafSystem):
    """Samples a vector signal at the controller rate, adds seeded white noise, and holds it:
    a system ticking at the same instants reads the previous sample, so the sensor adds one
    tick of measurement delay (the controller's view on the robot).

    .. pydrake_system::

        name: SampledSensor
        input_ports:
        - signal
        output_ports:
        - measurement

    - `signal` (n): the true signal.
    - `measurement` (n): its last sample plus noise, held between samples.
    """

    def __init__(self, size: int, period: float, noise_std, seed: int, initial):
        """`initial`: the reading before the first sample (the signal's initial value, so
        that systems initialized from it at t = 0 see the true start)."""
        super().__init__()
        self._std = np.broadcast_to(np.asarray(noise_std, dtype=float), (size,)).copy()
        self._seed, self._period = int(seed), period
        self._input = self.DeclareVectorInputPort("signal", size)
        self._state = self.DeclareDiscreteState(np.asarray(initial, dtype=float))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)
        self.DeclareStateOutputPort("measurement", self._state)

    def _sample(self, context, discrete_state):
        noise = sample_noise(self._std, self._seed, context.get_time(), self._period)
        discrete_state.set_value(self._state, self._input.Eval(context) + noise)
