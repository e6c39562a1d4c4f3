"""The imperfections of the realistic robot (scenario.py's controller_model, robot.joint_friction,
sensing.command_delay_ticks / force_bias): each is validated, off by default, acts, and acts
on whom it should (the plant or the controllers); the published-figures preset loads; a
random sweep draws over their dotted paths."""

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from hfic_drake.cli import main
from hfic_drake.runs.executor import dask_client
from hfic_drake.runs.sweep import SweepResult, load_sweep, run_sweep
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.scenario.schema import JointFriction
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import simulate
from hfic_drake.studies import budget, catalog
from hfic_drake.systems.friction import add_joint_friction

FLAT = diagrams_dir() / "approach_flat.yaml"
PRESET = diagrams_dir() / "imperfections" / "lwr_published.yaml"


def ideal(sensing: str = "") -> str:
    """The text of the ideal setting (ideal torques, the true force, no delay), with more
    `sensing` fields."""
    return ("torque_loop: !IdealTorque {}\nsensing: {force_source: !GroundTruth {}, "
            f"measurement_delay: false{', ' + sensing if sensing else ''}}}\n")

# A bad value of every new field -> the text its exit-2 message must contain.
BAD = {
    "controller_model: {link_mass_scale: 0.0}": "'controller_model.link_mass_scale' = 0.0",
    "controller_model: {link_inertia_scale: 11.0}":
        "'controller_model.link_inertia_scale' = 11.0 is out of range; allowed (0.0, 10.0]",
    "controller_model: {link_error_std: 0.5}": "'controller_model.link_error_std' = 0.5",
    "controller_model: {link_error_seed: -1}": "'controller_model.link_error_seed' = -1",
    "controller_model: {tool_com_offset: [0.0, 0.01]}":
        "'controller_model.tool_com_offset' needs 3 coordinates",
    "controller_model: {tool_com_offset: [0.0, 0.0, 0.3]}":
        "'controller_model.tool_com_offset[2]' = 0.3",
    "controller_model: {surface_offset: 0.06}": "'controller_model.surface_offset' = 0.06",
    "controller_model: {surface_tilt_deg: -12.0}":
        "'controller_model.surface_tilt_deg' = -12.0",
    "robot: {joint_friction: {coulomb: [1.0, 1.0]}}":
        "'robot.joint_friction.coulomb' needs 7 joint values",
    "robot: {joint_friction: {coulomb: [0, 0, -1, 0, 0, 0, 0]}}":
        "'robot.joint_friction.coulomb[2]' = -1.0",
    "robot: {joint_friction: {viscous: [0, 0, 0, 0, 0, 0, 60]}}":
        "'robot.joint_friction.viscous[6]' = 60.0",
    "robot: {joint_friction: {scale: -0.5}}": "'robot.joint_friction.scale' = -0.5",
    "robot: {joint_friction: {coulomb: [1, 1, 1, 1, 1, 1, 1]}}\n"
    "plant_config: {discrete_contact_approximation: tamsi}":
        "'robot.joint_friction.coulomb' needs a SAP solver",
    "sensing: {command_delay_ticks: -1}": "'sensing.command_delay_ticks' = -1",
    "sensing: {command_delay_ticks: 101}": "'sensing.command_delay_ticks' = 101",
    "sensing: {command_delay_ticks: 1.5}": "'sensing.command_delay_ticks'",
    "sensing: {force_bias: .nan}": "'sensing.force_bias' = nan",
}


@pytest.mark.parametrize("text", BAD)
def test_a_bad_value_of_a_new_field_is_an_exit_2_error_naming_it(text, capsys):
    code = main(["run", str(FLAT), "--scenario-text", text])
    out, err = capsys.readouterr()
    assert code == 2
    assert BAD[text] in err and "Traceback" not in err
    assert "simulating" not in out


def _subsystems(station) -> list[str]:
    """The names of every system, those inside the two halves too."""
    def names(diagram):
        for system in diagram.GetSystems():
            yield system.get_name()
            if isinstance(system, Diagram):
                yield from names(system)

    return sorted(names(station.diagram))


