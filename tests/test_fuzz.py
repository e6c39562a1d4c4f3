"""Fuzz test of the scenario loader (hypothesis): the shipped scenario files, mutated in their
values, types, keys and tags (NaN and inf included) and in their text, either load into a
scenario that passes every check, or fail with a UserError naming the file or
--scenario-text; nothing else (no other exception, no crash). A few of the mutants that load
are also run for a fraction of a second through the command line."""

import collections
import copy

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydrake.common.yaml import yaml_dump_typed

from hfic_drake.cli import main
from hfic_drake.scenario import schema as sc
from hfic_drake.scenario import loader as scenario_loader
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.scenario.schema import UserError
from hfic_drake.station.preflight import load_scenario

FILES = sorted(diagrams_dir().glob("*.yaml"))
BASES = {p.stem: yaml.load(p.read_text(), Loader=scenario_loader.TaggedLoader) for p in FILES}
TAGS = ["Plane", "Cylinder", "HybridForceImpedance", "Conventional", "CartesianImpedance",
        "GravityCompensation", "Hold", "Circle", "Lissajous", "Arc", "ConstantForce",
        "ForceSteps", "MomentumObserver", "WristFTSensor", "GroundTruth", "IdealTorque",
        "FlexibleJoint", "Lwr4Plus", "Panda", "Rpy", "AngleAxis", "Identity", "Uniform", "Sphere"]
KEYS = [f.name for f in sc.dc.fields(sc.Scenario)] + [
    "q0_deg", "X_WS", "translation", "rotation", "deg", "uv", "radius", "peak_speed",
    "revolutions", "value", "values", "times", "on_limit", "max_contact_force", "model",
    "contact_model", "nullspace_joint", "arm", "flange_frame", "kp", "gain", "bogus"]

_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10 ** 20, max_value=10 ** 20),
    st.booleans(), st.none(),
    st.text(max_size=12),
    st.sampled_from(["1e5", ".nan", "-.inf", "0x10", "1_000", "yes", "~", "[]", "{}",
                     "warn", "stop", "package://hfic_drake/cylinder.sdf", "point"]),
    st.lists(st.floats(min_value=-200.0, max_value=200.0), max_size=9),
    st.dictionaries(st.sampled_from(KEYS), st.floats(allow_nan=True), max_size=3),
)
_scales = st.sampled_from([-1.0, 0.0, 1e-6, 0.5, 2.0, 10.0, 1e6, float("nan"), float("inf")])


def _slots(node, out):
    """Every (container, key) of the tree, including inside tags."""
    if isinstance(node, scenario_loader.Tagged):
        node = node.value
    if isinstance(node, dict):
        for key, value in node.items():
            out.append((node, key))
            _slots(value, out)
    elif isinstance(node, list):
        for i, value in enumerate(node):
            out.append((node, i))
            _slots(value, out)
    return out


def _mappings(node, out):
    if isinstance(node, scenario_loader.Tagged):
        node = node.value
    if isinstance(node, dict):
        out.append(node)
        for value in node.values():
            _mappings(value, out)
    elif isinstance(node, list):
        for value in node:
            _mappings(value, out)
    return out


class _Dumper(yaml.SafeDumper):
    pass


def _represent_tagged(dumper, node):
    tag = "!" + node.tag
    if isinstance(node.value, dict):
        return dumper.represent_mapping(tag, node.value)
    if isinstance(node.value, list):
        return dumper.represent_sequence(tag, node.value)
    return dumper.represent_scalar(tag, "" if node.value is None else str(node.value))


_Dumper.add_representer(scenario_loader.Tagged, _represent_tagged)


