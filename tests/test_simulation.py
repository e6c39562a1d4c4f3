"""System-level checks of the foundation: the plant, the contact and the logs."""

import dataclasses as dc
import json

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from conftest import pad_depth_for_force, pad_insets
from hfic_drake.cli import main
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station import simulation
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.results import SimulationResult
from hfic_drake.station.simulation import simulate
from hfic_drake.systems.sources import DesiredForceSource, DesiredMotionSource, desired_logs


def test_gravity_compensation_holds_still():
    """tau = g(q) alone keeps a non-singular configuration within 1 mm for 2 s."""
    scenario = load_scenario(None, "controller: !GravityCompensation {}\n"
                                   "surface: !Plane {X_WS: {translation: [0.55, 0, 0.0]}}")
    result = simulate(scenario, duration=2.0, progress=False)
    drift = np.linalg.norm(result.p_tcp - result.p_tcp[0], axis=1).max()
    print(f"gravity compensation: TCP drift over 2 s = {drift * 1e3:.4f} mm")
    assert drift < 1e-3
    assert np.abs(result.contact_wrench).max() == 0.0


@pytest.fixture(scope="module")
def pressing():
    return simulate(load_scenario(diagrams_dir() / "approach_flat.yaml"), progress=False)


def test_press_balances_the_impedance_spring(pressing):
    """At rest on the table, the contact force balances K_n (p_des - p_TCP) along the
    normal, and the pad's compression is what its contact parameters predict."""
    r = pressing
    rest = r.t > r.t[-1] - 0.3
    n = np.array([0.0, 0.0, 1.0])
    K_n = load_scenario(diagrams_dir() / "approach_flat.yaml").controller.normal_stiffness
    spring = K_n * ((r.p_tcp[rest] - r.p_desired[rest]) @ n).mean()
    force = r.normal_force[rest].mean()
    compression = -r.phi[rest].mean()
    predicted = pad_depth_for_force(force) + np.mean(pad_insets())
    print(f"press: contact {force:.3f} N, spring {spring:.3f} N; compression "
          f"{compression * 1e3:.4f} mm, predicted {predicted * 1e3:.4f} mm")
    assert np.ptp(r.normal_force[rest]) < 0.05 * force  # at rest
    assert force == pytest.approx(spring, rel=0.05)
    assert compression == pytest.approx(predicted, rel=0.05)


def test_result_round_trips_through_npz(pressing, tmp_path):
    path = pressing.save(tmp_path / "run.npz")
    loaded = SimulationResult.load(path)
    np.testing.assert_array_equal(loaded.q, pressing.q)
    np.testing.assert_array_equal(loaded.normal_force, pressing.normal_force)
    assert loaded.scenario_yaml == pressing.scenario_yaml
    assert loaded.controller == pressing.controller
    assert loaded.path_start_time == pressing.path_start_time


def test_logs_have_the_documented_shapes(pressing):
    r = pressing
    N = len(r.t)
    for name, shape in [("q", (N, 7)), ("v", (N, 7)), ("tau_commanded", (N, 7)),
                        ("tau_applied", (N, 7)), ("p_tcp", (N, 3)), ("R_tcp", (N, 3, 3)),
                        ("V_tcp", (N, 6)), ("contact_wrench", (N, 6)), ("p_desired", (N, 3)),
                        ("F_desired", (N,))]:
        assert getattr(r, name).shape == shape, name
    # At rest the link-side torque of the flexible-joint loop equals the command.
    rest = r.t > r.t[-1] - 0.3
    np.testing.assert_allclose(r.tau_applied[rest], r.tau_commanded[rest], atol=0.05)


def test_cli_run_writes_log_and_summary(tmp_path, capsys):
    summary = tmp_path / "summary.json"
    graph = tmp_path / "diagram.dot"
    code = main(["run", str(diagrams_dir() / "approach_flat.yaml"), "--duration", "0.2",
                 "--out", str(tmp_path), "--json", str(summary), "--graphviz", str(graph)])
    assert code == 0
    values = json.loads(summary.read_text())
    for key in ("duration_s", "wall_time_s", "realtime_factor", "mean_contact_force_N",
                "max_contact_force_N", "max_joint_speed_rad_s"):
        assert key in values
    assert values["duration_s"] == pytest.approx(0.2)
    assert len(list(tmp_path.glob("approach_flat_cartesian_impedance_*.npz"))) == 1
    assert "controller" in graph.read_text()
    assert "real-time factor" in capsys.readouterr().out


