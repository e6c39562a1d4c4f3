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
        self._body, self._body_row = tool_body_index, int(tool_body_index)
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
        # (Each pybind object fetched once, the wrench summed in place: ~10 % cheaper, the
        # same float operations in the same order.)
        results = self._contact.Eval(context)
        p_WT = self._poses.Eval(context)[self._body_row].multiply(self._p_BT)
        wrench = np.zeros(6)
        torque, force = wrench[:3], wrench[3:]
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            if surface.id_M() in self._geometries:
                sign = 1.0
            elif surface.id_N() in self._geometries:
                sign = -1.0
            else:
                continue
            F = info.F_Ac_W()  # on the body of geometry M, at the centroid C
            torque += sign * F.rotational()
            f_W = sign * F.translational()
            force += f_W
            torque += cross(surface.centroid() - p_WT, f_W)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            if info.bodyB_index() == self._body:  # the force is on body B, at the point
                f_W = info.contact_force()
            elif info.bodyA_index() == self._body:
                f_W = -info.contact_force()
            else:
                continue
            force += f_W
            torque += cross(info.contact_point() - p_WT, f_W)
        output.SetFromVector(wrench)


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
        self._noisy = bool(np.any(self._std > 0.0))
        self._input = self.DeclareVectorInputPort("signal", size)
        self._state = self.DeclareDiscreteState(np.asarray(initial, dtype=float))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)
        self.DeclareStateOutputPort("measurement", self._state)

    def _sample(self, context, discrete_state):
        # (Without noise + 0.0, the value of sample_noise's zeros: -0.0 samples as +0.0.)
        noise = sample_noise(self._std, self._seed, context.get_time(), self._period) \
            if self._noisy else 0.0
        discrete_state.set_value(self._state, self._input.Eval(context) + noise)
