"""Pinocchio's terms (rigid_body_terms, what ArmDynamics.evaluate returns) against Drake's own
exact ones on the same model plant, on every arm, with and without the controllers' model
error: each term to 1e-9 of its size."""

import numpy as np
import pinocchio as pin
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, PrismaticJoint, SpatialInertia,
                                    UnitInertia)

from conftest import ARM, ARMS, ExactModel, random_configuration
from hfic_drake.model.arm import ArmDynamics, TCP_FRAME, add_arm, make_arm_model
from hfic_drake.model.model_error import model_inertias
from hfic_drake.model.rigid_body_terms import pinocchio_model
from hfic_drake.scenario.schema import ControllerModel

RELATIVE = 1e-9
# A model error of every kind: link masses and inertias drawn per link, the tool heavier
# with its centre of mass moved (what the controllers then believe, and Pinocchio must too).
WRONG = ControllerModel(link_error_std=0.1, link_error_seed=3, tool_mass_scale=1.3,
                        tool_com_offset=[0.01, -0.005, 0.02])


def relative_error(actual, expected) -> float:
    expected = np.asarray(expected)
    return np.abs(np.asarray(actual) - expected).max() / np.abs(expected).max()


@pytest.mark.parametrize("model_error", [False, True], ids=["exact", "model_error"])
@pytest.mark.parametrize("arm", ARMS)
def test_terms_equal_drakes(arm, model_error, rng):
    plant, handles = make_arm_model(ARMS[arm], ARM.tool_model, ARM.motor_inertia_scale)
    inertias = model_inertias(plant, handles, WRONG) if model_error else {}
    assert bool(inertias) == model_error
    dynamics = ArmDynamics(plant, inertias)
    exact = ExactModel(dynamics)  # Drake on a context with the same inertias
    worst = {}
    for _ in range(6):
        q = random_configuration(rng, spread_deg=40.0, arm=ARMS[arm])
        qdot = rng.uniform(-3.0, 3.0, 7)
        terms = dynamics.evaluate(q, qdot)
        reference, C = exact.terms(q, qdot)
        for field in ("M", "Mdot", "C", "C_qdot", "g", "p", "R", "J", "Jdot"):
            error = relative_error(getattr(terms, field), getattr(reference, field))
            worst[field] = max(worst.get(field, 0.0), error)
        w = rng.normal(size=7)
        worst["C w"] = max(worst.get("C w", 0.0), relative_error(terms.C @ w, C @ w))
    print(arm, model_error, {k: f"{v:.1e}" for k, v in worst.items()})
    assert max(worst.values()) <= RELATIVE, worst
    # The believed inertias reached Pinocchio: its mass matrix is not the true plant's.
    true_M = ArmDynamics(plant).evaluate(q, qdot).M
    assert (relative_error(terms.M, true_M) > 1e-3) == model_error


def test_the_rotor_inertia_is_pinocchios_armature(dynamics):
    """The reflected rotor inertias, on the mass matrix diagonal in Drake, are the armature."""
    model = pinocchio_model(dynamics.plant, dynamics.create_context(), TCP_FRAME)
    armature = model.armature.copy()
    assert armature.min() > 0.0
    model.armature[:] = 0.0
    M_links = pin.crba(model, model.createData(), np.zeros(7))
    M = dynamics.evaluate(np.zeros(7), np.zeros(7)).M
    np.testing.assert_allclose(np.diag(M) - np.diag(M_links), armature, rtol=1e-12)


def test_the_plants_gravity_is_pinocchios():
    """A plant whose gravity is not Drake's default (on the Moon, tilted): the same g."""
    plant = MultibodyPlant(time_step=0.0)
    add_arm(plant, ARMS["panda"], ARM.tool_model, ARM.motor_inertia_scale)
    plant.mutable_gravity_field().set_gravity_vector([0.3, -0.2, -1.62])
    plant.Finalize()
    dynamics = ArmDynamics(plant)
    context = dynamics.create_context()
    q = np.deg2rad(np.array(ARMS["panda"].q0_deg)) + 0.1
    plant.SetPositions(context, q)
    expected = -plant.CalcGravityGeneralizedForces(context)
    assert relative_error(dynamics.evaluate(q, np.zeros(7)).g, expected) <= RELATIVE


def test_a_joint_it_does_not_translate_is_named():
    plant = MultibodyPlant(time_step=0.0)
    body = plant.AddRigidBody("slider", SpatialInertia(1.0, np.zeros(3),
                                                       UnitInertia.SolidSphere(0.1)))
    plant.AddJoint(PrismaticJoint("rail", plant.world_frame(), body.body_frame(), [1, 0, 0]))
    plant.AddFrame(FixedOffsetFrame("tip", body.body_frame(), RigidTransform()))
    plant.Finalize()
    with pytest.raises(ValueError, match="joint rail: type prismatic"):
        pinocchio_model(plant, plant.CreateDefaultContext(), "tip")