def test_cli_reports_bad_scenario(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("impedance: {damping_ratio: 9}\n")
    assert main(["run", str(bad)]) == 2
    assert "impedance.damping_ratio" in capsys.readouterr().err


def test_the_scenario_sets_the_pad_contact_properties():
    """Pressing 10 N on the table, a pad ten times stiffer than the model's compresses as
    Drake's sphere field on a half-space predicts (F ~ pi E d^2, so about sqrt(10) times
    less), measured from the pad's gap less the tet mesh's inset."""
    inset = np.mean(pad_insets())
    for E in (None, 3.0e7):
        text = "surface: !Plane {}\n" + ("" if E is None else
                                          f"robot: {{pad_hydroelastic_modulus: {E:.1f}}}")
        result = simulate(load_scenario(diagrams_dir() / "press_cylinder.yaml", text),
                          progress=False)
        rest = result.t > result.t[-1] - 0.2
        force = result.normal_force[rest].mean()
        compression = -result.pad_gap[rest].mean() - inset
        predicted = pad_depth_for_force(force, E=E or 3.0e6)
        print(f"pad E = {E or 3.0e6:.0e} Pa at {force:.3f} N: compression "
              f"{1e3 * compression:.3f} mm, predicted {1e3 * predicted:.3f} mm")
        assert force == pytest.approx(10.0, rel=0.02)
        assert compression == pytest.approx(predicted, rel=0.05)


def test_into_a_log_file_progress_is_one_line_per_tenth_and_no_drake_notice(monkeypatch,
                                                                             capsys, caplog):
    """With stderr not a terminal (here: captured), the progress is a line per 10 % of the
    run instead of a redrawn bar, and the build prints no Drake notice the user cannot act
    on (the half-space one of the table)."""
    monkeypatch.setattr(simulation, "_PROGRESS_AFTER", 0.0)
    scenario = load_scenario(diagrams_dir() / "approach_flat.yaml", "duration: 0.5")
    simulate(scenario)
    err = capsys.readouterr().err
    print(err)
    lines = err.splitlines()
    assert [line.split("(")[1].split(")")[0] for line in lines] == [
        f"{p} %" for p in range(10, 101, 10)]
    assert "\r" not in err
    assert [r.getMessage() for r in caplog.records if r.name == "drake"] == []


def test_desired_logs_equal_the_sources_logs():
    """The robot process logs no desired motion or force: `collect` evaluates the sources'
    functions at the logged times, and gets exactly what loggers of the sources record (a
    short run of the whole diagram, collected with and without them); and the sources equal
    the functions over the whole run, approach, ramps and path."""
    scenario = load_scenario(diagrams_dir() / "exp1_figure_eight_flat.yaml")
    station = build_diagram(scenario)
    simulator = Simulator(station.diagram)
    simulator.AdvanceTo(0.05)
    context = simulator.get_context()
    logged = simulation.collect(station, context, 1.0, 0.05, "", simulation.StopKind.NONE)
    unlogged = simulation.collect(
        dc.replace(station, loggers={k: v for k, v in station.loggers.items()
                                     if k not in ("desired_motion", "desired_force")}),
        context, 1.0, 0.05, "", simulation.StopKind.NONE)
    assert len(logged.t) == 51
    for name in ("p_desired", "R_desired", "V_desired", "surface_uv_desired", "F_desired"):
        np.testing.assert_array_equal(getattr(unlogged, name), getattr(logged, name), name)
    times = np.linspace(0.0, scenario.duration, 2001)
    motion, force = desired_logs(station.trajectory, station.force_profile, times)
    assert np.ptp(force) > 1.0 and np.ptp(motion[:, :3], axis=0).max() > 0.05
    for source, expected in [(DesiredMotionSource(station.trajectory), motion),
                             (DesiredForceSource(station.force_profile), force)]:
        source_context = source.CreateDefaultContext()
        for t, row in zip(times, expected):
            source_context.SetTime(t)
            value = source.get_output_port().Eval(source_context)
            assert np.array_equal(value, row), t
    station.release()