def test_the_defaults_written_out_leave_the_reference_run_bit_for_bit():
    """Every new field at its default adds no system, and the stored reference run repeats
    exactly (tests/test_reproduction.py holds the same run without the text)."""
    defaults = ("controller_model: {link_mass_scale: 1.0, link_inertia_scale: 1.0, "
                "link_error_std: 0.0, link_error_seed: 0, tool_com_offset: [0, 0, 0], "
                "surface_offset: 0.0, surface_tilt_deg: 0.0}\n"
                "robot: {joint_friction: {coulomb: [0, 0, 0, 0, 0, 0, 0], "
                "viscous: [0, 0, 0, 0, 0, 0, 0], scale: 1.0}}\n"
                "sensing: {command_delay_ticks: 0, force_bias: 0.0}\n")
    name, variant, duration = catalog.REFERENCE_RUN
    base = load_scenario(diagrams_dir() / f"{name}.yaml", f"duration: {duration}")
    written = load_scenario(diagrams_dir() / f"{name}.yaml", f"duration: {duration}\n"
                            + defaults)
    assert _subsystems(build_diagram(base)) == _subsystems(build_diagram(written))
    from hfic_drake.runs.compare import variant_scenario
    result = simulate(variant_scenario(written, variant), progress=False)
    stored = np.load(catalog.RESULTS / f"{name}_{variant}_{duration}s.npz")
    for log in catalog.REFERENCE_LOGS:
        assert np.array_equal(getattr(result, log), stored[log]), log


