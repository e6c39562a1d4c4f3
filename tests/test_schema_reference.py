"""docs/scenario-reference.md is what `hfic schema --markdown` prints from the schema's
declarations, and every field of the schema is declared with its meaning."""

import dataclasses as dc
from pathlib import Path

from hfic_drake.cli import main
from hfic_drake.scenario import schema as sc
from hfic_drake.scenario.loader import dump_scenario
from hfic_drake.scenario.reference import schema_classes, undocumented
from hfic_drake.station.preflight import load_scenario

REFERENCE = Path(__file__).resolve().parents[1] / "docs" / "scenario-reference.md"


def test_the_stored_reference_is_up_to_date(capsys):
    assert main(["schema", "--markdown"]) == 0
    printed = capsys.readouterr().out
    assert printed == REFERENCE.read_text(), (
        "docs/scenario-reference.md is out of date: run "
        "`hfic schema --markdown > docs/scenario-reference.md`")


def test_every_schema_field_is_documented():
    assert undocumented() == [], "declare these fields with scenario.param(..., meaning=...)"


def test_every_declared_range_is_enforced_by_the_loader():
    """Each declared numeric range rejects a value just past its upper bound, naming the
    field: the reference's ranges are the checks (one declaration serves both)."""
    checked = 0
    for cls, _ in schema_classes():
        for f in dc.fields(cls):
            bounds = f.metadata.get("range")
            if not bounds or isinstance(bounds[1], str):
                continue
            node = cls()
            value = getattr(node, f.name)
            setattr(node, f.name, [bounds[1] * 2 + 1] * max(1, len(value))  # (q0: [] or 7)
                    if isinstance(value, list)
                    else type(value)(bounds[1] * 2 + 1) if value is not None
                    else bounds[1] * 2 + 1)
            try:
                sc.check_declared(node, "test", "x")
            except sc.UserError as e:
                assert f"'x.{f.name}" in str(e) and "out of range" in str(e), str(e)
                checked += 1
            else:
                raise AssertionError(f"{cls.__name__}.{f.name}: {bounds} not enforced")
    assert checked >= 50


def test_the_printed_default_scenario_loads_back_as_the_defaults(tmp_path, capsys):
    """`hfic schema > file.yaml` is a scenario file: every field, every tag written."""
    assert main(["schema"]) == 0
    path = tmp_path / "defaults.yaml"
    path.write_text(capsys.readouterr().out)
    assert dump_scenario(load_scenario(path)) == dump_scenario(sc.Scenario())
