"""Parameter sweeps: dotted overrides, sweep files, the Dask engine (equality with serial
runs, error / timeout rows, a killed worker, interrupt and resume) and the plots. Every
sweep here is a few runs of 0.5 s or less of the circle on the table (no approach)."""

import dataclasses as dc
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hfic_drake.analysis.metrics import comparison_metrics
from hfic_drake.cli import main
from hfic_drake.runs.compare import compare, speed_curves, variant_scenario
from hfic_drake.runs.executor import SINGLE_THREADED, dask_client
from hfic_drake.runs.sweep import (SweepResult, load_sweep, make_point, metric_names, run_key,
                                   run_sweep)
from hfic_drake.scenario.loader import dump_scenario, scenario_from_text
from hfic_drake.scenario.overrides import with_overrides
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.scenario.schema import Scenario, UserError
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.results import scenario_hash
from hfic_drake.station.simulation import simulate

CIRCLE = diagrams_dir() / "circle_flat.yaml"  # starts on the table; path from t = 0.3 s
SWEEPS = sorted((diagrams_dir() / "sweeps").glob("*.yaml"))


def write_sweep(folder: Path, text: str, name: str = "sweep.yaml") -> Path:
    path = folder / name
    path.write_text(text if text.startswith("scenario:") else f"scenario: {CIRCLE}\n" + text)
    return path


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2) as c:
        yield c


# ---------------------------------------------------------------------------------------------
# Overrides.


def test_with_overrides_sets_nested_fields_and_list_elements():
    base = load_scenario(CIRCLE)
    s = with_overrides(base, {"controller.force_pi.kp": 1, "impedance.damping_ratio": 0.9,
                              "path.center_uv[1]": 0.02, "sensing.seed": 3.0,
                              "plant_config.penetration_allowance": 0.002})
    assert s.controller.force_pi.kp == 1.0 and isinstance(s.controller.force_pi.kp, float)
    assert s.impedance.damping_ratio == 0.9
    assert s.path.center_uv == [0.0, 0.02]
    assert s.sensing.seed == 3 and isinstance(s.sensing.seed, int)
    assert s.plant_config.penetration_allowance == 0.002
    assert base.controller.force_pi.kp == 0.0 and base.path.center_uv == [0.0, 0.0]


@pytest.mark.parametrize("overrides, words", [
    ({"controller.kp": 0.5},  # the hybrid controller has no kp: it is the conventional's
     ["'controller.kp'", "!HybridForceImpedance", "force_pi", "!Conventional"]),
    ({"impedance.stiffness": 1.0}, ["'impedance.stiffness'", "translational_stiffness"]),
    ({"controller.force_pi": 1.0}, ["'controller.force_pi'", "not a scalar"]),
    ({"approach.duration": 1.0}, ["'approach.duration'", "null"]),
    ({"path.center_uv": 1.0}, ["'path.center_uv'", "list", "path.center_uv[0]"]),
    ({"path.center_uv[2]": 1.0}, ["'path.center_uv[2]'", "2 elements"]),
    ({"sensing.seed": 0.5}, ["'sensing.seed'", "int"]),
    ({"impedance.damping_ratio": 3.0}, ["'impedance.damping_ratio'", "allowed (0.0, 2.0]"]),
])
def test_with_overrides_errors_name_the_path_and_what_is_allowed(overrides, words):
    with pytest.raises(UserError) as e:
        with_overrides(load_scenario(CIRCLE), overrides, "here")
    assert str(e.value).startswith("here: ")
    for word in words:
        assert word in str(e.value)


@pytest.mark.parametrize("path", sorted(diagrams_dir().glob("*.yaml"))
                         + sorted(diagrams_dir().glob("panda/*.yaml")),
                         ids=lambda p: str(p.relative_to(diagrams_dir())))
def test_dumped_scenarios_read_back_equal(path):
    """A task's scenario text (read in the worker) is the scenario that was resolved."""
    scenario = load_scenario(path)
    for name in scenario.variants:
        text = dump_scenario(variant_scenario(scenario, name))
        back = scenario_from_text(text, dumped=True)
        assert dump_scenario(back) == text
        assert (back.approach is None) == (scenario.approach is None)