@st.composite
def mutants(draw) -> str:
    """The YAML text of a shipped scenario after one to three mutations."""
    data = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["replace", "scale", "delete", "add", "retag", "untag",
                                   "tag"]))
        slots = _slots(data, [])
        if op == "add" or not slots:
            target = draw(st.sampled_from(_mappings(data, []) or [data]))
            target[draw(st.sampled_from(KEYS))] = draw(_values)
            continue
        container, key = draw(st.sampled_from(slots))
        value = container[key]
        if op == "replace":
            container[key] = draw(_values)
        elif op == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
            container[key] = value * draw(_scales)
        elif op == "delete" and isinstance(container, dict):
            del container[key]
        elif op == "retag" and isinstance(value, scenario_loader.Tagged):
            container[key] = scenario_loader.Tagged(draw(st.sampled_from(TAGS)), value.value)
        elif op == "untag" and isinstance(value, scenario_loader.Tagged):
            container[key] = value.value
        elif op == "tag":
            container[key] = scenario_loader.Tagged(draw(st.sampled_from(TAGS)), value)
    text = yaml.dump(data, Dumper=_Dumper, sort_keys=False)
    lines = text.splitlines(keepends=True)
    edit = draw(st.sampled_from(["none", "none", "none", "duplicate_line", "truncate"]))
    if edit == "duplicate_line" and lines:
        i = draw(st.integers(0, len(lines) - 1))
        lines.insert(i, lines[i])
    elif edit == "truncate" and lines:
        text = text[:draw(st.integers(0, len(text)))]
        lines = [text]
    return "".join(lines)


OUTCOMES = collections.Counter()


def _load(text: str, as_text: bool, path):
    """load_scenario of the mutant as a file, or as --scenario-text on a shipped file."""
    if as_text:
        return load_scenario(diagrams_dir() / "approach_flat.yaml", text), "--scenario-text"
    path.write_text(text)
    return load_scenario(path), str(path)


