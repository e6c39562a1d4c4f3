"""What a user meets in the second hour (issue 28): a starting file retagged to another arm,
shipped scenarios by name from any folder, checking a file without running it, the version,
the note of the first compilation, and redrawing a figure from saved logs."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hfic_drake.cli import main
from hfic_drake.scenario import schema as sc
from hfic_drake.scenario.loader import dump_scenario
from hfic_drake.scenario.resources import diagrams_dir, resolve_file, shipped
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.results import SimulationResult

RUN = ["--duration", "0.05"]


@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """A user's own folder, away from the repository."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _dumped(capsys, *args) -> str:
    assert main(["schema", *args]) == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("start, retag, model", [
    ("lwr4plus", "Panda", "franka_panda.sdf"), ("panda", "Lwr4Plus", "kuka_lwr4plus.sdf")])
def test_a_starting_file_retagged_runs_the_arm_of_its_tag(elsewhere, capsys, start, retag,
                                                          model):
    text = _dumped(capsys, "--arm", start)
    assert re.search(r"^  arm: !\w+ \{\}$", text, re.MULTILINE)  # the entry's own, nothing more
    path = elsewhere / "mine.yaml"
    path.write_text(re.sub(r"arm: !\w+ \{\}", f"arm: !{retag} {{}}", text))
    scenario = load_scenario(path)
    assert type(scenario.robot.arm) is getattr(sc, retag)
    assert scenario.robot.arm == getattr(sc, retag)()  # its model, frames, q0 and drives
    assert main(["run", str(path), *RUN, "--out", "out"]) == 0
    assert f"on the {retag} for" in capsys.readouterr().out
    log, = (elsewhere / "out").glob("mine_*.npz")
    logged = SimulationResult.load(log).scenario_yaml
    assert f"arm: !{retag}" in logged or retag == "Lwr4Plus"  # (the first member is untagged)
    assert model in logged


def test_an_entry_refuses_another_arms_model(elsewhere, capsys):
    """A file with the LWR entry's fields written out (as hfic schema wrote them before),
    retagged: the Panda's entry with the LWR's model is an error, not the LWR simulated under
    the Panda's name."""
    own = dump_scenario(sc.Scenario()).split("  arm:\n")[1].split("  tool_model:")[0]
    assert "    model: package://hfic_drake/kuka_lwr4plus.sdf\n    base_frame: lwr_link_0" in own
    (elsewhere / "old.yaml").write_text(_dumped(capsys).replace("  arm: !Lwr4Plus {}\n",
                                                                "  arm: !Panda\n" + own))
    assert main(["check", "old.yaml"]) == 2
    error = capsys.readouterr().err
    assert "'robot.arm' is !Panda but its model 'package://hfic_drake/kuka_lwr4plus.sdf' is " \
        "!Lwr4Plus's" in error and "!ArmFromFile" in error


def test_an_arm_from_a_file_names_everything(elsewhere, capsys):
    (elsewhere / "own.yaml").write_text(
        "robot: {arm: !ArmFromFile {model: package://hfic_drake/kuka_lwr4plus.sdf}}\n")
    assert main(["check", "own.yaml"]) == 2
    assert "'robot.arm.base_frame' is required for !ArmFromFile" in capsys.readouterr().err
    (elsewhere / "own.yaml").write_text(
        "robot:\n  arm: !ArmFromFile\n    model: package://hfic_drake/kuka_lwr4plus.sdf\n"
        "    base_frame: lwr_link_0\n    flange_frame: lwr_flange\n"
        "    q0_deg: [0.0, -30.0, 0.0, 90.0, 0.0, -60.0, 0.0]\n")
    assert main(["check", "own.yaml", "--variant", "hybrid"]) == 0
    assert "on the arm of package://hfic_drake/kuka_lwr4plus.sdf" in capsys.readouterr().out


def test_shipped_scenarios_run_by_name_from_any_folder(elsewhere, capsys):
    assert main(["list"]) == 0
    listed = capsys.readouterr().out
    for name in [*shipped("scenario"), *shipped("sweep")]:
        assert re.search(rf"^  {re.escape(name)} +\S", listed, re.MULTILINE), name
    assert "panda/exp3_cylinder_fast" in listed and "conventional_force_gains" in listed
    for name in ("circle_flat", "diagrams/circle_flat.yaml",
                 "package://hfic_drake/circle_flat.yaml"):
        assert resolve_file(name) == diagrams_dir() / "circle_flat.yaml"
    assert main(["run", "circle_flat", *RUN, "--out", "out"]) == 0
    assert "simulating circle_flat on the Lwr4Plus" in capsys.readouterr().out
    log, = (elsewhere / "out").glob("circle_flat_hybrid_force_impedance_*.npz")
    assert "radius: 0.08" in SimulationResult.load(log).scenario_yaml
    assert main(["check", "package://hfic_drake/panda/exp3_cylinder_fast.yaml",
                 "--variant", "hybrid"]) == 0
    assert main(["run", "no_such_one"]) == 2
    assert "no_such_one: no such scenario file, nor a shipped scenario of that name (hfic " \
        "list names them)" in capsys.readouterr().err


