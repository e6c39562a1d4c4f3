"""A wrist force/torque sensor between the flange and the tool, with the tool's own gravity
and inertia compensated, as on a real arm with a known tool.

The plant's joint reaction force at the weld flange -> tool is the spatial force F_J that the
flange exerts on the tool (Drake: F_CJc_Jc, on the child body C = tool at the weld's child
frame Jc, expressed in Jc). Newton-Euler for the rigid tool B, about its centre of mass Bcm,
world frame, with the environment's wrench F_E the unknown:

    f_J + m g + f_E                          = m a_Bcm,
    n_J + p_BcmJc x f_J + n_E@Bcm            = I_Bcm alpha + omega x I_Bcm omega,
    a_Bcm = a_Bo + alpha x p_BoBcm + omega x (omega x p_BoBcm),

so f_E = m (a_Bcm - g) - f_J and n_E@Bcm = I alpha + omega x I omega - n_J - p_BcmJc x f_J,
then shifted to the TCP: n_E@T = n_E@Bcm + p_TBcm x f_E. `tool_external_wrench` is that
math; `WristForceTorqueSensor` is the LeafSystem around it.

Timing: the output is discrete state, sampled every `period` from t = 0 (zero-order hold).
With sampled output ports (MultibodyPlantConfig.use_sampled_output_ports, Drake's default)
the plant's step at a shared instant runs before the other discrete updates, so a sample
holds the reaction and acceleration of the step just taken (and the poses and velocities it
reached); without port sampling they are those of the step about to be taken. At rest the
reading matches the plant's contact results to ~1e-4 (tests/test_ft_sensor.py); a system
updated at the same instants reads the previous sample, so the reading lags the
direct-feedthrough ContactWrenchSensor by one period.

Imperfections, both off by default: additive white Gaussian noise of standard deviation
`noise_std` per component ([m; f], Nm and N), then a first-order low-pass of cut-off
`cutoff_hz`, y_k+1 = y_k + (1 - exp(-2 pi f_c T)) (u_k - y_k) (exact for a held input; the
first sample initializes y). Determinism: the noise of the sample at time t is drawn from
`numpy.random.default_rng([seed, k])` with k = round(t / period), a pure function of the seed
and the sample index -- identical in every run, in cloned contexts and in any evaluation
order, and no random state is kept in the system.
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialAcceleration, SpatialForce, SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem

from ..control.laws import lowpass_gain
from ..model.arm import TCP_FRAME, TOOL_BODY
from .sensors import sample_noise


def tool_external_wrench(R_WB: np.ndarray, p_WBo: np.ndarray, F_J_Jc: np.ndarray,
                         X_BJc: RigidTransform, w_WB: np.ndarray, alpha_WB: np.ndarray,
                         a_WBo: np.ndarray, mass: float, p_BoBcm_B: np.ndarray,
                         I_Bcm_B: np.ndarray, gravity_W: np.ndarray,
                         p_BoT_B: np.ndarray) -> np.ndarray:
    """[m; f] the environment exerts on the tool B, at the TCP T, world frame, from the
    joint reaction F_J_Jc = [n; f] (on B at Jc, expressed in Jc) and B's motion: its pose
    (R_WB, p_WBo), angular velocity w_WB, and spatial acceleration (alpha_WB, a_WBo) of Bo,
    all in world. Inertia: mass, p_BoBcm_B and the rotational inertia I_Bcm_B about Bcm."""
    R_WJc = R_WB @ X_BJc.rotation().matrix()
    n_J = R_WJc @ F_J_Jc[:3]
    f_J = R_WJc @ F_J_Jc[3:]
    p_WJc = p_WBo + R_WB @ X_BJc.translation()
    p_BoBcm = R_WB @ p_BoBcm_B
    p_WBcm = p_WBo + p_BoBcm
    I_W = R_WB @ I_Bcm_B @ R_WB.T
    a_Bcm = a_WBo + np.cross(alpha_WB, p_BoBcm) + np.cross(w_WB, np.cross(w_WB, p_BoBcm))
    f_E = mass * (a_Bcm - gravity_W) - f_J
    n_E_cm = (I_W @ alpha_WB + np.cross(w_WB, I_W @ w_WB) - n_J
              - np.cross(p_WJc - p_WBcm, f_J))
    p_WT = p_WBo + R_WB @ p_BoT_B
    n_E_T = n_E_cm + np.cross(p_WBcm - p_WT, f_E)
    return np.concatenate([n_E_T, f_E])


class WristForceTorqueSensor(LeafSystem):
    """The wrench on the tool at the TCP from the flange joint's reaction (the module docstring
    has the math and the timing).

    .. pydrake_system::

        name: WristForceTorqueSensor
        input_ports:
        - reaction_forces
        - body_poses
        - body_spatial_velocities
        - body_spatial_accelerations
        output_ports:
        - wrench

    - `reaction_forces`: the plant's `get_reaction_forces_output_port()`.
    - `body_poses`, `body_spatial_velocities`, `body_spatial_accelerations`: the plant's
      `get_body_poses_output_port()`, `get_body_spatial_velocities_output_port()`,
      `get_body_spatial_accelerations_output_port()`.
    - `wrench` (6): [m; f] exerted on the tool by the environment, at the TCP, world frame (the
      convention of sensors.ContactWrenchSensor and of the controllers' `measured_wrench`).
    """

    def __init__(self, plant: MultibodyPlant, period: float, noise_std=0.0,
                 cutoff_hz: float | None = None, seed: int = 0, tool_body: str = TOOL_BODY,
                 tcp_frame: str = TCP_FRAME):
        """`plant`: the finalized simulated plant (only read here, for the tool's joint,
        inertia, TCP offset and gravity). `noise_std`: scalar or six values for [m; f].
        `cutoff_hz`: None (or inf) for no filter."""
        super().__init__()
        body = plant.GetBodyByName(tool_body)
        joints = [plant.get_joint(j) for j in plant.GetJointIndices()
                  if plant.get_joint(j).child_body().index() == body.index()]
        if len(joints) != 1:
            raise ValueError(f"{tool_body}: expected one joint with the tool as child body, "
                             f"got {[j.name() for j in joints]}")
        self._joint_index = int(joints[0].index())
        self._body_index = int(body.index())
        self._X_BJc = joints[0].frame_on_child().GetFixedPoseInBodyFrame()
        M_BBo_B = body.default_spatial_inertia()
        self._mass = M_BBo_B.get_mass()
        self._p_BoBcm_B = M_BBo_B.get_com()
        self._I_Bcm_B = M_BBo_B.Shift(self._p_BoBcm_B).CalcRotationalInertia().CopyToFullMatrix3()
        self._p_BoT_B = plant.GetFrameByName(tcp_frame).GetFixedPoseInBodyFrame().translation()
        self._gravity_W = np.array(plant.gravity_field().gravity_vector())
        self._period = float(period)
        self._noise_std = np.broadcast_to(np.asarray(noise_std, dtype=float), (6,)).copy()
        if np.any(self._noise_std < 0.0):
            raise ValueError(f"noise_std must be >= 0, got {noise_std}")
        if cutoff_hz is None or np.isinf(cutoff_hz):
            self._alpha = 1.0
        elif cutoff_hz > 0.0:
            self._alpha = lowpass_gain(cutoff_hz, self._period)
        else:
            raise ValueError(f"cutoff_hz must be positive (or None), got {cutoff_hz}")
        if int(seed) < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        self._seed = int(seed)

        self._reactions = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()]))
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self._accelerations = self.DeclareAbstractInputPort(
            "body_spatial_accelerations", AbstractValue.Make([SpatialAcceleration()]))
        self._wrench_index = self.DeclareDiscreteState(6)
        self._initialized_index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        self.DeclareStateOutputPort("wrench", self._wrench_index)

    @staticmethod
    def AddToBuilder(builder, plant: MultibodyPlant, period: float, name: str = "wrist_ft_sensor",
                     **kwargs) -> "WristForceTorqueSensor":
        """Adds a sensor on `plant` (already in `builder`; `kwargs` as for the constructor)
        under `name`, with its four inputs connected to the plant's output ports."""
        sensor = builder.AddNamedSystem(name, WristForceTorqueSensor(plant, period, **kwargs))
        for port, plant_port in [
                ("reaction_forces", plant.get_reaction_forces_output_port()),
                ("body_poses", plant.get_body_poses_output_port()),
                ("body_spatial_velocities", plant.get_body_spatial_velocities_output_port()),
                ("body_spatial_accelerations",
                 plant.get_body_spatial_accelerations_output_port())]:
            builder.Connect(plant_port, sensor.GetInputPort(port))
        return sensor

    def compensated_wrench(self, context) -> np.ndarray:
        """The noise-free, unfiltered external wrench from the current inputs."""
        F_J = self._reactions.Eval(context)[self._joint_index]
        X_WB = self._poses.Eval(context)[self._body_index]
        V_WB = self._velocities.Eval(context)[self._body_index]
        A_WB = self._accelerations.Eval(context)[self._body_index]
        return tool_external_wrench(
            X_WB.rotation().matrix(), X_WB.translation(), F_J.get_coeffs(), self._X_BJc,
            V_WB.rotational(), A_WB.rotational(), A_WB.translational(), self._mass,
            self._p_BoBcm_B, self._I_Bcm_B, self._gravity_W, self._p_BoT_B)

    def _update(self, context, discrete_state):
        u = self.compensated_wrench(context) + sample_noise(
            self._noise_std, self._seed, context.get_time(), self._period)
        if context.get_discrete_state(self._initialized_index).get_value()[0] > 0.0:
            y = context.get_discrete_state(self._wrench_index).get_value()
            u = y + self._alpha * (u - y)
        discrete_state.set_value(self._wrench_index, u)
        discrete_state.set_value(self._initialized_index, [1.0])
