"""The controllers' rigid-body terms of eq. (1) by Pinocchio, on a copy of the Drake model plant.

The simulated plant and the controllers' model stay Drake's (`arm.make_arm_model`); this
module translates that model plant, with the inertias of one of its contexts (the
controllers' model error included), joint by joint into a Pinocchio model once, before the
run. Per tick, Pinocchio's recursive algorithms then give every term with a handful of
calls, Mdot and Jdot exactly (Drake gives neither: they were finite differences of mass
matrices and Jacobians at four displaced states), and the whole Christoffel matrix C, so
that C w for any w is a matrix product (`benchmarks/bench_floor.py` prints both costs;
`tests/test_rigid_body_terms.py` checks every term against Drake's to 1e-9 relative).

Conventions translated here: Drake's spatial velocity is [omega; v], Pinocchio's [v; omega];
Pinocchio's mass matrix is the upper triangle only; Drake's reflected rotor inertia is
Pinocchio's armature. Pinocchio's C is the Christoffel one, C(q, qdot) w = C(q, w) qdot, so
Mdot = C + C^T.
"""

import numpy as np
import pinocchio as pin
from pydrake.multibody.plant import MultibodyPlant

from .compiled import kernel


def _se3(X) -> pin.SE3:
    return pin.SE3(X.rotation().matrix(), X.translation())


def reflected_inertia(plant: MultibodyPlant, context=None) -> np.ndarray:
    """Per velocity, the reflected rotor inertia of its actuator (rotor inertia times gear
    ratio squared) that the plant adds to the mass matrix diagonal [kg m^2]: `context`'s,
    or the plant's defaults."""
    inertia = np.zeros(plant.num_velocities())
    for i in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(i)
        inertia[actuator.joint().velocity_start()] = (
            actuator.default_reflected_inertia() if context is None
            else actuator.calc_reflected_inertia(context))
    return inertia


def pinocchio_model(plant: MultibodyPlant, context, frame_name: str) -> pin.Model:
    """The tree of `plant` (revolute and weld joints) as a Pinocchio model with the spatial
    inertias and reflected rotor inertias (as armature) of `context`, the plant's gravity,
    and the frame `frame_name`; its q and v are the plant's, in the same order."""
    model = pin.Model()
    model.gravity.linear = plant.gravity_field().gravity_vector()
    # Drake body -> (Pinocchio joint, pose of the body frame in that joint's frame).
    where = {plant.world_body().index(): (0, pin.SE3.Identity())}
    pending = [plant.get_joint(i) for i in plant.GetJointIndices()]
    while pending:
        ready = [j for j in pending if j.parent_body().index() in where]
        if not ready:
            raise ValueError(f"{plant}: joints {[j.name() for j in pending]} do not reach "
                             "the world")
        for joint in ready:
            pending.remove(joint)
            pin_parent, X_JP = where[joint.parent_body().index()]
            X_JF = X_JP * _se3(joint.frame_on_parent().GetFixedPoseInBodyFrame())
            X_MB = _se3(joint.frame_on_child().GetFixedPoseInBodyFrame().inverse())
            if joint.type_name() == "revolute":
                if joint.position_start() != model.nq:
                    raise ValueError(f"joint {joint.name()}: position index "
                                     f"{joint.position_start()} is not the next one")
                pin_joint = model.addJoint(pin_parent, pin.JointModelRevoluteUnaligned(
                    joint.revolute_axis()), X_JF, joint.name())
                where[joint.child_body().index()] = (pin_joint, X_MB)
            elif joint.type_name() == "weld":
                where[joint.child_body().index()] = (pin_parent,
                                                     X_JF * _se3(joint.X_FM()) * X_MB)
            else:
                raise ValueError(f"joint {joint.name()}: type {joint.type_name()} is not "
                                 "translated (revolute and weld joints only)")
    for index, (pin_joint, X_JB) in where.items():
        if pin_joint == 0:
            continue  # the world and what is welded to it do not move
        S = plant.get_body(index).CalcSpatialInertiaInBodyFrame(context)
        com = S.get_com()
        central = S.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
        model.appendBodyToJoint(pin_joint, pin.Inertia(S.get_mass(), com, central), X_JB)
    frame = plant.GetFrameByName(frame_name)
    pin_joint, X_JB = where[frame.body().index()]
    model.addFrame(pin.Frame(frame_name, pin_joint,
                             X_JB * _se3(frame.GetFixedPoseInBodyFrame()),
                             pin.FrameType.OP_FRAME))
    model.armature = reflected_inertia(plant, context)
    if model.nq != plant.num_positions() or model.nv != plant.num_velocities():
        raise ValueError(f"{plant}: translated {model.nq} positions of "
                         f"{plant.num_positions()}")
    return model


@kernel
def drake_conventions(M_upper, C_pin, g_pin, J_pin, Jdot_pin, qdot, M, Mdot, C, C_qdot, g, J,
                      Jdot):
    """Pinocchio's results in the conventions of `arm.RobotTerms`, written into its arrays
    M, Mdot, C, C_qdot, g, J, Jdot (copied out of Pinocchio's Data): M from its upper
    triangle, Mdot = C + C^T, C qdot, and J, Jdot with the rows of the twist [v; omega]
    reordered to Drake's [omega; v]."""
    n = M_upper.shape[0]
    M[:] = M_upper
    for i in range(n):
        for j in range(i):
            M[i, j] = M_upper[j, i]
    J[:3], J[3:] = J_pin[3:], J_pin[:3]
    Jdot[:3], Jdot[3:] = Jdot_pin[3:], Jdot_pin[:3]
    Mdot[:] = C_pin + C_pin.T
    C[:] = C_pin
    C_qdot[:] = C_pin @ qdot
    g[:] = g_pin


class RigidBodyTerms:
    """Per tick: M, C, g, the pose, J and Jdot of one frame at (q, qdot), Pinocchio's.

    Holds one Pinocchio `Data` as scratch: `evaluate_into` copies every result out, so
    nothing of a call survives into the next (an instance serves one thread at a time)."""

    def __init__(self, plant: MultibodyPlant, context, frame_name: str):
        self.model = pinocchio_model(plant, context, frame_name)
        self._data = self.model.createData()
        self._frame = self.model.getFrameId(frame_name)

    def evaluate_into(self, out, q: np.ndarray, qdot: np.ndarray) -> None:
        """M, Mdot, C, C qdot, g, p, R, J, Jdot at (q, qdot) into the arrays of `out` (an
        `arm.RobotTerms`, its fields of those names): J and Jdot map qdot to the frame's
        spatial velocity [omega; v] at its origin in world axes (Drake's order) and its time
        derivative."""
        model, data, frame = self.model, self._data, self._frame
        M_upper = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, qdot)
        g = pin.computeGeneralizedGravity(model, data, q)
        pin.computeJointJacobiansTimeVariation(model, data, q, qdot)
        X = pin.updateFramePlacement(model, data, frame)
        J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        Jdot = pin.getFrameJacobianTimeVariation(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        drake_conventions(M_upper, C, g, J, Jdot, qdot, out.M, out.Mdot, out.C, out.C_qdot,
                          out.g, out.J, out.Jdot)
        out.p[:] = X.translation
        out.R[:] = X.rotation