# ---------------------------------------------------------------------------------------------
# Sweep files.


def test_shipped_sweeps_are_valid():
    assert {p.stem for p in SWEEPS} >= {"conventional_force_gains", "hybrid_impedance",
                                        "speed_scale"}
    for path in SWEEPS:
        sweep = load_sweep(path)
        assert len(sweep.points) >= 4
        assert len({p.key for p in sweep.points}) == len(sweep.points)


def test_random_samples_are_seeded_and_within_their_ranges(tmp_path):
    path = write_sweep(tmp_path, "variants: [hybrid]\ngrid: {speed_scale: [1.0, 2.0]}\n"
                       "random:\n  samples: 5\n  seed: 7\n  ranges:\n"
                       "    impedance.translational_stiffness: {low: 500, high: 4000, "
                       "log: true}\n    impedance.damping_ratio: {low: 0.5, high: 1.0}\n")
    sweep = load_sweep(path)
    assert len(sweep.points) == 2 * 5
    k = np.array([p.params["impedance.translational_stiffness"] for p in sweep.points])
    zeta = np.array([p.params["impedance.damping_ratio"] for p in sweep.points])
    assert np.all((500 <= k) & (k <= 4000)) and np.all((0.5 <= zeta) & (zeta <= 1.0))
    assert len(set(k)) == 5  # five samples, each with both grid values
    assert [p.params for p in load_sweep(path).points] == [p.params for p in sweep.points]


MALFORMED = {
    "unknown_path": ("grid: {impedance.stifness: [1000.0]}", ["impedance.stifness",
                                                              "translational_stiffness"]),
    "wrong_union_member": ("variants: [hybrid]\ngrid: {controller.ki: [1.0]}",
                           ["controller.ki", "!HybridForceImpedance", "!Conventional"]),
    "empty_list": ("grid: {speed_scale: []}", ["grid.speed_scale", "empty"]),
    "low_above_high": ("random: {samples: 2, ranges: {speed_scale: {low: 2.0, high: 1.0}}}",
                       ["random.ranges.speed_scale", "low = 2.0 > high = 1.0"]),
    "fails_validation": ("grid: {impedance.damping_ratio: [0.7, 5.0]}",
                         ["impedance.damping_ratio", "5.0", "allowed (0.0, 2.0]"]),
    "unknown_variant": ("variants: [hybird]\ngrid: {speed_scale: [1.0]}",
                        ["variants", "hybird", "hybrid, conventional"]),
    "unknown_metric": ("grid: {speed_scale: [1.0]}\nmetrics: [force_rms]",
                       ["metrics", "force_rms", "force_rms_error_N"]),
    "unknown_field": ("grids: {speed_scale: [1.0]}", ["grids", "SweepSpec takes"]),
    "log_range_at_zero": ("random: {samples: 2, ranges: {impedance.damping_ratio: "
                          "{low: 0.0, high: 1.0, log: true}}}",
                          ["random.ranges.impedance.damping_ratio", "low > 0"]),
    "missing_scenario": ("scenario: nowhere.yaml\ngrid: {speed_scale: [1.0]}",
                         ["'scenario'", "nowhere.yaml", "relative to the sweep file"]),
    "not_a_number": ("grid: {speed_scale: [fast]}", ["grid.speed_scale[0]", "number"]),
}


@pytest.mark.parametrize("name", list(MALFORMED))
def test_malformed_sweep_stops_before_any_simulation(name, tmp_path, monkeypatch, capsys):
    text, words = MALFORMED[name]
    path = write_sweep(tmp_path, text + "\n", f"{name}.yaml")

    def no_run(*args, **kwargs):
        raise AssertionError("a simulation started")

    monkeypatch.setattr("hfic_drake.runs.sweep.run_sweep", no_run)
    monkeypatch.setattr("hfic_drake.station.simulation.Simulator", no_run)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    message = capsys.readouterr().err
    assert str(path) in message
    for word in words:
        assert word in message
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------
# The engine.


