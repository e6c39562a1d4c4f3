"""Scenario files: every shipped file loads and runs; malformed files fail clearly."""

import dataclasses as dc
import subprocess
import sys
import types
import typing
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydrake.common.schema import Transform

from hfic_drake.runs.compare import variant_scenario
from hfic_drake.scenario.loader import Tagged, TaggedLoader, apply_scenario_text
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.scenario.schema import Scenario, UserError
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import check_models
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import run_station

SCENARIOS = sorted(diagrams_dir().glob("*.yaml")) + sorted(diagrams_dir().glob("panda/*.yaml"))


def test_scenarios_are_shipped():
    names = {p.name for p in SCENARIOS}
    assert {"approach_flat.yaml", "approach_cylinder.yaml"} <= names


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: str(p.relative_to(diagrams_dir())))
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
    "bad_tag.yaml": ("surface: !Torus {}\n", "unknown tag !Torus"),
    "out_of_range.yaml": ("controller: !Conventional\n  kp: -1.0\n", "'controller.kp'"),
    "bad_list.yaml": ("robot:\n  arm: !Panda {q0_deg: [0, 1, 2]}\n", "robot.arm.q0_deg"),
    "plant_key.yaml": ("plant_config:\n  time_stepp: 0.001\n", "plant_config.time_stepp"),
    "not_yaml.yaml": ("duration: [1, 2\n", "not valid YAML"),
}


@pytest.mark.parametrize("name", MALFORMED)
def test_malformed_scenarios_name_the_key(tmp_path, name):
    text, expected = MALFORMED[name]
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(UserError) as error:
        load_scenario(path)
    message = str(error.value)
    assert str(path) in message or "scenario" in message
    assert expected in message


def test_missing_file_is_reported(tmp_path):
    with pytest.raises(UserError, match="no such scenario file"):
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
    with pytest.raises(UserError, match="not reachable"):
        build_diagram(scenario)


def test_path_off_the_table_is_reported_at_load():
    with pytest.raises(UserError, match="'path' leaves the surface"):
        load_scenario(diagrams_dir() / "approach_flat.yaml", "path: !Hold {uv: [1.5, 0.0]}")


ONE_OF_EVERYTHING = Path(__file__).parent / "scenarios" / "one_of_everything.yaml"
# What each arm puts on top of every variant: the file's own arm, the Panda with its own
# torque loop (ideal: no published drive parameters) in place of the variants' choices, and an
# arm from a file.
ON_EACH_ARM = {"lwr4plus": "", "panda": "robot: {arm: !Panda {}}\ntorque_loop: null",
               # An arm of one's own: the Panda's model given as a file.
               "armfromfile": "robot: {arm: !ArmFromFile {model: "
               "package://hfic_drake/franka_panda.sdf, base_frame: panda_link0, flange_frame: "
               "panda_flange, tool_mount_deg: 180.0, q0_deg: [0.0, 1.0, 0.0, -124.0, 0.0, 126.0, "
               "0.0]}}\ntorque_loop: null"}


def _schema_tags(schema, seen=None) -> set[str]:
    """Every YAML tag the schema accepts: each dataclass of a union, and Drake's rotations."""
    seen = set() if seen is None else seen
    if schema in seen:
        return set()
    seen.add(schema)
    tags = set()
    if typing.get_origin(schema) in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(schema) if dc.is_dataclass(a)]
        if len(options) > 1:
            tags |= {a.__name__ for a in options}
        for a in typing.get_args(schema):
            tags |= _schema_tags(a, seen)
    elif typing.get_origin(schema) in (list, dict):
        for a in typing.get_args(schema):
            tags |= _schema_tags(a, seen)
    elif dc.is_dataclass(schema):
        for hint in typing.get_type_hints(schema).values():
            tags |= _schema_tags(hint, seen)
    elif schema is Transform:
        tags |= {"Rpy", "AngleAxis", "Identity"}
    return tags


def _used_tags(text: str) -> set[str]:
    tags = set()

    def walk(node):
        if isinstance(node, Tagged):
            tags.add(node.tag)
            walk(node.value)
        elif isinstance(node, dict):
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(yaml.load(text, Loader=TaggedLoader))
    return tags


def test_one_of_everything_uses_every_tag():
    text = ONE_OF_EVERYTHING.read_text()
    used = _used_tags(text)
    for variant in [*yaml.load(text, Loader=TaggedLoader)["variants"].values(),
                    *ON_EACH_ARM.values()]:
        used |= _used_tags(variant)
    expected = _schema_tags(Scenario)
    assert {"Plane", "WristFTSensor", "IdealTorque", "AngleAxis"} <= expected
    assert used == expected, f"unused: {expected - used}, unknown: {used - expected}"


@pytest.fixture(scope="module")
def one_of_everything():
    return load_scenario(ONE_OF_EVERYTHING)  # (checks every variant against the models)


@pytest.mark.parametrize("arm", ON_EACH_ARM)
@pytest.mark.parametrize("name", ["wrist_ft_hybrid", "conventional_flat_observer",
                                  "impedance_arc_ground_truth", "floating_hold",
                                  "hybrid_without_approach"])
def test_one_of_everything_builds_and_runs(one_of_everything, name, arm):
    assert set(one_of_everything.variants) == {
        "wrist_ft_hybrid", "conventional_flat_observer", "impedance_arc_ground_truth",
        "floating_hold", "hybrid_without_approach"}
    scenario = apply_scenario_text(variant_scenario(one_of_everything, name), ON_EACH_ARM[arm],
                                   arm)
    check_models(scenario, arm)
    assert type(scenario.robot.arm).__name__.lower() == arm
    station = build_diagram(scenario)
    result = run_station(station, 0.1, progress=False)
    assert result.t[-1] == pytest.approx(0.1, abs=2e-3)
    for log in (result.q, result.tau_commanded, result.measured_wrench):
        assert np.all(np.isfinite(log))
    if scenario.approach is not None:
        # Still in the air: no contact, and every force source reads (about) nothing.
        assert np.all(result.contact_wrench == 0.0)
        assert np.abs(result.measured_wrench[:, 3:]).max() < 1.0
    else:
        # Started on the surface at the path start, pressing as the desired force rises.
        assert result.normal_force[-1] > 0.5 and result.pad_gap[-1] < 0.0
    # The diagram exports its main ports under Drake's names, and is named.
    for port in ("state", "actuation", "commanded_torque", "contact_wrench",
                 "measured_wrench"):
        assert station.diagram.HasOutputPort(port)
    assert station.diagram.get_name() == "hfic_" + type(scenario.controller).__name__


def _loaded_after(statement: str) -> list[str]:
    """The pydrake.systems modules and the package's modules outside the scenario package that
    a fresh interpreter has loaded after `statement`."""
    code = (f"import sys; {statement}; "
            "print(sorted(m for m in sys.modules if m.startswith('pydrake.systems')"
            " or (m.startswith('hfic_drake.') and not m.startswith('hfic_drake.scenario'))))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_the_schema_and_its_reader_load_no_drake_systems():
    # The bottom of the stack: reading a scenario needs neither the systems nor the runtime.
    assert _loaded_after("import hfic_drake.scenario.schema, hfic_drake.scenario.loader") \
        == "[]"
    # The public API is lazy: importing the package, or a name of the schema from it, loads
    # nothing else.
    assert _loaded_after("import hfic_drake; hfic_drake.Scenario; hfic_drake.read_scenario") \
        == "[]"


def test_every_public_name_resolves():
    import hfic_drake
    for name in hfic_drake.__all__:
        assert getattr(hfic_drake, name).__name__ == name
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        hfic_drake.nothing
