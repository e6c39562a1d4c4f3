"""Scenario files: every shipped file loads and runs; malformed files fail clearly."""

from pathlib import Path

import numpy as np
import pytest

from hfic_drake.builder import build_diagram
from hfic_drake.resources import diagrams_dir
from hfic_drake.scenario import ScenarioError, load_scenario
from hfic_drake.simulation import run_station

SCENARIOS = sorted(diagrams_dir().glob("*.yaml"))


def test_scenarios_are_shipped():
    names = {p.name for p in SCENARIOS}
    assert {"approach_flat.yaml", "approach_cylinder.yaml"} <= names


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_scenario_loads_and_runs(path):
    scenario = load_scenario(path)
    result = run_station(build_diagram(scenario), 0.1, progress=False)
    assert result.t[-1] == pytest.approx(0.1, abs=2e-3)
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.tau_commanded))


MALFORMED = {
    "unknown_key.yaml": ("impedance:\n  stifness: 3\n", "impedance.stifness"),
    "unknown_nested_key.yaml": ("controller: !HybridForceImpedance\n  force_pi: {k_p: 3}\n",
                                "controller.force_pi.k_p"),
    "wrong_type.yaml": ("duration: three seconds\n", "'duration' must be a number"),
    "bad_tag.yaml": ("surface: !Sphere {}\n", "unknown tag !Sphere"),
    "out_of_range.yaml": ("controller: !Conventional\n  kp: -1.0\n", "'controller.kp'"),
    "bad_list.yaml": ("robot:\n  q0_deg: [0, 1, 2]\n", "robot.q0_deg"),
    "plant_key.yaml": ("plant_config:\n  time_stepp: 0.001\n", "plant_config.time_stepp"),
    "not_yaml.yaml": ("duration: [1, 2\n", "not valid YAML"),
}


@pytest.mark.parametrize("name", MALFORMED)
def test_malformed_scenarios_name_the_key(tmp_path, name):
    text, expected = MALFORMED[name]
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    message = str(error.value)
    assert str(path) in message or "scenario" in message
    assert expected in message


def test_missing_file_is_reported(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.yaml")


def test_scenario_text_applies_on_top(tmp_path):
    scenario = load_scenario(diagrams_dir() / "approach_flat.yaml",
                             "duration: 0.5\ncontroller: !Conventional {kp: 0.2}")
    assert scenario.duration == 0.5
    assert type(scenario.controller).__name__ == "Conventional"
    assert scenario.controller.kp == 0.2
    assert scenario.approach.depth == 0.005  # from the file


def test_unreachable_path_is_reported_before_simulating():
    scenario = load_scenario(diagrams_dir() / "approach_flat.yaml",
                             "surface: !Plane {X_WS: {translation: [1.5, 0.0, 0.25]}}")
    with pytest.raises(ScenarioError, match="not reachable"):
        build_diagram(scenario)


def test_path_off_the_table_is_reported_at_load():
    with pytest.raises(ScenarioError, match="'path' leaves the surface"):
        load_scenario(diagrams_dir() / "approach_flat.yaml", "path: !Hold {uv: [1.5, 0.0]}")
