"""Every bad input, from a file, --scenario-text or a flag, stops before any simulation with
exit code 2, no traceback, and a message naming the key or the flag."""

import pytest

from hfic_drake.cli import main
from hfic_drake.scenario.loader import MAX_TEXT_BYTES
from hfic_drake.scenario.resources import diagrams_dir

FLAT = str(diagrams_dir() / "approach_flat.yaml")
CYLINDER = str(diagrams_dir() / "press_cylinder.yaml")
SPHERE = str(diagrams_dir() / "sphere_dome.yaml")
_ALIAS_BOMB = "\n".join(
    ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 6)])


def _text(yaml_text: str, command: str = "run", scenario: str = FLAT) -> list:
    return [command, scenario, "--scenario-text", yaml_text]


# name -> (argv, or a file's content as ("file", bytes or str, extra argv); the text the
# message must contain: the key, the flag, or what is wrong with the file).
BAD_INPUTS = {
    # Files.
    "missing_file": (("file", None, []), "no such scenario file"),
    "scenario_is_a_folder": (["run", str(diagrams_dir())], "is a folder, not a scenario file"),
    "empty_file": (("file", "", []), "the file is empty"),
    "comments_only": (("file", "# nothing here\n", []), "the file is empty"),
    "binary_file": (("file", bytes(range(256)), []), "not a text file"),
    "nul_bytes": (("file", "duration: 1.0\n\x00\n", []), "NUL"),
    "file_too_large": (("file", "duration: 1.0\n" + "#" * MAX_TEXT_BYTES, []), "bytes"),
    "not_a_mapping": (("file", "- 1\n- 2\n", []), "must be a mapping"),
    "invalid_yaml": (("file", "duration: [1, 2\n", []), "not valid YAML"),
    "duplicate_key_in_file": (("file", "duration: 1.0\nduration: 2.0\n", []),
                              "duplicate key 'duration'"),
    "nested_too_deeply": (("file", "duration: " + "[" * 3000, []), "nested too deeply"),
    "alias_bomb": (("file", _ALIAS_BOMB, []), "YAML nodes"),
    "list_too_long": (("file", "robot: {arm: !Lwr4Plus {q0_deg: ["
                       + ", ".join(["1.0"] * 5000) + "]}}", []),
                      "'robot.arm.q0_deg' has 5000 entries"),
    # Scenario fields, keys and tags.
    "unknown_key": (_text("impedance: {stifness: 3}"), "impedance.stifness"),
    "wrong_type": (_text("duration: three seconds"), "'duration' must be a number"),
    "unknown_tag": (_text("surface: !Torus {}"), "'surface' has the unknown tag !Torus"),
    "missing_tag": (_text("path: {uv: [0.0, 0.0]}"), "'path' needs a tag"),
    "int_field_given_float": (_text("sensing: {seed: 3.5}"), "'sensing.seed'"),
    "bool_field_given_string": (_text("stop_on_singularity: maybe"),
                                "'stop_on_singularity' must be true or false"),
    "duration_1e5": (_text("duration: 1e5"), "'duration' = 100000.0"),
    "duration_inf": (_text("duration: .inf"), "'duration' = inf"),
    "negative_duration_blames_text": (_text("duration: -1.0"), "--scenario-text: 'duration'"),
    "duplicate_key_in_text": (_text("duration: 1.0\nduration: 2.0"),
                              "--scenario-text: duplicate key 'duration'"),
    "text_too_large": (_text("#" * (MAX_TEXT_BYTES + 1)), "--scenario-text"),
    # The robot.
    "q0_wrong_length": (_text("robot: {arm: !Lwr4Plus {q0_deg: [0, 1, 2]}}"),
                        "'robot.arm.q0_deg' needs 7"),
    "q0_beyond_joint_limit": (
        _text("robot: {arm: !Lwr4Plus {q0_deg: [0, -30, 0, 130, 0, -60, 0]}}"),
        "'robot.arm.q0_deg[3]' = 130.0 deg is beyond joint 4's limits"),
    "q0_nan": (_text("robot: {arm: !Lwr4Plus {q0_deg: [.nan, -30, 0, 90, 0, -60, 0]}}"),
               "'robot.arm.q0_deg[0]'"),
    "q0_stretched_singular": (
        _text("robot: {arm: !Lwr4Plus {q0_deg: [0, 0, 0, 0, 0, 0, 0]}}"),
        "'robot.arm.q0_deg' = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] is a kinematic singularity"),
    "nullspace_joint_not_in_self_motion": (
        _text("robot: {arm: !Lwr4Plus {nullspace_joint: 4}}"), "'robot.arm.nullspace_joint' = 4"),
    "nullspace_joint_out_of_range": (
        _text("robot: {arm: !Panda {nullspace_joint: 9}}"), "'robot.arm.nullspace_joint'"),
    "arm_model_is_a_table": (_text("robot: {arm: !Lwr4Plus {model: "
                                   "'package://hfic_drake/table.sdf'}}"), "'robot.arm'"),
    "arm_without_tag": (_text("robot: {arm: {nullspace_joint: 2}}"),
                        "'robot.arm' needs a tag to choose its kind, one of !Lwr4Plus, !Panda"),
    "arm_flange_frame_missing": (_text("robot: {arm: !Panda {flange_frame: no_flange}}"),
                                 "'robot.arm' / 'robot.tool_model'"),
    "arm_frame_of_the_other_arm": (_text("robot: {arm: !Panda {flange_frame: lwr_flange}}"),
                                   "'robot.arm' is !Panda but its flange_frame 'lwr_flange' "
                                   "is !Lwr4Plus's"),
    "arm_from_file_without_model": (_text("robot: {arm: !ArmFromFile {base_frame: b}}"),
                                    "'robot.arm.model' is required for !ArmFromFile"),
    # Drake's plant settings.
    "contact_model": (_text("plant_config: {contact_model: magic}"),
                      "'plant_config.contact_model' = 'magic'"),
    "contact_approximation": (_text("plant_config: {discrete_contact_approximation: fast}"),
                              "'plant_config.discrete_contact_approximation'"),
    "stiction_tolerance": (_text("plant_config: {stiction_tolerance: -1.0}"),
                           "'plant_config.stiction_tolerance'"),
    "plant_config_key": (_text("plant_config: {time_stepp: 0.001}"),
                         "plant_config.time_stepp"),
    # Poses.
    "translation_two_values": (_text("surface: !Plane {X_WS: {translation: [0.5, 0.0]}}"),
                               "'surface.X_WS.translation' must be a list of 3 numbers"),
    "translation_nan": (_text("surface: !Plane {X_WS: {translation: [.nan, 0.0, 0.25]}}"),
                        "'surface.X_WS.translation[0]' = nan"),
    "rpy_nan": (_text("surface: !Plane {X_WS: {translation: [0.55, 0, 0.25], "
                      "rotation: !Rpy {deg: [.nan, 0, 0]}}}"),
                "'surface.X_WS.rotation.deg[0]' = nan"),
    "random_rotation": (_text("surface: !Plane {X_WS: {rotation: !Uniform {}}}"),
                        "'surface.X_WS.rotation'"),
    "random_translation": (_text("surface: !Plane {X_WS: {translation: !UniformVector "
                                 "{min: [0, 0, 0], max: [1, 1, 1]}}}"),
                           "'surface.X_WS.translation' !UniformVector"),
    "zero_rotation_axis": (_text("surface: !Plane {X_WS: {rotation: !AngleAxis "
                                 "{angle_deg: 10, axis: [0, 0, 0]}}}"),
                           "'surface.X_WS.rotation.axis' must not be zero"),
    "pose_base_frame": (_text("surface: !Plane {X_WS: {base_frame: tool}}"),
                        "'surface.X_WS.base_frame'"),
    "upside_down_table": (_text("surface: !Plane {X_WS: {translation: [0.55, 0, 0.25], "
                                "rotation: !Rpy {deg: [180, 0, 0]}}}"),
                          "'surface.X_WS' turns the table upside down"),
    # Surface models and the surface's extent.
    "arm_as_surface_model": (_text("surface: !Plane {model: "
                                   "'package://hfic_drake/kuka_lwr4plus.sdf'}"),
                             "'surface.model'"),
    "missing_surface_model": (_text("surface: !Plane {model: 'package://hfic_drake/no.sdf'}"),
                              "'surface.model'"),
    "plane_tag_cylinder_model": (_text("surface: !Plane {model: "
                                       "'package://hfic_drake/cylinder.sdf'}"),
                                 "'surface' is !Plane but"),
    "cylinder_tag_table_model": (_text("surface: !Cylinder {model: "
                                       "'package://hfic_drake/table.sdf'}", scenario=CYLINDER),
                                 "'surface' is !Cylinder but"),
    "hold_off_the_table": (_text("path: !Hold {uv: [0.6, 0.0]}"), "'path' leaves the surface"),
    "circle_past_table_edge": (_text("path: !Circle {center_uv: [0.4, 0.0], radius: 0.2}"),
                               "'path' leaves the surface"),
    "hold_past_cylinder_end": (_text("path: !Hold {uv: [0.35, 0.0]}", scenario=CYLINDER),
                               "'path' leaves the surface"),
    "sphere_below_its_equator": (_text("surface: !Sphere {}\npath: !Hold {uv: [0.0, -0.1]}",
                                       scenario=SPHERE),
                                 "'path' leaves the surface: at t = 0.000 s"),
    "sphere_path_into_its_pole_cone": (
        _text("path: !Circle {center_uv: [-1.5708, 1.3], radius: 0.25}", scenario=SPHERE),
        "(the pole cone"),
    "unreachable_table": (_text("surface: !Plane {X_WS: {translation: [1.5, 0.0, 0.25]}}"),
                          "'path' at t = "),
    "too_few_revolutions": (_text("path: !Circle {peak_speed: 5.0, revolutions: 0.1}"),
                            "revolutions are too few"),
    # Safety settings and variants.
    "on_limit_choice": (_text("safety: {on_limit: panic}"), "'safety.on_limit' = 'panic'"),
    "contact_bound_below_desired_force": (
        _text("safety: {max_contact_force: 5.0}\ndesired_force: !ConstantForce {value: 10.0}"),
        "'safety.max_contact_force'"),
    "variant_name_with_comma": (_text("variants: {'a,b': 'duration: 1.0'}"), "variant name"),
    "bad_variant_text": (_text("variants: {bad: 'controller: !Conventional {kp: -1.0}'}"),
                         "variants.bad"),
    # Flags.
    "duration_flag_inf": (["run", FLAT, "--duration", "inf"], "--duration = inf"),
    "duration_flag_above_cap": (["run", FLAT, "--duration", "100000"], "--duration"),
    "duration_flag_zero": (["run", FLAT, "--duration", "0"], "--duration"),
    "meshcat_port_range": (["run", FLAT, "--meshcat-port", "99999"], "--meshcat-port"),
    "meshcat_port_not_a_number": (["run", FLAT, "--meshcat-port", "abc"], "--meshcat-port"),
    "variants_empty": (["compare", FLAT, "--variants", ","], "--variants"),
    "variants_unknown": (["compare", FLAT, "--variants", "hybrid,nope"], "--variants"),
    "variants_repeated": (["compare", FLAT, "--variants", "hybrid,hybrid"], "--variants"),
    "speed_scale_above_range": (["speed-limit", FLAT, "--scales", "1,30"], "--scales = 30.0"),
    "speed_scale_zero": (["speed-limit", FLAT, "--scales", "0,1"], "--scales = 0.0"),
    "speed_scales_not_numbers": (["speed-limit", FLAT, "--scales", "1,fast"], "--scales"),
    "speed_scales_empty": (["speed-limit", FLAT, "--scales", ","], "--scales"),
    "speed_ratio_unknown": (["speed-limit", FLAT, "--ratio", "hybrid,nope"], "--ratio"),
    # Output paths (checked before simulating).
    "out_is_a_file": (("out", "--out", "existing"), "--out"),
    "json_under_a_file": (("out", "--json", "existing/summary.json"), "--json"),
    "json_is_a_folder": (("out", "--json", "."), "--json"),
    "graphviz_is_a_folder": (("out", "--graphviz", "."), "--graphviz"),
    "compare_html_is_a_file": (("out", "--html", "existing", "compare"), "--html"),
}


def _argv(spec, tmp_path) -> list:
    if spec[0] == "file":
        _, content, extra = spec
        path = tmp_path / "scenario.yaml"
        if isinstance(content, bytes):
            path.write_bytes(content)
        elif content is not None:
            path.write_text(content)
        return ["run", str(path)] + extra
    if spec[0] == "out":
        flag, name = spec[1], spec[2]
        command = spec[3] if len(spec) > 3 else "run"
        (tmp_path / "existing").write_text("a file\n")
        return [command, FLAT, flag, str(tmp_path / name)]
    return list(spec)


def test_the_table_is_large_enough():
    assert len(BAD_INPUTS) >= 40
    assert len({expected for _, expected in BAD_INPUTS.values()}) >= 40


@pytest.mark.parametrize("name", BAD_INPUTS)
def test_bad_input_is_a_clear_error(name, tmp_path, capsys):
    spec, expected = BAD_INPUTS[name]
    try:
        code = main(_argv(spec, tmp_path))
    except SystemExit as e:  # argparse's own errors (a flag of the wrong type)
        code = e.code
    out, err = capsys.readouterr()
    print(err)
    assert code == 2
    assert "Traceback" not in out + err
    assert expected in err
    assert "simulating" not in out  # it stopped before any simulation
