"""The output rule of docs/cli.md ("Where results go"): the names hfic chooses carry a hash
of the effective scenario, so different runs never share a file; an existing file is never
replaced without --overwrite; every log says what produced it."""

import dataclasses as dc

import numpy as np

from hfic_drake.cli import main
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.results import SimulationResult, scenario_hash

SCENARIO = str(diagrams_dir() / "exp3_cylinder_fast.yaml")


def test_two_different_runs_keep_two_logs_and_a_repeat_is_refused(tmp_path, capsys):
    base = ["run", SCENARIO, "--duration", "0.05", "--out", str(tmp_path)]
    assert main(base) == 0
    assert main(base + ["--scenario-text", "controller: !Conventional {}"]) == 0
    logs = sorted(tmp_path.glob("*.npz"))
    print("\n".join(p.name for p in logs))
    assert [p.name.rsplit("_", 1)[0] for p in logs] == [
        "exp3_cylinder_fast_conventional", "exp3_cylinder_fast_hybrid_force_impedance"]
    conventional, hybrid = map(SimulationResult.load, logs)
    assert (conventional.controller, hybrid.controller) == (
        "ConventionalController", "HybridForceImpedanceController")
    for path, log in zip(logs, (conventional, hybrid)):  # the name's hash is the log's
        assert path.stem.endswith(scenario_hash(log.scenario_yaml))
        assert "hfic_drake 0." in log.produced_by() and "Drake 1." in log.produced_by()
    assert "!Conventional" in conventional.scenario_yaml
    before = {p: p.stat().st_mtime_ns for p in logs}
    capsys.readouterr()

    assert main(base) == 2  # the identical command: refused before any simulation
    err = capsys.readouterr().err
    assert err.count("hfic: error:") == 1 and "--overwrite" in err and "exists" in err
    assert {p: p.stat().st_mtime_ns for p in logs} == before
    assert main(base + ["--overwrite"]) == 0
    assert sorted(tmp_path.glob("*.npz")) == logs


def test_a_named_output_that_exists_is_refused_before_any_simulation(tmp_path, capsys):
    summary = tmp_path / "summary.json"
    summary.write_text("an earlier result\n")
    argv = ["compare", SCENARIO, "--duration", "0.05", "--out", str(tmp_path),
            "--json", str(summary)]
    assert main(argv) == 2
    assert f"--json {summary}: the file exists" in capsys.readouterr().err
    assert summary.read_text() == "an earlier result\n" and not list(tmp_path.glob("*.png"))


def test_a_log_without_versions_loads_and_says_so(tmp_path):
    """Logs written before the version fields existed load, and say they lack them."""
    text = (diagrams_dir() / "approach_flat.yaml").read_text()
    fields = {f.name: np.zeros(2) for f in dc.fields(SimulationResult)}
    fields.update(scenario_yaml=text, controller="X", path_start_time=0.0, path_end_time=0.0,
                  duration=1.0, wall_time_s=0.0, realtime_factor=0.0, violations_json="[]",
                  partial=False, stop_reason="", stop_kind="")
    path = SimulationResult(**fields).save(tmp_path / "new.npz")
    with np.load(path) as data:
        old = {k: data[k] for k in data if k not in ("package_version", "drake_version")}
    np.savez_compressed(tmp_path / "old.npz", **old)
    loaded = SimulationResult.load(tmp_path / "old.npz")
    assert loaded.package_version == "" and loaded.scenario_yaml == text
    assert loaded.produced_by().startswith("versions not recorded")