@pytest.fixture(scope="module")
def grid_2d(client, tmp_path_factory):
    """A 2 x 2 grid of the conventional controller, 0.5 s each, on 2 workers."""
    folder = tmp_path_factory.mktemp("grid2d")
    path = write_sweep(folder, "variants: [conventional]\ngrid:\n"
                       "  controller.kp: [0.0, 0.5]\n  impedance.damping_ratio: [0.5, 0.9]\n"
                       "duration: 0.5\n")
    sweep = load_sweep(path)
    status = run_sweep(sweep, folder / "out", client, progress=False)
    assert (status.ran, status.failed, status.interrupted) == (4, 0, False)
    return path, folder / "out"


def test_sweep_on_two_workers_equals_serial_runs_bit_for_bit(grid_2d):
    path, out = grid_2d
    table = SweepResult.load(out)
    assert list(table["status"]) == ["ok"] * 4
    base = load_scenario(CIRCLE)
    for _, row in table.iterrows():
        params = {"controller.kp": row["controller.kp"],
                  "impedance.damping_ratio": row["impedance.damping_ratio"]}
        scenario = with_overrides(variant_scenario(base, "conventional"),
                                  {**params, "duration": 0.5})
        expected = comparison_metrics(simulate(scenario, progress=False))
        for name in metric_names():
            assert row[name] == expected[name], (params, name)
    # The gain matters (so the equality is not of four identical runs).
    assert table["force_rms_error_N"].nunique() == 4


def test_results_table_has_a_row_per_run_with_every_column(grid_2d):
    _, out = grid_2d
    table = SweepResult.load(out)
    assert list(table.columns[:5]) == ["key", "index", "variant", "controller.kp",
                                       "impedance.damping_ratio"]
    assert set(metric_names()) | {"status", "error", "wall_time_s",
                                  "realtime_factor"} <= set(table.columns)
    assert table["key"].is_unique and (table["realtime_factor"] > 0).all()
    import pandas as pd

    for name in ("results.csv", "results.parquet"):
        read = pd.read_csv(out / name) if name.endswith("csv") else pd.read_parquet(out / name)
        assert list(read["key"]) == list(table["key"])
        np.testing.assert_allclose(read["force_rms_error_N"], table["force_rms_error_N"],
                                   rtol=1e-15)


def test_finished_sweep_rerun_does_no_work(grid_2d, client):
    path, out = grid_2d
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    status = run_sweep(load_sweep(path), out, client, progress=False)
    assert (status.ran, status.skipped) == (0, 4)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")} == before


def test_a_folder_of_another_sweep_is_refused(grid_2d, tmp_path):
    _, out = grid_2d
    other = write_sweep(tmp_path, "grid: {speed_scale: [1.0]}\nduration: 0.5\n")
    with pytest.raises(UserError, match="runs of another sweep"):
        run_sweep(load_sweep(other), out, client=None, progress=False)


def test_plot_writes_a_heatmap_of_a_2d_grid(grid_2d, capsys):
    _, out = grid_2d
    assert main(["sweep", "plot", str(out), "--x", "controller.kp", "--y",
                 "impedance.damping_ratio", "--metric", "force_rms_error_N",
                 "--pareto", "force_rms_error_N", "tracking_rms_error_m"]) == 0
    written = [Path(line.split()[-1]) for line in capsys.readouterr().out.splitlines()
               if line.startswith("wrote")]
    rows = scenario_hash(*SweepResult.load(out)["key"])  # the figures name the rows they show
    assert [p.name for p in written] == [
        f"plot_force_rms_error_N_controller.kp_impedance.damping_ratio_{rows}.png",
        f"pareto_force_rms_error_N_tracking_rms_error_m_{rows}.png"]
    for png in written:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


@pytest.fixture(scope="module")
def faults(client, tmp_path_factory):
    """A 1-D grid whose first point stops on the singularity check (cond(J_bar) > 10 at the
    start pose) and whose others run."""
    folder = tmp_path_factory.mktemp("faults")
    scenario = folder / "strict.yaml"
    scenario.write_text(CIRCLE.read_text() + "\nstop_on_singularity: true\n")
    path = folder / "faults.yaml"
    path.write_text(f"scenario: {scenario}\nvariants: [hybrid]\n"
                    "grid: {max_jbar_condition: [10.0, 1.0e4, 1.0e5]}\nduration: 0.4\n")
    status = run_sweep(load_sweep(path), folder / "out", client, progress=False)
    return status, folder / "out"


