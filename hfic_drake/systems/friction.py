"""Link-side joint friction of the simulated arm (scenario `robot.joint_friction`).

Both parts live in the plant, solved implicitly inside its discrete step, so they cost no
Python callback:

- viscous friction is the joint's damping (`RevoluteJoint` damping, implicit in every Drake
  discrete solver);
- Coulomb friction is one extra actuator per joint, PD-controlled with no stiffness, a large
  damping toward zero velocity and the Coulomb torque as its effort limit. SAP solves a
  PD-controlled actuator as a constraint whose torque is clamped to the effort limit, within
  the step: below the Coulomb torque the joint sticks (its velocity stays at the creep
  `COULOMB_DAMPING` and SAP's near-rigid regularization allow, about 1e-4 rad/s), above it the
  joint slides with the Coulomb torque opposing the motion. That is stiction without a
  velocity threshold or a system of our own. It needs a SAP-family discrete approximation
  (`scenario.SAP_APPROXIMATIONS`, validated).

The controllers and the observer know nothing of it: their model plant has no friction, the
motors' actuation (the torque loop's link torque, which the observer reads) excludes it, so
the observer sees it as an external torque. The torque loop's `friction_compensation`
removes its own motor-side viscous friction (`FlexibleJointParameters.motor_friction`) only.
"""

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, PdControllerGains

from ..scenario.schema import JointFriction

# [Nm s/rad] the Coulomb actuators' damping toward zero velocity: far above any joint's
# inertia over the plant step, so SAP's near-rigid regularization decides the creep.
COULOMB_DAMPING = 1e6
FRICTION_ACTUATOR = "{}_coulomb_friction"  # the actuator's name, from its joint's


def add_joint_friction(plant: MultibodyPlant, instance, friction: JointFriction) -> bool:
    """Before Finalize: the viscous friction added to each joint's damping, and a Coulomb
    actuator on each joint with a non-zero Coulomb torque; returns whether any was added.
    The joints are the instance's actuated ones, in actuator order (A1 ... A7)."""
    coulomb, viscous = friction.torques()
    actuators = map(plant.get_joint_actuator, map(JointActuatorIndex, range(
        plant.num_actuators())))  # (per-instance index lists need Finalize)
    joints = [a.joint() for a in actuators if a.model_instance() == instance]
    for joint, c, d in zip(joints, coulomb, viscous):
        if d > 0.0:
            joint.set_default_damping(joint.default_damping() + d)
        if c > 0.0:
            actuator = plant.AddJointActuator(FRICTION_ACTUATOR.format(joint.name()), joint,
                                              effort_limit=c)
            actuator.set_controller_gains(PdControllerGains(p=0.0, d=COULOMB_DAMPING))
    return bool(np.any(coulomb > 0.0))


def motor_selection(plant: MultibodyPlant, instance) -> np.ndarray:
    """After Finalize: (instance actuators, motors) 0/1 matrix placing the motors' torques
    into the instance's actuation vector (the Coulomb actuators get zero feed-forward);
    its transpose picks the motors' entries out of a per-actuator output."""
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(instance)]
    motors = [k for k, a in enumerate(actuators) if not a.has_controller()]
    S = np.zeros((len(actuators), len(motors)))
    S[motors, range(len(motors))] = 1.0
    return S
