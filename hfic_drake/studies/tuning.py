"""The PI tuning: the choice of a tuning sweep and the edge rule that widens its grid, the
same for every sweep (catalog.TUNING), and the gains the scenario files carry."""

import json
from pathlib import Path

import numpy as np

from ..runs.compare import variant_scenario
from ..scenario.overrides import get_field
from ..scenario.resources import diagrams_dir
from ..scenario.schema import UserError
from ..station.preflight import load_scenario
from .catalog import RESULTS, TUNING, TUNING_METRIC


def tuning_sweep(name: str, grid: dict[str, list[float]] | None = None):
    """The tuning sweep file `name`, resolved by load_sweep, with its grid replaced by
    `grid` if given."""
    from ..runs.sweep import load_sweep

    return load_sweep(diagrams_dir() / "sweeps" / f"{name}.yaml", grid=grid)


def start_grid(name: str) -> dict[str, list[float]]:
    """The grid the sweep file gives, before the edge rule."""
    return {p: sorted(map(float, v)) for p, v in tuning_sweep(name).spec.grid.items()}


def tuning_grid(results: Path, name: str) -> dict[str, list[float]]:
    """The grid a stored tuning sweep ran: each parameter's values."""
    from ..runs.sweep import SweepResult

    frame = SweepResult.load(results / "tuning" / name)
    return {p: sorted(float(v) for v in frame[p].unique())
            for p in tuning_parameters(results, name)}


def _half_decade_step(value: float, up: bool) -> float | None:
    """The neighbour of `value` on the tuning grids' sequence 0, ..., 0.3, 1, 3, 10, 30, ...;
    0 has none (a negative gain is outside every validator range)."""
    if value <= 0.0:
        return None
    exponent = int(np.floor(np.log10(value) + 1e-9))
    mantissa = round(value / 10.0 ** exponent, 6)
    if mantissa not in (1.0, 3.0):
        raise ValueError(f"tuning grid value {value:g} is not on the sequence 1, 3, 10, 30")
    steps = {(1.0, True): 3.0, (3.0, True): 10.0, (1.0, False): 0.3, (3.0, False): 1.0}
    return float(f"{steps[mantissa, up] * 10.0 ** exponent:.6g}")


def widened_grid(name: str, grid: dict[str, list[float]], chosen: dict[str, float]) -> dict:
    """The edge rule, the same for every tuning sweep: where the chosen value of a parameter
    is its grid's smallest or largest value, the grid gains the next value past that edge
    (`_half_decade_step`) unless the scenario's validator rejects it (its range limit).
    Returns `grid` unchanged when the choice is interior (or at the limits)."""
    scenario_name, variant = TUNING[name]
    base = load_scenario(diagrams_dir() / f"{scenario_name}.yaml")
    wider = {p: list(v) for p, v in grid.items()}
    for path, values in grid.items():
        for edge, up in ((min(values), False), (max(values), True)):
            step = _half_decade_step(edge, up) if chosen[path] == edge else None
            if step is None:
                continue
            try:
                variant_scenario(base, variant, {path: step})
            except UserError:
                continue  # the validator's range limit
            wider[path] = sorted(wider[path] + [step])
    return wider


def tuned_gains(results: Path, name: str) -> tuple[dict, bool]:
    """The tuning sweep's choice and whether it is valid: the parameters of its valid run
    (no contact-loss phase, inside the envelope) with the lowest force RMS error; if no run
    is valid, of the run without contact loss (else of any run) with the lowest force RMS
    error: the same rule for every controller (the variant is then flagged in the tables)."""
    from ..runs.sweep import SweepResult, best_points

    frame = SweepResult.load(results / "tuning" / name)
    best = best_points(frame, TUNING_METRIC, valid_only=True)
    valid = not best.empty
    if not valid:
        kept = frame[frame["contact_loss_count"] == 0]
        best = best_points(kept if not kept.empty else frame, TUNING_METRIC)
    row = best.iloc[0]
    return {p: float(row[p]) for p in tuning_parameters(results, name)}, valid


def tuning_parameters(results: Path, name: str) -> list[str]:
    return json.loads((results / "tuning" / name / "sweep.json").read_text())["parameters"]


def scenario_gains(name: str, results: Path = RESULTS) -> dict:
    """The tuned parameters as the scenario file's variant holds them now."""
    scenario_name, variant = TUNING[name]
    scenario = variant_scenario(load_scenario(diagrams_dir() / f"{scenario_name}.yaml"),
                                variant)
    return {p: float(get_field(scenario, p)) for p in tuning_parameters(results, name)}


def tuned_text(sweep: str) -> str:
    """The gains a tuning sweep chose, as its scenario file holds them: "kp 1, ki 0"."""
    return ", ".join(f"{p.rsplit('.', 1)[-1]} {v:g}" for p, v in scenario_gains(sweep).items())