def test_a_point_that_raises_is_an_error_row_and_the_others_finish(faults):
    status, out = faults
    table = SweepResult.load(out)
    assert (status.ran, status.failed) == (3, 1)
    assert list(table["status"]) == ["error", "ok", "ok"]
    assert table["error"][0].startswith("SingularityError: ")
    assert "exceeds max_jbar_condition = 10" in table["error"][0]
    assert np.isnan(table["force_rms_error_N"][0])
    assert table["error"][1:].isna().all() or (table["error"][1:].fillna("") == "").all()


def test_plot_writes_lines_of_a_1d_grid(faults):
    _, out = faults
    assert main(["sweep", "plot", str(out), "--x", "max_jbar_condition",
                 "--metric", "tracking_rms_error_m"]) == 0
    png, = out.glob("plot_tracking_rms_error_m_max_jbar_condition_*.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


# The Panda on a table tilted 15 deg, 15 N along a circle (issue 28): the hybrid law's force PI
# with K_fi = 300 1/s oscillates off the surface (12 contact-loss phases in 1.5 s), 0 does not.
TILTED = """robot: {arm: !Panda {}}
surface: !Plane
  X_WS: {translation: [0.55, 0.0, 0.25], rotation: !Rpy {deg: [15.0, 0.0, 0.0]}}
controller: !HybridForceImpedance {}
approach: null
path: !Circle {radius: 0.08, peak_speed: 0.4, revolutions: 1.0, ramp_time: 0.4}
desired_force: !ConstantForce {value: 15.0}
"""


@pytest.fixture(scope="module")
def unstable(client, tmp_path_factory):
    folder = tmp_path_factory.mktemp("unstable")
    (folder / "tilted.yaml").write_text(TILTED)
    path = write_sweep(folder, "scenario: tilted.yaml\nvariants: [hybrid]\n"
                       "grid: {controller.force_pi.ki: [0.0, 300.0]}\nduration: 1.2\n")
    run_sweep(load_sweep(path), folder / "out", client, progress=False)
    return path, folder / "out"


def test_an_unstable_run_is_ok_but_not_valid_and_no_pick_takes_it(unstable, capsys):
    from hfic_drake.analysis.sweep_figures import pareto_points
    from hfic_drake.runs.sweep import best_points

    path, out = unstable
    table = SweepResult.load(out)
    assert list(table["status"]) == ["ok", "ok"]
    stable, wild = table.iloc[0], table.iloc[1]
    assert wild["contact_loss_count"] >= 3 and wild["force_rms_error_N"] > 5.0
    assert stable["contact_loss_count"] == 0 and stable["force_rms_error_N"] < 1.0
    assert list(table["valid"]) == [True, False]
    # Ranked by a metric the oscillation wins (the largest TCP speed), the valid run still
    # is the pick, and it alone is on the Pareto front; --all-runs takes the other.
    fastest = dict(metric="peak_tcp_speed_m_s", maximize=True)
    assert wild["peak_tcp_speed_m_s"] > stable["peak_tcp_speed_m_s"]
    assert list(best_points(table, **fastest, valid_only=True)["controller.force_pi.ki"]) \
        == [0.0]
    assert list(best_points(table, **fastest)["controller.force_pi.ki"]) == [300.0]
    pair = ("force_rms_error_N", "peak_tcp_speed_m_s")
    assert list(pareto_points(table, *pair, maximize=pair[1:])["controller.force_pi.ki"]) \
        == [0.0]
    assert 300.0 in list(pareto_points(table, *pair, maximize=pair[1:], all_runs=True)
                         ["controller.force_pi.ki"])
    # The command says so, and ranks the valid runs (the runs are there: none is redone).
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    printed = capsys.readouterr().out
    assert "1 of the 2 ok runs are valid" in printed
    assert f"not valid hybrid controller.force_pi.ki=300: {wild['contact_loss_count']:g} " \
        "contact-loss phases" in printed
    assert "among the valid runs" in printed.split("best point")[1]


def test_log_spaced_values_are_drawn_on_a_log_axis():
    from hfic_drake.analysis.sweep_figures import log_spaced

    assert log_spaced([0, 10, 30, 100, 300]) and log_spaced([1e-3, 1e-2, 1e-1])
    assert not log_spaced([0, 0.3, 1]) and not log_spaced(list(range(1, 12)))
    assert not log_spaced([0.0, 10.0, 20.0, 30.0])


def test_a_run_past_the_timeout_is_a_timeout_row(client, tmp_path):
    path = write_sweep(tmp_path, "variants: [hybrid]\ngrid: {speed_scale: [1.0]}\n"
                       "duration: 2.0\n")
    status = run_sweep(load_sweep(path), tmp_path / "out", client, run_timeout=0.5,
                       progress=False)
    row = SweepResult.load(tmp_path / "out").iloc[0]
    assert status.failed == 1 and row["status"] == "timeout"
    assert "longer than 0.5 s wall time" in row["error"]
    stopped_at = float(row["error"].split("t = ")[1].split(" s")[0])
    assert 0.0 < stopped_at < 2.0
    assert row["wall_time_s"] < 30.0  # stopped, not run to the end (about 10 s)


def test_a_killed_worker_has_its_run_retried_and_every_row_appears_once(client, tmp_path):
    path = write_sweep(tmp_path, "variants: [hybrid]\ngrid: {speed_scale: [0.5, 1.0, 1.5]}\n"
                       "duration: 1.0\n")
    sweep = load_sweep(path)
    done = {}
    thread = threading.Thread(target=lambda: done.setdefault(
        "status", run_sweep(sweep, tmp_path / "out", client, progress=False)))
    thread.start()
    killed = None
    deadline = time.monotonic() + 60
    while killed is None and time.monotonic() < deadline:
        time.sleep(0.5)
        busy = {addr: keys for addr, keys in client.processing().items() if keys}
        if busy and not list((tmp_path / "out" / "runs").glob("*.json")):
            addr, keys = next(iter(busy.items()))
            time.sleep(1.0)  # in the middle of the run (about 4 s)
            pid = client.run(os.getpid, workers=[addr])[addr]
            os.kill(pid, signal.SIGKILL)
            killed = (pid, keys[0])
    thread.join(timeout=120)
    assert killed is not None and not thread.is_alive()
    print(f"killed worker pid {killed[0]} while it ran {killed[1]}")
    table = SweepResult.load(tmp_path / "out")
    print(table[["key", "speed_scale", "status", "wall_time_s"]].to_string(index=False))
    assert done["status"].ran == 3
    assert sorted(table["key"]) == sorted(p.key for p in sweep.points)
    assert list(table["status"]) == ["ok"] * 3
    assert killed[1].removeprefix("hfic-run-") in set(table["key"])  # retried, once


def test_interrupted_sweep_keeps_its_rows_and_resumes(tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) after the first rows:
    exit code 130, no traceback, a line saying where it stopped; the rerun completes every
    point exactly once and a third run does nothing."""
    path = write_sweep(tmp_path, "variants: [hybrid]\n"
                       "grid: {speed_scale: [0.5, 0.75, 1.0, 1.25, 1.5, 1.75]}\n"
                       "duration: 0.5\n")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "hfic_drake.cli", "sweep", str(path), "--out", str(out),
               "--workers", "2"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while len(list((out / "runs").glob("*.json"))) < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)
    sent = time.monotonic()
    stdout, stderr = process.communicate(timeout=60)
    stopped_after = time.monotonic() - sent
    print(f"stopped {stopped_after:.2f} s after SIGINT\n{stderr[-400:]}")
    assert process.returncode == 130
    assert "Traceback" not in stderr
    kept = {p.name: p.read_text() for p in (out / "runs").glob("*.json")}
    assert 1 <= len(kept) < 6
    assert f"interrupted: {len(kept)} of 6 runs are saved in {out}" in stderr
    assert stopped_after < 5.0

    rerun = subprocess.run(command + ["--resume"], capture_output=True, text=True,
                           timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"({6 - len(kept)} run now, {len(kept)} already done)" in rerun.stdout
    table = SweepResult.load(out)
    assert len(table) == 6 and table["key"].is_unique
    assert list(table["status"]) == ["ok"] * 6
    assert {p.name: p.read_text() for p in (out / "runs").glob("*.json")
            if p.name in kept} == kept

    again = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "(0 run now, 6 already done)" in again.stdout


# ---------------------------------------------------------------------------------------------
# compare and speed-limit on the same executor.


def test_compare_on_workers_equals_compare_in_process(client):
    scenario = load_scenario(CIRCLE, "duration: 0.4")
    parallel = compare(scenario, client=client, log=lambda *_: None)
    serial = compare(scenario, progress=False, log=lambda *_: None)
    assert list(parallel) == list(serial) == ["hybrid", "conventional"]
    for name in serial:
        assert parallel[name][1] == serial[name][1]
        np.testing.assert_array_equal(parallel[name][0].normal_force,
                                      serial[name][0].normal_force)


def test_speed_curves_on_workers_equal_speed_curves_in_process(client):
    """Every (variant, speed scale) run is a task, with the same metrics as in process."""
    scenario = load_scenario(CIRCLE, "duration: 0.4")
    parallel = speed_curves(scenario, ["conventional"], [1.0, 0.5], client=client,
                            log=lambda *_: None)["conventional"]
    serial = speed_curves(scenario, ["conventional"], [0.5, 1.0], progress=False,
                          log=lambda *_: None)["conventional"]
    assert parallel.scales == serial.scales == [0.5, 1.0]
    assert parallel.metrics == serial.metrics
    assert parallel.metrics[0] != parallel.metrics[1]


def test_workers_start_with_single_threaded_math_libraries(monkeypatch):
    """Even against this process's own settings, each worker process starts with the
    variables at 1 (its initial environment, /proc/self/environ, so before numpy loads)."""
    for name in SINGLE_THREADED:
        monkeypatch.setenv(name, "4")
    with dask_client(workers=1) as c:
        initial = c.run(lambda: dict(item.split("=", 1) for item in open(
            "/proc/self/environ").read().split("\0") if "=" in item))
    (environment,) = initial.values()
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        assert environment[name] == "1", name


def test_sweep_json_names_the_table_columns(grid_2d):
    _, out = grid_2d
    info = json.loads((out / "sweep.json").read_text())
    assert info["parameters"] == info["grid_axes"] == ["controller.kp",
                                                       "impedance.damping_ratio"]
    assert info["metrics"] == metric_names() and info["points"] == 4


def test_best_points_among_valid_runs_skip_losses_and_runs_outside_the_envelope():
    import pandas as pd

    from hfic_drake.runs.sweep import best_points

    frame = pd.DataFrame({
        "variant": ["c"] * 4, "status": ["ok", "ok", "ok", "error"],
        "controller.kp": [0.0, 1.0, 3.0, 10.0],
        "force_rms_error_N": [0.9, 0.2, 0.1, float("nan")],
        "contact_loss_count": [0, 1, 0, 0], "within_envelope": [True, True, False, True]})
    assert best_points(frame, "force_rms_error_N")["controller.kp"].tolist() == [3.0]
    assert best_points(frame, "force_rms_error_N", valid_only=True)[
        "controller.kp"].tolist() == [0.0]


def test_a_run_key_survives_a_field_added_with_its_default():
    """A stored run's key is of the scenario's differences from the schema's defaults: a
    schema that gains a field keeps every key while the field holds its default, and a run
    that sets it gets another key."""
    base = variant_scenario(load_scenario(diagrams_dir() / "exp3_cylinder_fast.yaml"),
                            "conventional")
    key = make_point(0, "conventional", {}, base).key
    extended = dc.make_dataclass("Scenario", [("new_knob", float, dc.field(default=1.0))],
                                 bases=(Scenario,))
    grown = extended(**{f.name: getattr(base, f.name) for f in dc.fields(base)})
    assert run_key(grown, "conventional") == key
    assert run_key(dc.replace(grown, new_knob=2.0), "conventional") != key
    # What the run simulates changes it; the other variants' texts do not.
    assert run_key(dc.replace(base, duration=base.duration + 1.0), "conventional") != key
    assert run_key(dc.replace(base, variants={}), "conventional") == key
    assert run_key(base, "hybrid") != key
