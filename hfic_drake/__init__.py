"""hfic_drake: hybrid force-impedance control for fast end-effector motions (Iskandar et al.,
RA-L 2023) in Drake.

The public API, importable from here; each name is imported on first use, so that
`import hfic_drake` (and the schema, `hfic_drake.scenario`) loads no pydrake.systems. The
subpackages form a strict stack (docs/architecture.md): scenario < model < control < systems
< station < analysis < runs < studies, and the `hfic` command (cli.py) on top.
"""

import importlib

# name -> the module that defines it (docs/architecture.md, "The public API").
_PUBLIC = {
    # Scenarios
    "Scenario": "scenario.schema",
    "UserError": "scenario.schema",
    "read_scenario": "scenario.loader",
    "dump_scenario": "scenario.loader",
    "apply_scenario_text": "scenario.loader",
    "with_overrides": "scenario.overrides",
    "diagrams_dir": "scenario.resources",
    "load_scenario": "station.preflight",
    # Building and running one diagram
    "build_diagram": "station.builder",
    "simulate": "station.simulation",
    "run_station": "station.simulation",
    "SimulationResult": "station.results",
    # Metrics of a result
    "force_errors": "analysis.metrics",
    "contact_loss_phases": "analysis.metrics",
    "comparison_metrics": "analysis.metrics",
    "summary": "analysis.metrics",
    # Many runs
    "compare": "runs.compare",
    "variant_scenario": "runs.compare",
    "dask_client": "runs.executor",
    "load_sweep": "runs.sweep",
    "run_sweep": "runs.sweep",
    "best_points": "runs.sweep",
    "SweepResult": "runs.sweep",
    # The seed's laws (compiled kernels on arrays, and their RobotTerms/TaskSpace wrappers)
    "hybrid_torque": "control.laws",
    "impedance_torque": "control.laws",
    "hybrid_constraint_force": "control.laws",
    "predicted_constraint_force": "control.laws",
    "force_pi": "control.laws",
    "compute_task_space": "model.task_space",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'hfic_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # (imported once)
    return value


def __dir__():
    return sorted(set(globals()) | set(_PUBLIC))
