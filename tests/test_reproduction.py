"""REPRODUCTION.md is exactly what the stored results give (it cannot drift from them), every
verdict in it is what its written criterion gives on the stored tables (a "no" is allowed),
the criteria's own evaluator agrees with Python's on them, a further arm is one catalog entry,
and the stored results are what the code simulates."""

import json
import re
import shutil
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from hfic_drake import cli
from hfic_drake.runs.compare import compare
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario
from hfic_drake.studies import catalog, criteria, render, runner, tables, tuning
from hfic_drake.studies.criteria import Claim, Criterion


def test_document_matches_the_stored_results():
    assert cli.main(["reproduce", "--check"]) == 0


def test_the_module_entry_is_hfic_reproduce():
    """`python -m hfic_drake.reproduction` is the same command: the same flags, the same
    one-line user error before anything runs."""
    done = subprocess.run([sys.executable, "-m", "hfic_drake.reproduction", "--run", "--only",
                           "exp9_nothing"], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.startswith("hfic: error: --only: unknown ['exp9_nothing']; known: ")
    assert "panda/exp3_cylinder_fast" in done.stderr


def _attributes(value):
    """JSON objects as attribute access, independently of the module under test."""
    if isinstance(value, dict):
        return type("Table", (), {k: _attributes(v) for k, v in value.items()})
    if isinstance(value, list):
        return [_attributes(v) for v in value]
    return value


def _claim_rows(text: str) -> list[str]:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if "criterion (all must hold)" in line) + 2
    end = next(i for i in range(start, len(lines)) if not lines[i].startswith("| "))
    return lines[start:end]


def test_an_interrupted_reproduction_exits_130_and_keeps_the_documents(monkeypatch, capsys):
    """A signal during a run of `hfic reproduce --run` ends the command like every hfic
    command's (exit 130, one line), before any document is written."""
    from hfic_drake.station.simulation import Interrupted

    def interrupted(**_):
        raise Interrupted(SimpleNamespace(stop_reason="interrupted by SIGINT at t = 0.2 s"))

    monkeypatch.setattr(runner, "run_all", interrupted)
    written = []
    monkeypatch.setattr(catalog.Path, "write_text", lambda *a, **k: written.append(a))
    assert cli.main(["reproduce", "--run", "--only", "sim1_circle_flat"]) == 130
    assert capsys.readouterr().err == ("hfic: interrupted by SIGINT at t = 0.2 s; the sweeps' "
                                       "finished runs are kept (run again to resume)\n")
    assert written == []


def test_every_verdict_is_what_its_written_criterion_gives():
    """The rule, re-evaluated from the document's own cells: undecided when a compared run's
    `within_envelope` condition fails, else yes exactly when every criterion holds."""
    stored = {alias: catalog.RESULTS / f"{name}.json" for alias, name in catalog.TABLES.items()}
    tables = {alias: _attributes(json.loads(path.read_text()))
              for alias, path in stored.items() if path.is_file()}
    # The robustness study's three claims, and the second arm's three, are rows once all
    # their tables are stored.
    groups = catalog.optional_tables()
    assert set(groups) == {"robustness", *(arm.key for arm in catalog.ARMS)}
    robust = set(groups["robustness"]) <= set(tables)
    # Each arm's claims: Exp. 1's one, Exp. 3's two.
    arms = sum(("exp1" in arm.experiments) + 2 * ("exp3" in arm.experiments)
               for arm in catalog.ARMS if set(groups[arm.key]) <= set(tables))
    rows = _claim_rows(catalog.DOCUMENT.read_text())
    assert len(rows) == 7 + 3 * robust + arms
    assert arms == 3  # the Panda's tables are stored
    optional = {alias for group in groups.values() for alias in group}
    assert set(tables) | optional == set(stored)
    verdicts = []
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        conditions = re.findall(r"`([^`]+)`", cells[1])
        criteria = re.findall(r"`([^`]+)`", cells[2])
        assert criteria, row
        assert all(c.endswith(".within_envelope") for c in conditions), row
        assert conditions or cells[1] == "always", row
        if not all(_python_eval(c, tables) for c in conditions):
            expected = "undecided"
        else:
            expected = "yes" if all(_python_eval(c, tables) for c in criteria) else "**no**"
        assert cells[4] == expected, row
        verdicts.append(expected)
    # Every conventional form of Exp. 1 reaches a joint-velocity limit: the rule applies there.
    assert verdicts[2] == "undecided"


