"""REPRODUCTION.md is exactly what the stored results give (it cannot drift from them), every
verdict in it is what its written criterion gives on the stored tables (a "no" is allowed),
and the stored results are what the code simulates."""

import json
import re
from types import SimpleNamespace

import numpy as np
from hfic_drake.runs.compare import compare
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario
from hfic_drake.studies import reproduction


def test_document_matches_the_stored_results():
    assert reproduction.main(["--check"]) == 0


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


def test_every_verdict_is_what_its_written_criterion_gives():
    """The rule, re-evaluated from the document's own cells: undecided when a compared run's
    `within_envelope` condition fails, else yes exactly when every criterion holds."""
    stored = {alias: reproduction.RESULTS / f"{name}.json"
              for alias, name in reproduction.TABLES.items()}
    tables = {alias: _attributes(json.loads(path.read_text()))
              for alias, path in stored.items() if path.is_file()}
    # The robustness study's three claims, and the second arm's three, are rows once all
    # their tables are stored.
    robust = set(reproduction.ROBUSTNESS_TABLES) <= set(tables)
    panda = set(reproduction.PANDA_TABLES) <= set(tables)
    rows = _claim_rows(reproduction.DOCUMENT.read_text())
    assert len(rows) == 7 + 3 * robust + 3 * panda
    optional = set(reproduction.ROBUSTNESS_TABLES) | set(reproduction.PANDA_TABLES)
    assert set(tables) | optional == set(stored)
    verdicts = []
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        conditions = re.findall(r"`([^`]+)`", cells[1])
        criteria = re.findall(r"`([^`]+)`", cells[2])
        assert criteria, row
        assert all(c.endswith(".within_envelope") for c in conditions), row
        assert conditions or cells[1] == "always", row
        judge = lambda c: eval(c, {"__builtins__": {}, "abs": abs, "min": min}, tables)  # noqa: E731
        if not all(judge(c) for c in conditions):
            expected = "undecided"
        else:
            expected = "yes" if all(judge(c) for c in criteria) else "**no**"
        assert cells[4] == expected, row
        verdicts.append(expected)
    # Every conventional form of Exp. 1 reaches a joint-velocity limit: the rule applies there.
    assert verdicts[2] == "undecided"


def test_a_claim_whose_compared_run_left_the_envelope_is_undecided():
    """The rule on a claim of its own: the same criteria give yes, no or undecided."""
    x = SimpleNamespace(e=1.0, within_envelope=True)
    y = SimpleNamespace(e=2.0, within_envelope=True)
    tables = {"a": SimpleNamespace(x=x, y=y)}
    claim = reproduction.Claim("c", ["a.x.e < a.y.e"], "", "", compared=["a.x", "a.y"])
    assert claim.verdict(tables) == reproduction.YES
    x.e = 3.0
    assert claim.verdict(tables) == reproduction.NO
    y.within_envelope, y.envelope_violation = False, "joint velocity"
    assert claim.verdict(tables) == reproduction.UNDECIDED
    assert "a.y left the envelope (joint velocity)" in claim.reason(tables)


def test_the_scenario_files_carry_the_gains_their_tuning_sweeps_chose():
    for name, (scenario, variant) in reproduction.TUNING.items():
        chosen, _ = reproduction.tuned_gains(reproduction.RESULTS, name)
        assert reproduction.scenario_gains(name) == chosen, (scenario, variant)
        text = (diagrams_dir() / f"{scenario}.yaml").read_text()
        line = next(line for line in text.splitlines() if line.strip().startswith(variant))
        comment = text.splitlines()[text.splitlines().index(line) - 1]
        assert f"sweeps/{name}.yaml" in comment, f"{scenario}: {variant} names no sweep"


def test_a_short_resimulation_matches_the_stored_result_bit_for_bit(tmp_path):
    """0.5 s of Sim. 1's hybrid run, through the same entry point as `--run`, gives the
    logs that the stored run gave over the same window (deterministic simulation)."""
    name, variant, duration = reproduction.REFERENCE_RUN
    scenario = load_scenario(diagrams_dir() / f"{name}.yaml", f"duration: {duration}")
    (result, _), = compare(scenario, [variant], progress=False, log=lambda *_: None).values()
    stored = np.load(reproduction.RESULTS / f"{name}_{variant}_{duration}s.npz")
    for name in reproduction.REFERENCE_LOGS:
        assert np.array_equal(getattr(result, name), stored[name]), name


def test_every_tuning_choice_is_interior_or_at_the_validators_limit():
    """The edge rule holds for every stored tuning sweep: widening its grid once more would
    add nothing."""
    for name in reproduction.TUNING:
        grid = reproduction.tuning_grid(reproduction.RESULTS, name)
        chosen, _ = reproduction.tuned_gains(reproduction.RESULTS, name)
        assert reproduction.widened_grid(name, grid, chosen) == grid, name


def test_the_edge_rule_widens_past_an_edge_up_to_the_validators_limit():
    kp, ki = "controller.force_pi.kp", "controller.force_pi.ki"
    grid = {kp: [0.0, 0.3, 1.0, 3.0], ki: [0.0, 10.0, 30.0, 100.0]}
    widened = reproduction.widened_grid("sim1_hybrid_pi_tuning", grid, {kp: 3.0, ki: 0.0})
    assert widened == {kp: [0.0, 0.3, 1.0, 3.0, 10.0], ki: grid[ki]}
    # 30 and 3000 lie outside the validator's ranges (kp <= 10, ki <= 1000).
    top = {kp: [1.0, 3.0, 10.0], ki: [100.0, 300.0, 1000.0]}
    assert reproduction.widened_grid("sim1_hybrid_pi_tuning", top, {kp: 10.0, ki: 1000.0}) \
        == top
    assert reproduction.widened_grid("sim1_hybrid_pi_tuning", top, {kp: 1.0, ki: 100.0}) \
        == {kp: [0.3, 1.0, 3.0, 10.0], ki: [30.0, 100.0, 300.0, 1000.0]}


def test_the_sensitivity_setups_run_exp3s_own_controllers():
    """Both controllers of the like-for-like ratio: on the baseline setup, the sensitivity
    study's runs are Exp. 3's `conventional` and `hybrid` variants exactly."""
    import dataclasses as dc

    from hfic_drake.runs.compare import variant_scenario
    from hfic_drake.scenario.loader import dump_scenario

    exp3 = load_scenario(diagrams_dir() / f"{reproduction.SPEED}.yaml")
    for study, variant in ((reproduction.SENSITIVITY, "conventional"),
                           (reproduction.SENSITIVITY_HYBRID, "hybrid")):
        setup = variant_scenario(reproduction.sensitivity_scenario(study), "baseline")
        assert dump_scenario(dc.replace(setup, variants={})) == \
            dump_scenario(dc.replace(variant_scenario(exp3, variant), variants={})), study
