"""The arm entries of the schema (scenario.Lwr4Plus, scenario.Panda): the Panda's model file
against the published figures it was written from, and the LWR entry as it was before arms
became data (every stored result depends on it).

Published figures, typed here from their sources (not read from the model file):
- Franka's FCI documentation, "Robot and interface specifications"
  (frankaemika.github.io/docs/control_parameters.html): the modified Denavit-Hartenberg
  parameters (Craig's convention) and the "Limits for Panda" table.
- Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, RA-L 4(4) 2019, supplementary Tables VIII
  and IX (as the authors list them in marcocognetti/FrankaEmikaPandaDynModel): link masses
  and centres of mass in the DH link frames.
"""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from conftest import TOOL_URL, new_plant
from hfic_drake.cli import main
from hfic_drake.model.arm import TOOL_BODY, joint_limits, make_arm_model
from hfic_drake.scenario import schema as sc
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario
from hfic_drake.systems.torque_loop import drive_parameters_from_model

# Franka DH: (a [m], d [m], alpha [rad]) of joints 1-7, then the flange's d.
DH = [(0.0, 0.333, 0.0), (0.0, 0.0, -np.pi / 2), (0.0, 0.316, np.pi / 2),
      (0.0825, 0.0, np.pi / 2), (-0.0825, 0.384, -np.pi / 2), (0.0, 0.0, np.pi / 2),
      (0.088, 0.0, np.pi / 2)]
FLANGE_D = 0.107
# "Limits for Panda": q_min, q_max [rad], qdot_max [rad/s], tau_j_max [Nm].
Q_MIN = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
Q_MAX = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
QDOT_MAX = [2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100]
TAU_MAX = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
# Gaz et al. 2019: masses [kg] and centres of mass [m] in link frame i of links 1-7 (the z of
# link 1's is not identifiable; the authors' file gives 0).
MASSES = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]
COMS = [[3.875e-03, 2.081e-03, 0.0], [-3.141e-03, -2.872e-02, 3.495e-03],
        [2.7518e-02, 3.9252e-02, -6.6502e-02], [-5.317e-02, 1.04419e-01, 2.7454e-02],
        [-1.1953e-02, 4.1065e-02, -3.8437e-02], [6.0149e-02, -1.4117e-02, -1.0517e-02],
        [1.0517e-02, -4.252e-03, 6.1597e-02]]
DATASHEET_MASS = 18.0  # [kg] the arm's weight, approx. (its base, link 0, is the remainder)


def _dh_flange(q) -> RigidTransform:
    """The flange pose by Craig's product RotX(alpha) TransX(a) RotZ(theta) TransZ(d)."""
    X = RigidTransform()
    for (a, d, alpha), theta in zip(DH, q):
        X = X @ RigidTransform(RotationMatrix.MakeXRotation(alpha), [a, 0.0, 0.0]) \
            @ RigidTransform(RotationMatrix.MakeZRotation(theta), [0.0, 0.0, d])
    return X @ RigidTransform([0.0, 0.0, FLANGE_D])


@pytest.fixture(scope="module")
def panda():
    """The Panda model alone, parsed strictly (a parser warning is an error)."""
    _, plant, _, parser = new_plant()
    (instance,) = parser.AddModels(url=sc.Panda().model)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("panda_link0", instance))
    plant.Finalize()
    return plant, instance


def test_the_panda_masses_and_centres_of_mass_are_gaz_et_al(panda):
    plant, instance = panda
    links = [plant.GetBodyByName(f"panda_link{i}", instance) for i in range(1, 8)]
    assert [b.default_mass() for b in links] == MASSES
    assert sum(b.default_mass() for b in links) == pytest.approx(16.062132, abs=1e-9)
    total = sum(plant.get_body(b).default_mass() for b in plant.GetBodyIndices(instance))
    assert total == pytest.approx(DATASHEET_MASS, abs=1e-9)
    for body, com in zip(links, COMS):
        assert np.allclose(body.default_com(), com, atol=1e-12), body.name()
        assert body.default_spatial_inertia().IsPhysicallyValid()


def test_the_panda_limits_are_frankas(panda):
    plant, _ = panda
    limits = joint_limits(plant)
    assert limits["position_lower"].tolist() == Q_MIN
    assert limits["position_upper"].tolist() == Q_MAX
    assert limits["velocity"].tolist() == QDOT_MAX
    assert limits["torque"].tolist() == TAU_MAX