def test_mutated_scenarios_load_or_fail_cleanly(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "mutant.yaml"

    @settings(max_examples=300, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(text=mutants(), as_text=st.booleans())
    def check(text, as_text):
        try:
            _load(text, as_text, path)
        except UserError as e:
            OUTCOMES["UserError"] += 1
            assert (str(path) in str(e)) or ("--scenario-text" in str(e)) or \
                ("approach_flat.yaml" in str(e)), str(e)
        else:
            OUTCOMES["loaded"] += 1

    check()
    print(f"fuzz: {sum(OUTCOMES.values())} examples: {dict(OUTCOMES)}")
    assert sum(OUTCOMES.values()) >= 300


def test_mutants_that_load_run_cleanly(tmp_path_factory, capsys):
    """Mutants that load are run for 0.02 s through `hfic run`: exit 0, or a clean 2 (the
    builder's reachability check) or 3 (a safety stop), never a traceback."""
    folder = tmp_path_factory.mktemp("fuzz_run")
    path = folder / "mutant.yaml"
    codes = collections.Counter()

    @settings(max_examples=30, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
    @given(text=mutants())
    def check(text):
        path.write_text(text)
        try:
            load_scenario(path)
        except UserError:
            return
        code = main(["run", str(path), "--duration", "0.02", "--out", str(folder),
                     "--overwrite"])
        out, err = capsys.readouterr()
        assert code in (0, 2, 3), err
        assert "Traceback" not in out + err
        codes[code] += 1

    check()
    print(f"fuzz runs: exit codes {dict(codes)}")
    assert sum(codes.values()) >= 1


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_dump_of_a_shipped_file_loads_again(path, tmp_path):
    """The fuzz test's YAML writer is faithful: an unmutated file loads as the original."""
    copy_path = tmp_path / path.name
    copy_path.write_text(yaml.dump(BASES[path.stem], Dumper=_Dumper, sort_keys=False))
    assert yaml_dump_typed(load_scenario(copy_path)) == yaml_dump_typed(load_scenario(path))


# ---------------------------------------------------------------------------------------------
# What else a user types: sweep files, variant maps and --variants, --scales / --ratio, and
# --scenario-text with each command. Every input exits 0 or 2 with one `hfic: error:` line
# and no traceback; an input that passes every check reaches the simulation, which these
# tests stand in for (only a few brief simulations really run).

SWEEPS = sorted((diagrams_dir() / "sweeps").glob("*.yaml"))
SWEEP_BASES = {p.stem: yaml.safe_load(p.read_text()) for p in SWEEPS}
SWEEP_KEYS = ["scenario", "variants", "grid", "random", "duration", "metrics", "samples",
              "seed", "ranges", "low", "high", "log", "bogus"]
DOTTED = ["controller.kp", "controller.ki", "speed_scale", "impedance.damping_ratio",
          "duration", "robot.arm.q0_deg", "controller", "path.radius", "nope.nope", "", "a..b"]
NAMES = ["hybrid", "conventional", "conventional_pi", "hybrid_pi", "", " ", "a,b", "x" * 80,
         "ünï", "hybrid ", "-", "0"]
_text_values = st.one_of(_values, st.sampled_from(DOTTED), st.lists(_values, max_size=4))


class Reached(Exception):
    """Raised in place of the simulations: every check before them passed."""


@pytest.fixture
def no_simulation(monkeypatch):
    def reached(*args, **kwargs):
        raise Reached()

    from hfic_drake.runs import compare, sweep
    from hfic_drake.station import simulation
    for module, name in ((simulation, "simulate"), (compare, "compare"),
                         (compare, "speed_curves"), (sweep, "run_sweep")):
        monkeypatch.setattr(module, name, reached)


def _clean(argv, capsys, outcomes) -> None:
    """main(argv) exits 0 or 2 with one error line, or reaches the simulation."""
    try:
        code = main(argv)
    except SystemExit as e:  # the command line's own errors (cli._Parser.error)
        code = e.code
    except Reached:
        outcomes["reached the simulation"] += 1
        capsys.readouterr()
        return
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err, (argv, err)
    assert code in (0, 2), (argv, code, err)
    if code == 2:  # (besides the notes of a slow step: "loading and checking ... ...")
        lines = [line for line in err.splitlines() if not line.endswith(" ...")]
        assert len(lines) == 1 and lines[0].startswith("hfic: error: "), (argv, err)
    outcomes[f"exit {code}"] += 1


@st.composite
def sweep_mutants(draw) -> str:
    """The YAML of a shipped sweep file after one to three mutations (its scenario path
    made absolute, so that the mutant can be written anywhere)."""
    name = draw(st.sampled_from(sorted(SWEEP_BASES)))
    data = copy.deepcopy(SWEEP_BASES[name])
    data["scenario"] = str((diagrams_dir() / "sweeps" / data["scenario"]).resolve())
    for _ in range(draw(st.integers(1, 3))):
        slots = _slots(data, [])
        op = draw(st.sampled_from(["replace", "delete", "add", "add_axis"]))
        if op == "add_axis" and isinstance(data.get("grid"), dict):
            data["grid"][draw(st.sampled_from(DOTTED))] = draw(
                st.lists(_values, min_size=0, max_size=3))
        elif op == "add" or not slots:
            target = draw(st.sampled_from(_mappings(data, []) or [data]))
            target[draw(st.sampled_from(SWEEP_KEYS + DOTTED))] = draw(_text_values)
        else:
            container, key = draw(st.sampled_from(slots))
            if op == "delete" and isinstance(container, dict):
                del container[key]
            else:
                container[key] = draw(_text_values)
    return yaml.safe_dump(data, sort_keys=False)


def test_mutated_sweep_files_fail_cleanly(tmp_path, capsys, no_simulation):
    """A sweep file that passes every check reaches the runs (stood in for here)."""
    path = tmp_path / "mutant_sweep.yaml"
    outcomes = collections.Counter()

    @settings(max_examples=60, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(text=sweep_mutants(), duration=st.sampled_from([None, "0.2", "-1", "nan", "1e9"]))
    def check(text, duration):
        path.write_text(text)
        _clean(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1",
                *(["--duration", duration] if duration else [])], capsys, outcomes)

    check()
    print(f"sweep files: {dict(outcomes)}")
    assert outcomes["exit 2"] >= 10


_variant_texts = st.one_of(
    st.builds(lambda tag, key, value: f"controller: !{tag} {{{key}: {value}}}",
              st.sampled_from(["Conventional", "HybridForceImpedance", "Nope"]),
              st.sampled_from(["kp", "ki", "force_pi", "bogus"]),
              st.sampled_from(["0.1", "-1", ".nan", "1e9", "{kp: 0.2}", "[1, 2]", "x"])),
    st.sampled_from(["controller: !Conventional {}", "", "{}", "duration: -1", "[1, 2]",
                     "speed_scale: 2.0", "variants: {a: b}", "nope: 1", "controller: 3"]),
    st.text(max_size=20))
_variant_flags = st.one_of(
    st.just(None), st.lists(st.sampled_from(NAMES), min_size=0, max_size=4).map(",".join),
    st.sampled_from([",", ",,", " , ", "hybrid,hybrid"]))


@st.composite
def variant_maps(draw) -> str:
    """--scenario-text that replaces the scenario's variants."""
    variants = draw(st.dictionaries(st.sampled_from(NAMES), _variant_texts, max_size=3))
    return yaml.safe_dump({"variants": variants})


def test_variant_maps_and_the_variants_flag_fail_cleanly(tmp_path, capsys, no_simulation):
    outcomes = collections.Counter()
    scenario = str(diagrams_dir() / "circle_flat.yaml")

    @settings(max_examples=60, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(text=st.one_of(variant_maps(), st.just("")), flag=_variant_flags,
           command=st.sampled_from(["compare", "speed-limit"]))
    def check(text, flag, command):
        _clean([command, scenario, "--scenario-text", text, "--out", str(tmp_path),
                "--workers", "0", "--scales", "1.0", *(["--variants", flag] if flag is not None
                                                       else [])]
               if command == "speed-limit" else
               [command, scenario, "--scenario-text", text, "--out", str(tmp_path),
                "--workers", "0", *(["--variants", flag] if flag is not None else [])],
               capsys, outcomes)

    check()
    print(f"variant maps: {dict(outcomes)}")
    assert outcomes["exit 2"] >= 10 and outcomes["reached the simulation"] >= 3


_numbers = st.sampled_from(["1", "0.5", "2.0", "0", "-1", "nan", "inf", "1e400", "20",
                            "20.0001", "x", "", " ", "1e-9", "0x1"])


def test_scales_and_ratio_fail_cleanly(tmp_path, capsys, no_simulation):
    outcomes = collections.Counter()
    scenario = str(diagrams_dir() / "circle_flat.yaml")

    @settings(max_examples=60, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(scales=st.lists(_numbers, min_size=0, max_size=4).map(",".join),
           ratio=st.one_of(st.none(), st.lists(st.sampled_from(NAMES), max_size=3)
                           .map(",".join)))
    def check(scales, ratio):
        _clean(["speed-limit", scenario, "--scales", scales, "--out", str(tmp_path),
                "--workers", "0", *(["--ratio", ratio] if ratio is not None else [])],
               capsys, outcomes)

    check()
    print(f"--scales / --ratio: {dict(outcomes)}")
    assert outcomes["exit 2"] >= 10 and outcomes["reached the simulation"] >= 3


def test_scenario_text_with_each_command_fails_cleanly(tmp_path, capsys, no_simulation):
    """The scenario mutants as --scenario-text on top of a shipped file, for run, compare
    and speed-limit."""
    outcomes = collections.Counter()
    scenario = str(diagrams_dir() / "approach_flat.yaml")

    @settings(max_examples=60, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(text=mutants(), command=st.sampled_from(["run", "compare", "speed-limit"]))
    def check(text, command):
        extra = {"run": [], "compare": ["--workers", "0"],
                 "speed-limit": ["--workers", "0", "--scales", "1.0"]}[command]
        _clean([command, scenario, "--scenario-text", text, "--out", str(tmp_path), *extra],
               capsys, outcomes)

    check()
    print(f"--scenario-text: {dict(outcomes)}")
    assert outcomes["exit 2"] >= 10 and outcomes["reached the simulation"] >= 3


@pytest.mark.parametrize("argv", [
    ["compare", "circle_flat.yaml", "--variants", "hybrid", "--scenario-text",
     "variants: {hybrid: 'controller: !HybridForceImpedance {force_pi: {kp: 0.1}}'}"],
    ["speed-limit", "circle_flat.yaml", "--variants", "hybrid", "--scales", "0.5,1"],
], ids=["compare", "speed-limit"])
def test_a_brief_real_run_of_fuzzed_commands(argv, tmp_path, capsys):
    """The stand-in hides nothing: the same commands, really simulated briefly, exit 0."""
    argv = [argv[0], str(diagrams_dir() / argv[1]), *argv[2:], "--duration", "0.05",
            "--out", str(tmp_path), "--workers", "0"]
    if argv[0] == "speed-limit":  # (its runs last their whole path; a short one here)
        argv[argv.index("--duration"):argv.index("--duration") + 2] = [
            "--scenario-text", "path: !Circle {radius: 0.05, peak_speed: 0.1, revolutions: "
            "0.05, ramp_time: 0.05}\nduration: 0.4\napproach: null\nsettle_time: 0.05"]
    assert main(argv) == 0, capsys.readouterr().err
