"""Reading and checking scenario files: YAML text in, a checked `Scenario` out.

Files are read with `pydrake.common.yaml.yaml_load_typed`; before that, a walk of the YAML
against the schema's dataclasses reports an unknown key, a wrong type, a missing tag or an
oversized input with the file name and the full key path. `validate_scenario` then walks the
typed scenario and calls each dataclass's `validate`, so every user error stops before a
simulation starts; `load_scenario` also checks the scenario against its model files
(preflight.py).
"""

import copy
import dataclasses as dc
import math
import re
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from .schema import Scenario, UserError, check_declared

# Input size limits (docs/scenarios.md, "Limits"): far above any real scenario (the shipped ones are
# under 3 kB), low enough that a wrong file fails at once instead of after minutes.
MAX_TEXT_BYTES = 64 * 1024  # a scenario file or --scenario-text
MAX_ITEMS = 1000  # entries of one YAML list or mapping
MAX_NODES = 20000  # YAML nodes in one text, aliases counted at every use

_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


class _DuplicateKey(yaml.YAMLError):
    pass


class TaggedLoader(yaml.SafeLoader):
    """Reads `!Tag {...}` nodes as (tag, value) pairs so the schema walk can report them, and
    rejects duplicate keys, which YAML would resolve silently (the last one winning)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge" or \
                    not isinstance(key_node, yaml.ScalarNode):
                continue
            if key_node.value in seen:
                raise _DuplicateKey(f"duplicate key '{key_node.value}' at line "
                                    f"{key_node.start_mark.line + 1} (first at line "
                                    f"{seen[key_node.value]}); YAML would keep the last")
            seen[key_node.value] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def _construct_tagged(loader, tag_suffix, node):
    if isinstance(node, yaml.MappingNode):
        value = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return Tagged(tag_suffix, value)


@dc.dataclass
class Tagged:
    tag: str
    value: object


TaggedLoader.add_multi_constructor("!", _construct_tagged)


def _is_number(node) -> bool:
    return not isinstance(node, bool) and isinstance(node, (int, float))


def _short(value, width: int = 80) -> str:
    """repr of a (possibly huge) YAML value for a message."""
    text = repr(value)
    return text if len(text) <= width else text[:width - 5] + " ...]"


def _check_numbers(node, where: str, source: str, length: int | None = None) -> None:
    """`node` is a list of `length` finite numbers (a pose's vectors)."""
    if not isinstance(node, list) or not all(_is_number(x) for x in node) or \
            (length is not None and len(node) != length):
        raise UserError(f"{source}: '{where}' must be a list of {length} numbers, "
                            f"got {_short(node)}")
    for i, x in enumerate(node):
        if not math.isfinite(x):
            raise UserError(f"{source}: '{where}[{i}]' = {x!r} must be finite")


# The rotations of a pose: !Rpy {deg: [r, p, y]}, !AngleAxis {angle_deg, axis}, !Identity {}.
_ROTATION_KEYS = {"Rpy": {"deg"}, "AngleAxis": {"angle_deg", "axis"}, "Identity": set()}


def _check_transform(node, where: str, source: str) -> None:
    """A deterministic pose in the world: `translation` (3 numbers) and a `rotation` tag."""
    if not isinstance(node, dict):
        raise UserError(f"{source}: '{where}' must be a mapping with translation and "
                            f"rotation, got {_short(node)}")
    for key, value in node.items():
        path = f"{where}.{key}"
        if key == "base_frame":
            if value not in (None, "world"):
                raise UserError(f"{source}: '{path}' = {_short(value)}: poses are in the "
                                    "world frame; omit base_frame or write 'world'")
        elif key == "translation":
            if isinstance(value, Tagged):
                raise UserError(f"{source}: '{path}' !{value.tag}: random poses are not "
                                    "supported; write [x, y, z] in metres")
            _check_numbers(value, path, source, 3)
        elif key == "rotation":
            if not isinstance(value, Tagged) or value.tag not in _ROTATION_KEYS:
                got = f"!{value.tag}" if isinstance(value, Tagged) else repr(value)
                raise UserError(
                    f"{source}: '{path}' must be !Rpy {{deg: [roll, pitch, yaw]}}, "
                    f"!AngleAxis {{angle_deg: a, axis: [x, y, z]}} or !Identity {{}}, got {got}")
            fields = value.value or {}
            if not isinstance(fields, dict) or set(fields) != _ROTATION_KEYS[value.tag]:
                raise UserError(
                    f"{source}: '{path}' !{value.tag} takes exactly: "
                    + (", ".join(sorted(_ROTATION_KEYS[value.tag])) or "nothing")
                    + f"; got {_short(fields)}")
            if "deg" in fields:
                _check_numbers(fields["deg"], f"{path}.deg", source, 3)
            if "axis" in fields:
                _check_numbers(fields["axis"], f"{path}.axis", source, 3)
                if not any(fields["axis"]):
                    raise UserError(f"{source}: '{path}.axis' must not be zero")
                _check_numbers([fields["angle_deg"]], f"{path}.angle_deg", source, 1)
        else:
            raise UserError(f"{source}: unknown key '{path}'; a pose takes: base_frame, "
                                "translation, rotation")


def check_yaml_node(node, schema, where: str, source: str, dumped: bool = False) -> None:
    """Raises UserError when `node` (plain YAML data) does not fit `schema`. `dumped`: a
    union's mapping without a tag is its first member, as yaml_dump_typed writes it (a user
    must write the tag)."""
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        if node is None and type(None) in args:
            return
        classes = [a for a in options if dc.is_dataclass(a)]
        if classes:
            if isinstance(node, Tagged):
                match = [c for c in classes if c.__name__ == node.tag]
                if not match:
                    raise UserError(
                        f"{source}: '{where}' has the unknown tag !{node.tag}; allowed: "
                        + ", ".join(f"!{c.__name__}" for c in classes))
                if not isinstance(node.value, dict):
                    raise UserError(
                        f"{source}: '{where}' !{node.tag} needs a mapping of its fields, e.g. "
                        f"!{node.tag} {{}}; got {_short(node.value)}")
                check_yaml_node(node.value, match[0], where, source, dumped)
                return
            if node is None:
                raise UserError(
                    f"{source}: '{where}' must not be null; write one of "
                    + ", ".join(f"!{c.__name__} {{...}}" for c in classes))
            if len(classes) > 1 and node is not None and not dumped:
                raise UserError(
                    f"{source}: '{where}' needs a tag to choose its kind, one of "
                    + ", ".join(f"!{c.__name__}" for c in classes))
            check_yaml_node(node, classes[0], where, source, dumped)
            return
        check_yaml_node(node, options[0], where, source, dumped)
        return
    if schema is Transform:
        _check_transform(node, where, source)
        return
    if isinstance(node, Tagged):
        raise UserError(f"{source}: '{where}' does not take a tag (!{node.tag})")
    if isinstance(node, (dict, list)) and len(node) > MAX_ITEMS:
        raise UserError(f"{source}: '{where}' has {len(node)} entries; at most {MAX_ITEMS} "
                            "are allowed")
    if dc.is_dataclass(schema) or hasattr(schema, "__fields__"):
        # Ours, or Drake's own config types (e.g. MultibodyPlantConfig).
        if not isinstance(node, dict):
            raise UserError(
                f"{source}: '{where}' must be a mapping of {schema.__name__} fields, "
                f"got {_short(node)}")
        if dc.is_dataclass(schema):
            hints = typing.get_type_hints(schema)
            fields = {f.name: hints[f.name] for f in dc.fields(schema)}
        else:
            fields = {f.name: f.type for f in schema.__fields__}
        for key, value in node.items():
            path = f"{where}.{key}" if where else str(key)
            if key not in fields:
                raise UserError(
                    f"{source}: unknown key '{path}'; {schema.__name__} takes: "
                    + ", ".join(fields))
            check_yaml_node(value, fields[key], path, source, dumped)
        return
    if origin is dict:
        if not isinstance(node, dict):
            raise UserError(f"{source}: '{where}' must be a mapping, got {_short(node)}")
        for key, item in node.items():
            check_yaml_node(key, args[0], f"{where} key", source, dumped)
            check_yaml_node(item, args[1], f"{where}.{key}", source, dumped)
        return
    if origin is list:
        if not isinstance(node, list):
            raise UserError(f"{source}: '{where}' must be a list, got {_short(node)}")
        for i, item in enumerate(node):
            check_yaml_node(item, args[0], f"{where}[{i}]", source, dumped)
        return
    if schema is bool:
        if not isinstance(node, bool):
            raise UserError(
                f"{source}: '{where}' must be true or false, got {_short(node)}")
        return
    if schema is float:
        # YAML 1.1 reads 1e5 (no dot) as a string; Drake's parser reads it as the number.
        if not (_is_number(node) or (isinstance(node, str) and _NUMBER.fullmatch(node))):
            raise UserError(f"{source}: '{where}' must be a number, got {_short(node)} "
                                "(write e.g. 1.5, 1.0e5 or 100000)")
        return
    if schema is int:
        if isinstance(node, bool) or not isinstance(node, int):
            raise UserError(f"{source}: '{where}' must be an integer, got {_short(node)}")
        return
    if schema is str:
        if not isinstance(node, str):
            raise UserError(f"{source}: '{where}' must be a string, got {_short(node)}")
        return


def _count_nodes(data, limit: int) -> int:
    """The number of YAML nodes in `data` (a shared alias counted at each use), stopping at
    `limit` + 1 so that an alias bomb costs nothing."""
    count, stack = 0, [data]
    while stack and count <= limit:
        node = stack.pop()
        count += 1
        if isinstance(node, Tagged):
            stack.append(node.value)
        elif isinstance(node, dict):
            stack.extend(node.keys())
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    return count


def yaml_problem(e: yaml.YAMLError) -> str:
    """PyYAML's error on one line: the problem and where (its own text spans several lines,
    with a caret drawing)."""
    mark = getattr(e, "problem_mark", None)
    where = "" if mark is None else f" at line {mark.line + 1}, column {mark.column + 1}"
    problem = getattr(e, "problem", None) or str(e)
    context = getattr(e, "context", None)
    return " ".join((f"{problem}{where}" + (f" ({context})" if context else "")).split())


def load_yaml(text: str, source: str, schema, defaults=None, empty=None,
              dumped: bool = False):
    """The one reader of the package's YAML files (scenarios, scenario texts, sweep files):
    `text` checked (size, NUL bytes, syntax, duplicate keys, nesting, node count) and walked
    against the dataclass `schema` (`check_yaml_node`), then read by Drake's
    `yaml_load_typed` on top of `defaults` (a mapping's entries replace the defaults' instead
    of adding to them). An empty text gives `defaults`, or the UserError `empty` if given;
    `dumped`: the text is `dump_scenario`'s (see `check_yaml_node`). Raises UserError
    naming `source`."""
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_TEXT_BYTES:
        raise UserError(f"{source}: {size} bytes of YAML; at most {MAX_TEXT_BYTES} are "
                            "allowed")
    if "\x00" in text:
        raise UserError(f"{source}: contains NUL bytes; the file must be YAML text")
    try:
        data = yaml.load(text, Loader=TaggedLoader)
    except _DuplicateKey as e:
        raise UserError(f"{source}: {e}") from None
    except yaml.YAMLError as e:
        raise UserError(f"{source}: not valid YAML: {yaml_problem(e)}") from None
    except RecursionError:
        raise UserError(f"{source}: the YAML is nested too deeply") from None
    if data is None:
        if empty is not None:
            raise empty
        return schema() if defaults is None else defaults
    if not isinstance(data, dict):
        raise UserError(f"{source}: a {schema.__name__} must be a mapping of its fields, "
                            f"got {type(data).__name__}")
    if _count_nodes(data, MAX_NODES) > MAX_NODES:
        raise UserError(f"{source}: more than {MAX_NODES} YAML nodes (aliases counted at "
                            f"each use); that is not a {schema.__name__}")
    check_yaml_node(data, schema, "", source, dumped)
    try:
        return yaml_load_typed(schema=schema, data=text,
                               **({} if defaults is None else {"defaults": defaults}),
                               allow_schema_with_no_yaml=True, retain_map_defaults=False)
    except (RuntimeError, ValueError, TypeError, yaml.YAMLError) as e:
        raise UserError(f"{source}: {e}") from None


def scenario_from_text(text: str, source: str = "scenario text",
                       defaults: Scenario | None = None, *, empty_ok: bool = True,
                       dumped: bool = False) -> Scenario:
    """The one way from YAML text to a checked Scenario: `text` applied on top of (a copy of)
    `defaults` (the schema's defaults if None) by `load_yaml`, then `validate_scenario`.
    `dumped`: `text` is `dump_scenario`'s (a sweep's or a worker's task)."""
    empty = None if empty_ok else UserError(
        f"{source}: the file is empty (no scenario fields); write {{}} to run the defaults")
    scenario = load_yaml(text, source, Scenario,
                         Scenario() if defaults is None else copy.deepcopy(defaults), empty,
                         dumped)
    validate_scenario(scenario, source)
    return scenario


def apply_scenario_text(scenario: Scenario, text: str, source: str) -> Scenario:
    """A copy of `scenario` with the YAML `text` applied on top, checked."""
    return scenario_from_text(text, source, scenario)


def dump_scenario(s: Scenario) -> str:
    """The YAML of `s` that `apply_scenario_text(Scenario(), text)` reads back into an equal
    scenario (yaml_dump_typed leaves out a null field of one dataclass, which would then load
    as its default; it writes the null of a union, `torque_loop`)."""
    text = yaml_dump_typed(s)
    nulls = [f.name for f in dc.fields(s) if getattr(s, f.name) is None
             and not re.search(rf"^{f.name}:", text, re.MULTILINE)]
    return text + "".join(f"{name}: null\n" for name in nulls)


def differences(node, default) -> dict:
    """The fields of the dataclass `node` whose values differ from those of `default` (of the
    same type), as plain data: a nested dataclass by its own differences, a union's member
    of another type than the default's by {"!Tag": its differences from that type's
    defaults}, any other value as itself (a pose as its YAML). A field that holds its
    default is left out, so a field added to the schema with its default changes nothing."""
    out = {}
    for f in dc.fields(node):
        value, base = getattr(node, f.name), getattr(default, f.name)
        if dc.is_dataclass(value) and type(value) is type(base):
            changed = differences(value, base)
            if changed:
                out[f.name] = changed
        elif dc.is_dataclass(value):
            out[f.name] = {f"!{type(value).__name__}": differences(value, type(value)())}
        elif dc.is_dataclass(base) or _plain(value) != _plain(base):
            out[f.name] = _plain(value)
    return out


def _plain(value):
    return yaml_dump_typed(value) if isinstance(value, Transform) else value


def read_scenario_file(path: Path, what: str = "scenario file") -> str:
    """The text of a scenario file (or of a sweep file, `what`), or a UserError saying
    why it is not one."""
    if path.is_dir():
        raise UserError(f"{path}: is a folder, not a {what}")
    if not path.is_file():
        raise UserError(f"{path}: no such {what}")
    size = path.stat().st_size
    if size > MAX_TEXT_BYTES:
        raise UserError(f"{path}: {size} bytes; a {what} may have at most "
                            f"{MAX_TEXT_BYTES}")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise UserError(f"{path}: not a text file (not UTF-8 at byte {e.start})") from None
    except OSError as e:
        raise UserError(f"{path}: cannot be read: {e.strerror}") from None
    return text


def scenario_source(path: str | Path | None, scenario_text: str) -> str:
    """How messages name a scenario read from `path` with `scenario_text` on top."""
    if path is None:
        return "--scenario-text" if scenario_text else "scenario"
    return f"{path} with --scenario-text" if scenario_text else str(path)


def read_scenario(path: str | Path | None = None, scenario_text: str = "") -> Scenario:
    """Reads a scenario file (or the defaults when `path` is None), then applies
    `scenario_text` (YAML) on top, and checks the ranges (`validate_scenario`) and the
    variants' names; the checks against the model files are `preflight.load_scenario`'s.

    The file must be valid on its own, so that an error is blamed on where it is written:
    the file, or --scenario-text."""
    scenario = Scenario()
    source = scenario_source(path, scenario_text)
    if path is not None:
        path = Path(path)
        scenario = scenario_from_text(read_scenario_file(path), str(path), empty_ok=False)
    if scenario_text:
        scenario = scenario_from_text(scenario_text, "--scenario-text", scenario)
    if path is None and not scenario_text:
        validate_scenario(scenario, source)
    for name in scenario.variants:
        if not name.strip() or "," in name:
            raise UserError(f"{source}: variant name {name!r} must be non-empty and have "
                                "no comma (--variants takes a comma-separated list)")
    return scenario


def validate_scenario(s: Scenario, source: str = "scenario") -> None:
    """Range checks of every number a user sets: each dataclass of the scenario validates its
    own fields (`validate(source, where)`, `where` its dotted path), the scenario last with
    the checks that span several fields. Raises UserError naming the field."""

    def walk(node, where: str) -> None:
        for field in dc.fields(node):
            value = getattr(node, field.name)
            if dc.is_dataclass(value):
                walk(value, f"{where}.{field.name}" if where else field.name)
        check_declared(node, source, where)
        if hasattr(node, "validate"):
            node.validate(source, where)

    walk(s, "")