def test_the_panda_flange_follows_frankas_dh_table(panda, rng):
    """At q = 0 the flange is at (0.088, 0, 0.926) m = (a7, 0, d1 + d3 + d5 - d_flange),
    pointing down; and at random joint angles it is where Franka's DH product puts it."""
    plant, instance = panda
    context = plant.CreateDefaultContext()
    flange = plant.GetFrameByName(sc.Panda().flange_frame, instance)
    X = flange.CalcPoseInWorld(context)
    assert np.allclose(X.translation(), [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-12)
    assert np.allclose(X.rotation().matrix(), np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    for _ in range(20):
        q = rng.uniform(Q_MIN, Q_MAX)
        plant.SetPositions(context, instance, q)
        X, expected = flange.CalcPoseInWorld(context), _dh_flange(q)
        assert np.allclose(X.translation(), expected.translation(), atol=1e-12)
        assert np.allclose(X.rotation().matrix(), expected.rotation().matrix(), atol=1e-12)


def test_the_tool_mounts_on_each_flange_by_its_entry():
    """The LWR's tool is welded to its flange exactly (no rotation at all: the stored results
    stay bit for bit); the Panda's turned half a turn about the flange axis."""
    for arm, R in ((sc.Lwr4Plus(), np.eye(3)), (sc.Panda(), np.diag([-1.0, -1.0, 1.0]))):
        plant, handles = make_arm_model(arm, TOOL_URL, 0.0)
        context = plant.CreateDefaultContext()
        X = plant.CalcRelativeTransform(context, plant.GetFrameByName(arm.flange_frame),
                                        plant.GetFrameByName(TOOL_BODY))
        assert np.array_equal(X.translation(), np.zeros(3))
        if isinstance(arm, sc.Lwr4Plus):
            assert np.array_equal(X.rotation().matrix(), R)
        else:
            assert np.allclose(X.rotation().matrix(), R, atol=1e-15)


def test_the_lwr_entry_is_the_arm_of_every_stored_result():
    """The default arm and what it holds, as they were spread through the schema before."""
    scenario = sc.Scenario()
    arm = scenario.robot.arm
    assert isinstance(arm, sc.Lwr4Plus)
    assert (arm.model, arm.base_frame, arm.flange_frame, arm.tool_mount_deg) == (
        "package://hfic_drake/kuka_lwr4plus.sdf", "lwr_link_0", "lwr_flange", 0.0)
    assert arm.q0_deg == [0.0, -30.0, 0.0, 90.0, 0.0, -60.0, 0.0]
    assert arm.nullspace_joint == 3
    assert scenario.torque_loop is None
    assert sc.torque_loop_of(scenario) == sc.FlexibleJoint()
    assert sc.torque_loop_of(scenario).drive == drive_parameters_from_model(arm.model)


def test_the_panda_entry_loads_and_runs_ideal():
    """The Panda on the default scenario: q0 inside its limits, J_bar regular at q0 with its
    null-space joint, its own torque loop (ideal) unless the scenario sets one."""
    scenario = load_scenario(None, "robot: {arm: !Panda {}}")
    assert sc.torque_loop_of(scenario) == sc.IdealTorque()
    assert sc.torque_loop_of(load_scenario(None, "robot: {arm: !Panda {}}\n"
                                                 "torque_loop: !FlexibleJoint {}")) \
        == sc.FlexibleJoint()


@pytest.mark.parametrize("name", ["exp1_figure_eight_flat", "exp3_cylinder_fast"])
def test_the_panda_experiments_run_the_lwrs_variants(name, tmp_path, capsys):
    """diagrams/panda/: the LWR file's variants, path and force, on the Panda; `hfic compare`
    takes the arm from the file."""
    lwr = load_scenario(diagrams_dir() / f"{name}.yaml")
    panda = load_scenario(diagrams_dir() / "panda" / f"{name}.yaml")
    assert isinstance(panda.robot.arm, sc.Panda)
    assert set(panda.variants) == set(lwr.variants)
    assert (panda.path, panda.desired_force, panda.duration) == \
        (lwr.path, lwr.desired_force, lwr.duration)
    code = main(["compare", str(diagrams_dir() / "panda" / f"{name}.yaml"), "--variants",
                 "hybrid", "--duration", "0.05", "--out", str(tmp_path), "--workers", "0"])
    assert code == 0
    assert f"{name} on the Panda: path phase" in capsys.readouterr().out
