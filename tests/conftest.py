"""Shared fixtures: the controllers' arm model and seeded random states."""

import numpy as np
import pytest

from hfic_drake.arm import ArmDynamics, make_arm_model
from hfic_drake.scenario import Robot

ARM = Robot()


@pytest.fixture(scope="session")
def dynamics() -> ArmDynamics:
    plant, _ = make_arm_model(ARM.arm_model, ARM.tool_model, ARM.motor_inertia_scale)
    return ArmDynamics(plant)


@pytest.fixture
def rng():
    return np.random.default_rng(20230413)


def coriolis_of(dynamics: ArmDynamics, terms):
    """w -> C(q, qdot) w at the state of `terms` (what the hybrid controller passes its law)."""
    context = dynamics.create_context()
    dynamics.plant.SetPositions(context, terms.q)
    return lambda w: dynamics.coriolis_product(context, terms.qdot, w)


def random_configuration(rng, spread_deg: float = 25.0) -> np.ndarray:
    """A random configuration around the default polishing pose (well inside the limits)."""
    return np.deg2rad(np.array(ARM.q0_deg) + rng.uniform(-spread_deg, spread_deg, 7))
