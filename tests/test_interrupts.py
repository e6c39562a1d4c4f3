"""Ctrl-C (SIGINT) or SIGTERM sent to a running `hfic run`: it stops within a second, keeps
the log of what was simulated (marked partial), says where it stopped, exits 130, and prints
no traceback."""

import dataclasses as dc
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.results import SimulationResult, StopKind


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_signal_during_run_keeps_a_partial_log(sig, tmp_path):
    process = subprocess.Popen(
        [sys.executable, "-m", "hfic_drake.cli", "run",
         str(diagrams_dir() / "approach_flat.yaml"), "--duration", "60", "--out", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stdout.readline()  # printed when the simulation starts
        assert line.startswith("simulating"), line
        time.sleep(1.5)
        process.send_signal(sig)
        sent = time.perf_counter()
        code = process.wait(timeout=30)
        elapsed = time.perf_counter() - sent
    finally:
        if process.poll() is None:
            process.kill()
    out, err = process.stdout.read(), process.stderr.read()
    print(out, err, f"exit {code} {elapsed:.3f} s after {sig.name}", sep="\n")
    assert code == 130
    assert "Traceback" not in out + err
    assert f"interrupted by {sig.name} at t = " in err
    assert elapsed < 1.0
    log, = map(SimulationResult.load, tmp_path.glob("approach_flat_cartesian_impedance_*.npz"))
    assert log.partial and sig.name in log.stop_reason and log.stop_kind == StopKind.SIGNAL
    assert 0.0 < log.t[-1] < 60.0
    assert 0.0 <= log.duration - log.t[-1] <= 1e-3 + 1e-9  # simulated time; last sample
    assert len(log.t) == len(log.q) > 1


def test_a_log_written_before_the_partial_fields_loads_as_complete(tmp_path):
    fields = {f.name: np.zeros(2) for f in dc.fields(SimulationResult)}
    fields.update(scenario_yaml="{}", controller="X", path_start_time=0.0, path_end_time=0.0,
                  duration=0.0, wall_time_s=0.0, realtime_factor=0.0, violations_json="[]",
                  partial=False, stop_reason="", stop_kind="")
    path = SimulationResult(**fields).save(tmp_path / "new.npz")
    with np.load(path) as data:  # the same log without the fields of a partial run
        old = {k: data[k] for k in data if k not in ("violations_json", "partial",
                                                     "stop_reason", "stop_kind")}
    np.savez_compressed(tmp_path / "old.npz", **old)
    loaded = SimulationResult.load(tmp_path / "old.npz")
    assert loaded.partial is False and loaded.stop_reason == "" and loaded.violations == []
    assert loaded.stop_kind == StopKind.NONE