def test_a_claim_whose_compared_run_left_the_envelope_is_undecided():
    """The rule on a claim of its own: the same criteria give yes, no or undecided."""
    x = SimpleNamespace(e=1.0, within_envelope=True)
    y = SimpleNamespace(e=2.0, within_envelope=True)
    tables = {"a": SimpleNamespace(x=x, y=y)}
    claim = Claim("c", ["a.x.e < a.y.e"], "", "", compared=["a.x", "a.y"])
    assert claim.verdict(tables) == criteria.YES
    x.e = 3.0
    assert claim.verdict(tables) == criteria.NO
    y.within_envelope, y.envelope_violation = False, "joint velocity"
    assert claim.verdict(tables) == criteria.UNDECIDED
    assert "a.y left the envelope (joint velocity)" in claim.reason(tables)


def test_the_scenario_files_carry_the_gains_their_tuning_sweeps_chose():
    for name, (scenario, variant) in catalog.TUNING.items():
        chosen, _ = tuning.tuned_gains(catalog.RESULTS, name)
        assert tuning.scenario_gains(name) == chosen, (scenario, variant)
        text = (diagrams_dir() / f"{scenario}.yaml").read_text()
        line = next(line for line in text.splitlines() if line.strip().startswith(variant))
        comment = text.splitlines()[text.splitlines().index(line) - 1]
        assert f"sweeps/{name}.yaml" in comment, f"{scenario}: {variant} names no sweep"


def test_a_short_resimulation_matches_the_stored_result_bit_for_bit(tmp_path):
    """0.5 s of Sim. 1's hybrid run, through the same entry point as `--run`, gives the
    logs that the stored run gave over the same window (deterministic simulation)."""
    name, variant, duration = catalog.REFERENCE_RUN
    scenario = load_scenario(diagrams_dir() / f"{name}.yaml", f"duration: {duration}")
    (result, _), = compare(scenario, [variant], progress=False, log=lambda *_: None).values()
    stored = np.load(catalog.RESULTS / f"{name}_{variant}_{duration}s.npz")
    for name in catalog.REFERENCE_LOGS:
        assert np.array_equal(getattr(result, name), stored[name]), name


def test_every_tuning_choice_is_interior_or_at_the_validators_limit():
    """The edge rule holds for every stored tuning sweep: widening its grid once more would
    add nothing."""
    for name in catalog.TUNING:
        grid = tuning.tuning_grid(catalog.RESULTS, name)
        chosen, _ = tuning.tuned_gains(catalog.RESULTS, name)
        assert tuning.widened_grid(name, grid, chosen) == grid, name


def test_the_edge_rule_widens_past_an_edge_up_to_the_validators_limit():
    kp, ki = "controller.force_pi.kp", "controller.force_pi.ki"
    grid = {kp: [0.0, 0.3, 1.0, 3.0], ki: [0.0, 10.0, 30.0, 100.0]}
    widened = tuning.widened_grid("sim1_hybrid_pi_tuning", grid, {kp: 3.0, ki: 0.0})
    assert widened == {kp: [0.0, 0.3, 1.0, 3.0, 10.0], ki: grid[ki]}
    # 30 and 3000 lie outside the validator's ranges (kp <= 10, ki <= 1000).
    top = {kp: [1.0, 3.0, 10.0], ki: [100.0, 300.0, 1000.0]}
    assert tuning.widened_grid("sim1_hybrid_pi_tuning", top, {kp: 10.0, ki: 1000.0}) \
        == top
    assert tuning.widened_grid("sim1_hybrid_pi_tuning", top, {kp: 1.0, ki: 100.0}) \
        == {kp: [0.3, 1.0, 3.0, 10.0], ki: [30.0, 100.0, 300.0, 1000.0]}


def test_the_sensitivity_setups_run_exp3s_own_controllers():
    """Both controllers of the like-for-like ratio: on the baseline setup, the sensitivity
    study's runs are Exp. 3's `conventional` and `hybrid` variants exactly."""
    import dataclasses as dc

    from hfic_drake.runs.compare import variant_scenario
    from hfic_drake.scenario.loader import dump_scenario

    exp3 = load_scenario(diagrams_dir() / f"{catalog.SPEED}.yaml")
    for study, variant in ((catalog.SENSITIVITY, "conventional"),
                           (catalog.SENSITIVITY_HYBRID, "hybrid")):
        setup = variant_scenario(runner.sensitivity_scenario(study), "baseline")
        assert dump_scenario(dc.replace(setup, variants={})) == \
            dump_scenario(dc.replace(variant_scenario(exp3, variant), variants={})), study


def _python_eval(text: str, tables: dict) -> bool:
    """The criteria's former evaluation, kept here as the reference."""
    return bool(eval(text, {"__builtins__": {}, "abs": abs, "min": min}, tables))  # noqa: S307


