"""The run process (runs/executor.py): calls by name, exceptions and crashes come back, its
replacement past the memory budget, and the memory of many diagrams built in one."""

import os

import pytest

from hfic_drake.runs import executor
from hfic_drake.runs.executor import RunProcess, RunProcessDied, in_run_process
from hfic_drake.scenario.loader import dump_scenario
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.runs.compare import variant_scenario
from hfic_drake.station.preflight import load_scenario

# A run process that builds 50 diagrams may grow its peak resident memory this much [MiB].
# Measured: 10.8 MiB once the diagrams are freed (builder.Station.release); 2.8-3.3 MiB a
# diagram (140-165 MiB) when pydrake keeps them.
FIFTY_BUILDS_GROWTH_MIB = 30.0


@pytest.fixture
def idle_run_processes(monkeypatch):
    """This test's own pool of run processes, closed after it."""
    monkeypatch.setattr(executor, "_idle", [])
    yield executor._idle
    for process in executor._idle:
        process.close()


def test_a_run_process_is_kept_raises_the_run_s_error_and_survives_none_of_a_crash(
        idle_run_processes):
    first = in_run_process("os:getpid")
    assert first != os.getpid() and in_run_process("os:getpid") == first  # kept
    with pytest.raises(ValueError, match="math domain error") as error:
        in_run_process("math:sqrt", -1.0)
    assert "in the run process" in error.value.__notes__[0]  # with its traceback
    assert in_run_process("os:getpid") == first  # an exception is not a crash
    with pytest.raises(RunProcessDied, match=r"ended during the run \(exit code 3\)"):
        in_run_process("os:_exit", 3)
    assert idle_run_processes == []
    assert in_run_process("os:getpid") not in (first, os.getpid())  # a new one


def test_a_run_process_past_its_budget_is_replaced(idle_run_processes, monkeypatch):
    monkeypatch.setattr(executor, "RUN_PROCESS_BUDGET_MIB", -1.0)  # every call is past it
    pids = [in_run_process("os:getpid") for _ in range(3)]
    assert len(set(pids)) == 3 and idle_run_processes == []


def test_fifty_diagrams_built_in_a_run_process_stay_within_the_bound():
    """50 builds (and runs of 10 controller ticks) of the hybrid controller's circle: the
    run process's peak resident memory after the last against after the first."""
    scenario = variant_scenario(load_scenario(diagrams_dir() / "circle_flat.yaml"), "hybrid",
                                {"duration": 0.01})
    text = dump_scenario(scenario)
    process = RunProcess()
    try:
        peaks = []
        for _ in range(50):
            result = process.call("hfic_drake.runs.executor:simulate_text", (text,))
            assert result.duration == pytest.approx(0.01)
            peaks.append(process.peak_mib)
    finally:
        process.close()
    growth = peaks[-1] - peaks[0]
    print(f"peak resident memory {peaks[0]:.1f} -> {peaks[-1]:.1f} MiB over 50 builds")
    assert growth <= FIFTY_BUILDS_GROWTH_MIB
