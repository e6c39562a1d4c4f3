"""Dotted overrides of a scenario's scalar fields: `with_overrides(s, {"controller.kp": 0.5})`.

The one way the sweeps, the speed-limit search, the variants' parameters and the tuning
notebook set a single value deep inside a scenario. A path names dataclass fields separated
by dots, with `[i]` for an element of a list (`path.amplitude_uv[0]`); it must end on a
scalar (a number, a flag or a string). A field of a tagged union is looked up in the member
the scenario holds, so `controller.kp` is an error on a `!HybridForceImpedance` controller,
and the message says which member has it.
"""

import copy
import dataclasses as dc
import re
import typing

from .schema import Scenario, UserError

from .loader import validate_scenario

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


def _fields(obj) -> dict:
    """Field name -> declared type, of a dataclass or of one of Drake's config structs."""
    if dc.is_dataclass(obj):
        return typing.get_type_hints(type(obj))
    return {f.name: f.type for f in getattr(type(obj), "__fields__", ())}


def _union_members(declared) -> list:
    return [a for a in typing.get_args(declared) if dc.is_dataclass(a)]


def _describe(obj) -> str:
    return f"!{type(obj).__name__}" if dc.is_dataclass(obj) else type(obj).__name__


def _convert(value, declared, path: str, source: str):
    """`value` as the field's type (an int is a valid float); UserError otherwise."""
    if declared is bool:
        if isinstance(value, bool):
            return value
    elif declared is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif declared is int:
        if isinstance(value, (int, float)) and not isinstance(value, bool) and \
                float(value).is_integer():
            return int(value)
    elif declared is str:
        if isinstance(value, str):
            return value
    else:
        raise UserError(f"{source}: '{path}' is not a scalar field (it holds a "
                            f"{getattr(declared, '__name__', declared)}); name one of its "
                            "fields")
    raise UserError(f"{source}: '{path}' takes a {declared.__name__}, got {value!r}")


def _set_field(scenario: Scenario, path: str, value, source: str = "overrides") -> None:
    """Sets the scalar at dotted `path` of `scenario` in place (checked against the schema,
    not against the ranges: `with_overrides` validates the result)."""
    parent, declared = scenario, Scenario
    segments = path.split(".")
    walked = []
    for depth, segment in enumerate(segments):
        match = _SEGMENT.match(segment)
        if match is None:
            raise UserError(f"{source}: '{path}' is not a dotted field path "
                                "(e.g. controller.kp or path.amplitude_uv[0])")
        name, index = match.group(1), match.group(2)
        where = ".".join(walked) or "the scenario"
        if parent is None:
            raise UserError(f"{source}: '{path}': '{where}' is null in this scenario, "
                                "so it has no fields to set")
        fields = _fields(parent)
        if name not in fields:
            owners = [c.__name__ for c in _union_members(declared)
                      if name in {f.name for f in dc.fields(c)}]
            hint = (f"; '{name}' is a field of " + ", ".join(f"!{o}" for o in owners)
                    if owners else "")
            raise UserError(
                f"{source}: unknown key '{path}': '{where}' is {_describe(parent)}, which "
                f"takes: {', '.join(fields)}{hint}")
        declared = fields[name]
        walked.append(segment)
        last = depth == len(segments) - 1
        if index is not None:
            items = getattr(parent, name)
            if typing.get_origin(declared) is not list:
                raise UserError(f"{source}: '{path}': '{name}' is not a list")
            if int(index) >= len(items):
                raise UserError(f"{source}: '{path}': '{name}' has {len(items)} "
                                    f"elements (indices 0 to {len(items) - 1})")
            if not last:
                raise UserError(f"{source}: '{path}': a list element has no fields")
            items[int(index)] = _convert(value, typing.get_args(declared)[0], path, source)
            return
        if last:
            if typing.get_origin(declared) is list:
                raise UserError(f"{source}: '{path}' is a list; set one element, e.g. "
                                    f"'{path}[0]'")
            setattr(parent, name, _convert(value, declared, path, source))
            return
        parent = getattr(parent, name)


def with_overrides(scenario: Scenario, overrides: dict, source: str = "overrides") -> Scenario:
    """A copy of `scenario` with each dotted path of `overrides` set to its value, validated
    (UserError names `source`, the path and what is allowed)."""
    result = copy.deepcopy(scenario)
    for path, value in overrides.items():
        _set_field(result, path, value, source)
    validate_scenario(result, source)
    return result


def get_field(scenario: Scenario, path: str):
    """The value at the dotted `path` (as `with_overrides` names it) of `scenario`."""
    value = scenario
    for segment in path.split("."):
        match = _SEGMENT.match(segment)
        if match is None or not hasattr(value, match.group(1)):
            raise UserError(f"'{path}' names no field of this scenario")
        value = getattr(value, match.group(1))
        if match.group(2) is not None:
            value = value[int(match.group(2))]
    return value


def copy_field(target: Scenario, source: Scenario, path: str) -> None:
    """Sets the field at the dotted `path` (of any type: a whole sub-structure too) of
    `target`, in place, to a copy of `source`'s (e.g. one imperfection of a preset)."""
    *parents, name = path.split(".")
    for part in parents:
        target, source = getattr(target, part), getattr(source, part)
    setattr(target, name, copy.deepcopy(getattr(source, name)))