def test_a_file_of_the_name_wins_over_the_shipped_one(elsewhere, capsys):
    (elsewhere / "circle_flat.yaml").write_text("path: !Circle {radius: 0.05}\napproach: null\n")
    assert resolve_file("circle_flat.yaml") == Path("circle_flat.yaml")
    assert main(["check", "circle_flat.yaml", "--print", "--variant", "hybrid"]) == 0
    assert "radius: 0.05" in capsys.readouterr().out


def test_check_passes_a_good_file_and_prints_what_loads_back(elsewhere, capsys):
    assert main(["check", "exp3_cylinder_fast", "--scenario-text", "speed_scale: 0.5",
                 "--duration", "2.0", "--variant", "conventional", "--print"]) == 0
    captured = capsys.readouterr()
    assert captured.err.count("ok: variant 'conventional'") == 1
    (elsewhere / "effective.yaml").write_text(captured.out)
    effective = load_scenario(elsewhere / "effective.yaml")
    assert (effective.speed_scale, effective.duration) == (0.5, 2.0)
    assert isinstance(effective.controller, sc.Conventional)
    assert effective.robot.arm == sc.Lwr4Plus()
    assert main(["check", "exp3_cylinder_fast"]) == 0
    out = capsys.readouterr().out
    assert out.count("ok: ") == 1 + len(load_scenario(diagrams_dir()
                                                      / "exp3_cylinder_fast.yaml").variants)


def test_check_reports_an_unreachable_path_and_a_bad_value(elsewhere, capsys):
    (elsewhere / "far.yaml").write_text(
        "surface: !Plane\n  X_WS: {translation: [1.1, 0.0, 0.25], rotation: !Identity {}}\n"
        "path: !Circle {radius: 0.08, peak_speed: 0.3}\n")
    assert main(["check", "far.yaml"]) == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert error.startswith("hfic: error: far.yaml: 'path' at t = ") and "not reachable" in error
    (elsewhere / "bad.yaml").write_text("controller: !HybridForceImpedance {force_pi: {kp: -1}}\n")
    assert main(["check", "bad.yaml"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "hfic: error: bad.yaml: 'controller.force_pi.kp' = -1.0 is out of range; allowed "
        "[0.0, 10.0]")


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert re.fullmatch(r"hfic \S+ \(Drake 1\.\d+\.\d+, Python 3\.\d+\.\d+\)\n",
                        capsys.readouterr().out)


def test_the_first_build_says_it_compiles_the_laws_and_later_ones_do_not(elsewhere, capsys,
                                                                         monkeypatch):
    from hfic_drake.station import kernels

    assert kernels.kernels_cached()  # (the suite has compiled them)
    assert main(["check", "circle_flat", "--variant", "hybrid"]) == 0
    assert "compiling" not in capsys.readouterr().err
    monkeypatch.setattr(kernels, "kernels_cached", lambda: False)
    assert main(["check", "circle_flat", "--variant", "hybrid"]) == 0
    err = capsys.readouterr().err
    assert "compiling the control laws (numba, once after an install or an update" in err
    assert re.search(r"compiled the control laws in \d+ s", err)


def test_an_empty_numba_cache_reads_as_not_compiled(tmp_path):
    import subprocess
    import sys

    code = "from hfic_drake.station.kernels import kernels_cached; print(kernels_cached())"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)})
    assert run.stdout.strip() == "False"


def test_plot_redraws_the_figure_and_the_pages_from_saved_logs(elsewhere, capsys):
    for controller in ("HybridForceImpedance", "Conventional"):
        assert main(["run", "circle_flat", "--duration", "0.4", "--out", "logs",
                     "--scenario-text", f"controller: !{controller} {{}}"]) == 0
    logs = sorted((elsewhere / "logs").glob("*.npz"))
    capsys.readouterr()
    assert main(["plot", *map(str, logs), "--out", "figs", "--html", "pages"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("conventional: ") and "\nhybrid_force_impedance: " in printed
    figure, = (elsewhere / "figs").glob("circle_flat_plot_*.png")
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 50_000
    page = (elsewhere / "pages" / "hybrid_force_impedance.html").read_text()
    assert "<title>circle_flat: hybrid_force_impedance</title>" in page
    assert "F_des, the desired force" in page and "contact force" not in page
    assert main(["plot", *map(str, logs), "--out", "figs"]) == 2  # (no result is replaced)
    assert "the file exists" in capsys.readouterr().err
    assert main(["plot", str(logs[0]), str(elsewhere / "nope.npz")]) == 2
    assert "nope.npz: no such log" in capsys.readouterr().err
    result = SimulationResult.load(logs[0])
    assert np.all(np.isfinite(result.q))


def test_a_reader_that_leaves_ends_the_listing_quietly():
    """`hfic list | head -1`: the reader closes the pipe before the listing is flushed; hfic
    ends with exit 0 and no error line (it printed 'hfic: error: [Errno 32] Broken pipe',
    exit 2)."""
    process = subprocess.Popen([sys.executable, "-m", "hfic_drake.cli", "list"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    process.stdout.close()  # before hfic writes: its writes then meet a closed pipe
    stderr = process.stderr.read()
    assert process.wait(timeout=120) == 0, stderr
    assert "Broken pipe" not in stderr and "Traceback" not in stderr