def _mass_matrices(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the plant's M, the controllers' M from the RobotModel output, the reflected rotor
    inertia the controllers' model adds to its diagonal) at q0 of the flat approach."""
    from hfic_drake.model.rigid_body_terms import reflected_inertia

    station = build_diagram(load_scenario(FLAT, text))
    context = station.diagram.CreateDefaultContext()
    plant_context = station.plant.GetMyContextFromRoot(context)
    robot_model = station.controller_half.GetSubsystemByName("robot_model")
    terms = robot_model.GetOutputPort("robot_terms").Eval(
        robot_model.GetMyContextFromRoot(context))
    assert np.allclose(terms.q, station.q0)
    M_plant = station.plant.CalcMassMatrix(plant_context)  # (the arm's 7 velocities only)
    return M_plant, terms.M, reflected_inertia(station.dynamics.plant)


def test_the_model_error_reaches_the_controllers_only():
    """link_mass_scale 1.2 with the link and tool inertias scaled alike: the controllers' rigid
    body mass matrix is 1.2 times the true one (the reflected rotor inertia, a drive
    parameter, stays), the plant's is unchanged."""
    exact_plant, exact_model, rotor = _mass_matrices("")
    scaled = "controller_model: {link_mass_scale: 1.2, link_inertia_scale: 1.2, " \
        "tool_mass_scale: 1.2}"
    plant, model, _ = _mass_matrices(scaled)
    assert np.array_equal(plant, exact_plant)
    rigid = exact_model - np.diag(rotor)
    assert np.allclose(model - np.diag(rotor), 1.2 * rigid, rtol=1e-12, atol=1e-12)
    # The mass alone (unit inertia about the centre of mass kept) moves M less than 1.2 x.
    _, mass_only, _ = _mass_matrices("controller_model: {link_mass_scale: 1.2}")
    assert 0.0 < np.linalg.norm(mass_only - exact_model) < \
        np.linalg.norm(model - exact_model)


def test_the_link_error_draws_are_seeded():
    from hfic_drake.model.model_error import link_error_factors
    from hfic_drake.scenario.schema import ControllerModel

    a = link_error_factors(ControllerModel(link_error_std=0.1, link_error_seed=3), 8)
    assert np.array_equal(a, link_error_factors(
        ControllerModel(link_error_std=0.1, link_error_seed=3), 8))
    assert not np.array_equal(a, link_error_factors(
        ControllerModel(link_error_std=0.1, link_error_seed=4), 8))
    assert np.all(np.abs(a - 1.0) <= 0.3 + 1e-12) and np.std(a - 1.0) > 0.02


def test_the_believed_surface_moves_the_real_one_does_not():
    """Phi of the controllers' surface at a point of the plant's surface is the offset at the
    tilt axis (u, v) = (0, 0) and grows by s sin(tilt) a distance s along the second tangent;
    the plant's surface is the one of the exact scenario."""
    exact = build_diagram(load_scenario(FLAT))
    offset, tilt = 0.002, 3.0
    station = build_diagram(load_scenario(
        FLAT, f"controller_model: {{surface_offset: {offset}, surface_tilt_deg: {tilt}}}"))
    real, believed = station.surface, station.believed_surface
    for u, v in [(0.0, 0.0), (0.1, 0.0), (0.0, 0.1), (-0.05, 0.2)]:
        p = real.point(u, v)
        assert real.phi(p) == pytest.approx(0.0, abs=1e-15)
        assert exact.surface.phi(p) == pytest.approx(0.0, abs=1e-15)
        # Phi(q) = -phi(p): positive, the real surface lies beyond the believed one.
        expected = offset + (real.frame(p)[:, 1] @ (p - real.point(0.0, 0.0))) * \
            np.sin(np.deg2rad(tilt))
        assert -believed.phi(p) == pytest.approx(expected, abs=1e-12)
    n_real, n_believed = real.gradient(real.point(0, 0)), believed.gradient(real.point(0, 0))
    assert np.degrees(np.arccos(n_real @ n_believed)) == pytest.approx(tilt, abs=1e-9)
    # The planned path lies on the believed surface.
    p_start, _ = station.trajectory.pose(station.trajectory.end_time)
    assert believed.phi(p_start) == pytest.approx(-station.scenario.approach.depth, abs=1e-9)


def test_a_hold_on_the_offset_surface_presses_less_by_the_impedance_times_the_offset():
    """Cartesian impedance pressing with a set-point `depth` below the believed surface: the
    real surface 1 mm further away shortens the spring by 1 mm, so the force falls by
    K_n * 1 mm = 1.5 N at most (less the share the pad's own compliance takes: pad and
    impedance spring act in series)."""
    def hold_force(text):
        result = simulate(load_scenario(FLAT, ideal() + text), progress=False)
        return np.mean(result.normal_force[result.t > 2.5])

    exact = hold_force("")
    offset = hold_force("controller_model: {surface_offset: 0.001}")
    k_n, depth = 1500.0, 0.005
    pad = depth - exact / k_n  # the pad's penetration, about 1 mm at 6 N
    assert 0.5e-3 < pad < 1.5e-3
    # The hydroelastic ball's force grows about as its penetration squared: its stiffness
    # 2 F / pad, in series with K_n.
    series = 1.0 / (1.0 + k_n * pad / (2.0 * exact))
    drop = exact - offset
    assert drop == pytest.approx(series * k_n * 0.001, rel=0.1)
    assert drop < k_n * 0.001


def _joint_under_torque(torque: float, coulomb: float, viscous: float = 0.0,
                        duration: float = 0.5):
    """(angle, velocity) of a free joint about the vertical (no gravity torque) after
    `duration` under a constant torque, with friction.py's joint friction, stepped at 3 kHz
    by SAP (the default 'lagged' approximation)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=1.0 / 3000.0, discrete_contact_approximation="lagged"), builder)
    body = plant.AddRigidBody("link", SpatialInertia.SolidCylinderWithMass(
        2.0, 0.05, 0.4, [0.0, 0.0, 1.0]))
    joint = plant.AddJoint(RevoluteJoint("joint", plant.world_frame(), body.body_frame(),
                                         [0.0, 0.0, 1.0]))
    plant.AddJointActuator("motor", joint)
    friction = JointFriction(coulomb=[coulomb], viscous=[viscous], scale=1.0)
    assert add_joint_friction(plant, joint.model_instance(), friction) == (coulomb > 0)
    plant.Finalize()
    instance = joint.model_instance()
    source = builder.AddSystem(ConstantVectorSource(
        [torque] + [0.0] * (plant.get_actuation_input_port(instance).size() - 1)))
    builder.Connect(source.get_output_port(), plant.get_actuation_input_port(instance))
    if coulomb > 0:
        desired = plant.get_desired_state_input_port(instance)
        builder.Connect(builder.AddSystem(ConstantVectorSource(np.zeros(desired.size())))
                        .get_output_port(), desired)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = plant.GetMyContextFromRoot(simulator.get_context())
    inertia = body.default_spatial_inertia().CalcRotationalInertia().get_moments()[2]
    return plant.GetPositions(context)[0], plant.GetVelocities(context)[0], inertia


def test_joint_friction_sticks_below_the_coulomb_torque_and_slides_above_it():
    """Coulomb 2 Nm: under 1.9 Nm the joint stays still (it creeps by SAP's regularization,
    well under a milliradian in half a second); under 3 Nm it accelerates at
    (3 - 2) / I; with viscous friction d it tends to the speed (3 - 2) / d."""
    angle, velocity, _ = _joint_under_torque(1.9, coulomb=2.0)
    assert abs(angle) < 1e-4 and abs(velocity) < 1e-3
    angle, velocity, inertia = _joint_under_torque(3.0, coulomb=2.0)
    assert velocity == pytest.approx((3.0 - 2.0) / inertia * 0.5, rel=1e-3)
    assert angle == pytest.approx(0.5 * (3.0 - 2.0) / inertia * 0.25, rel=1e-2)
    _, frictionless, _ = _joint_under_torque(3.0, coulomb=0.0)
    assert frictionless == pytest.approx(3.0 / inertia * 0.5, rel=1e-6)
    _, terminal, _ = _joint_under_torque(3.0, coulomb=2.0, viscous=5.0, duration=1.0)
    assert terminal == pytest.approx((3.0 - 2.0) / 5.0, rel=1e-3)


def test_joint_friction_holds_the_arm_against_a_small_gravity_error():
    """Gravity compensation from a model 2 % too heavy leaves every joint a torque below
    0.6 Nm: without friction the arm drifts, with 1 Nm of Coulomb friction per joint it
    sticks. The Coulomb actuators are the plant's only addition (the motors keep their
    torque limits)."""
    text = ("controller: !GravityCompensation {}\napproach: null\nduration: 0.3\n"
            "torque_loop: !IdealTorque {}\n"
            "controller_model: {link_mass_scale: 1.02, link_inertia_scale: 1.02}\n")
    friction = "robot: {joint_friction: {coulomb: [1, 1, 1, 1, 1, 1, 1]}}\n"
    exact = build_diagram(load_scenario(FLAT, text))
    station = build_diagram(load_scenario(FLAT, text + friction))
    assert station.plant.num_actuators() == exact.plant.num_actuators() + 7
    assert np.array_equal(station.limits["torque"], exact.limits["torque"])
    drifting = simulate(load_scenario(FLAT, text), progress=False)
    held = simulate(load_scenario(FLAT, text + friction), progress=False)
    assert np.max(np.abs(drifting.v)) > 1e-2
    assert np.max(np.abs(held.v)) < 1e-3


def test_the_command_delay_shifts_the_applied_torque_by_whole_ticks():
    """Ideal torques: the torque applied to the plant is the command of k ticks earlier (the
    log and the controller both at 1 kHz); before the first delayed command arrives the arm
    holds its gravity torque."""
    text = "duration: 0.3\n"
    base = simulate(load_scenario(FLAT, ideal() + text), progress=False)
    assert np.array_equal(base.tau_applied, base.tau_commanded)  # (no limit is reached)
    for ticks in (1, 3):
        delayed = simulate(load_scenario(FLAT, text + ideal(f"command_delay_ticks: {ticks}")),
                           progress=False)
        assert np.allclose(delayed.tau_applied[ticks:], delayed.tau_commanded[:-ticks],
                           rtol=0, atol=1e-12)
        assert np.all(delayed.tau_applied[:ticks] == delayed.tau_applied[0])  # g(q0)
        assert np.allclose(delayed.tau_applied[0], base.tau_commanded[0], rtol=0, atol=1e-6)


def test_the_force_bias_adds_a_constant_along_the_believed_normal():
    bias = 1.5
    result = simulate(load_scenario(FLAT, "duration: 0.3\n" + ideal(f"force_bias: {bias}")),
                      progress=False)
    difference = result.measured_wrench - result.contact_wrench
    assert np.allclose(difference[:, :3], 0.0, atol=1e-12)
    assert np.allclose(difference[:, 3:], [0.0, 0.0, bias], atol=1e-12)  # the table's n = z


def test_the_preset_applies_to_every_budget_experiment():
    text = PRESET.read_text()
    for name in catalog.BUDGET_EXPERIMENTS:
        s = load_scenario(diagrams_dir() / f"{name}.yaml", text)
        assert s.sensing.command_delay_ticks == 1
        assert len(budget.budget_scenarios(name)) == len(budget.budget_steps())


RANDOM_SWEEP = """\
scenario: {scenario}
variants: [hybrid]
duration: 0.15
random:
  samples: 3
  seed: {seed}
  ranges:
    controller_model.link_error_std: {{low: 0.0, high: 0.2}}
    controller_model.tool_com_offset[2]: {{low: 0.0, high: 0.01}}
    controller_model.surface_offset: {{low: -0.002, high: 0.002}}
    controller_model.surface_tilt_deg: {{low: -1.0, high: 1.0}}
    robot.joint_friction.scale: {{low: 0.0, high: 2.0}}
    sensing.force_bias: {{low: -1.0, high: 1.0}}
"""


def _random_sweep(tmp_path, seed: int):
    path = tmp_path / f"sweep_{seed}.yaml"
    path.write_text(RANDOM_SWEEP.format(
        scenario=diagrams_dir() / "exp1_figure_eight_flat.yaml", seed=seed))
    return load_sweep(path)


def test_a_random_sweep_over_the_new_paths_runs_one_row_per_draw(tmp_path):
    sweep = _random_sweep(tmp_path, 5)
    paths = list(sweep.spec.random.ranges)
    draws = [[p.params[k] for k in paths] for p in sweep.points]
    assert draws == [[p.params[k] for k in paths] for p in _random_sweep(tmp_path, 5).points]
    other = [[p.params[k] for k in paths] for p in _random_sweep(tmp_path, 6).points]
    assert all(a != b for a, b in zip(draws, other))
    with dask_client(workers=1) as client:
        run_sweep(sweep, tmp_path / "out", client, progress=False)
    frame = SweepResult.load(tmp_path / "out").set_index("key")
    assert len(frame) == 3 and set(frame["status"]) == {"ok"}
    for point, draw in zip(sweep.points, draws):
        assert [frame.loc[point.key, k] for k in paths] == pytest.approx(draw)