def test_the_criteria_evaluator_gives_pythons_verdicts_on_the_stored_tables():
    """Every criterion and condition of every claim (13 claims, with the robustness study's
    and the Panda's) holds on the stored tables exactly when Python's eval says it does."""
    stored = tables.stored_tables()
    claims = criteria.claims(stored)
    assert len(claims) == 13
    checked = [c for claim in claims for c in (*claim.conditions, *claim.criteria)]
    assert len(checked) > 60
    for c in checked:
        assert c.holds(stored) == _python_eval(c.text, stored), c.text
    # Both outcomes occur, so the agreement is not that of a constant.
    assert {c.holds(stored) for c in checked} == {True, False}


@pytest.mark.parametrize("text, x, expected", [
    ("a.x is None or a.x < 1", None, True), ("a.x is None or a.x < 1", 2.0, False),
    ("a.x is not None and 1 < a.x <= 3", 3.0, True), ("1 < a.x <= 3", 1.0, False),
    ("abs(a.x - 2.9) <= 0.25 * 2.9", 2.3, True), ("min(a.x, 4) / 2 == 1.5", 3.0, True),
    ("not a.x >= -1", -2.0, True), ("a.x - 1 - 1 == 0", 2.0, True),
])
def test_a_criterion_means_what_python_would(text, x, expected):
    t = {"a": SimpleNamespace(x=x)}
    assert Criterion(text).holds(t) is expected
    assert _python_eval(text, t) is expected
    assert str(Criterion(text)) == text


@pytest.mark.parametrize("text", [
    "__import__('os').system('true')", "a.__class__", "a.x[0] > 1", "a.x == 'one'",
    "len(a.x) > 1", "(lambda: 1)() == 1", "[v for v in a] == []", "a.x > ", "min(a.x, key=abs)",
])
def test_anything_outside_the_criteria_form_is_refused_when_written(text):
    with pytest.raises(ValueError, match="criterion"):
        Criterion(text)


def _third_arm():
    return catalog.Arm("iiwa", "iiwa", "On a third arm", ("exp1", "exp3"),
                       "The KUKA iiwa (a test's arm) runs Exp. 1 and Exp. 3.")


def test_a_third_arm_is_one_catalog_entry(tmp_path):
    """With one more Arm entry (here given the Panda's tables as its own), the tuning sweeps,
    the tables, the gating, the claims and the document's section all follow; before its
    tables are stored, its section says so and it adds no claim."""
    arm = _third_arm()
    arms = (*catalog.ARMS, arm)
    assert {k: v for k, v in catalog.tuning_sweeps(arms).items() if k not in catalog.TUNING} \
        == {f"iiwa_exp{n}_{v}_pi_tuning": (f"iiwa/{s}", f"{v}_pi")
            for n, s in ((1, "exp1_figure_eight_flat"), (3, "exp3_cylinder_fast"))
            for v in ("conventional", "hybrid")}
    assert catalog.optional_tables(arms)["iiwa"] == {
        "iiwa_exp1": "iiwa/exp1_figure_eight_flat", "iiwa_exp3": "iiwa/exp3_cylinder_fast",
        "iiwa_exp3_speed": "iiwa/exp3_cylinder_fast_speed_curves"}
    shutil.copytree(catalog.RESULTS, tmp_path, dirs_exist_ok=True,
                    ignore=shutil.ignore_patterns("robustness", "*.png", "*.npz"))
    absent = render.render(tmp_path, arms)
    assert len(_claim_rows(absent)) == 13
    assert absent.split("## On a third arm\n")[1].split("\n## ")[0].strip().endswith(
        "Not run yet.")
    shutil.copytree(tmp_path / "panda", tmp_path / "iiwa")
    document = render.render(tmp_path, arms)
    rows = _claim_rows(document)
    assert len(rows) == 16
    panda = [r for r in rows if r.startswith("| Panda, ")]
    iiwa = [r for r in rows if r.startswith("| iiwa, ")]
    assert [r.replace("panda", "iiwa").replace("| Panda, ", "| iiwa, ") for r in panda] == iiwa
    assert [r.split(" | ")[4] for r in iiwa] == [r.split(" | ")[4] for r in panda]
    section = document.split("## On a third arm\n")[1].split("\n## ")[0]
    assert "`hfic reproduce --tune --run --only iiwa/exp1_figure_eight_flat," \
        "iiwa/exp3_cylinder_fast`" in section
    assert "on the tables `iiwa_exp1`, `iiwa_exp3` and `iiwa_exp3_speed`" in section
    assert "| variant | Exp. 1 LWR | Exp. 1 iiwa | Exp. 3 LWR | Exp. 3 iiwa |" in section
    assert "### Speed curves of iiwa/exp3_cylinder_fast" in section
    assert ("| `diagrams/sweeps/iiwa_exp1_hybrid_pi_tuning.yaml` | iiwa/exp1_figure_eight_flat: "
            "hybrid_pi | - | not run yet | - |") in document
