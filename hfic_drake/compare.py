"""Running a scenario's controller variants side by side, and searching the speed limit.

`compare` runs every entry of `scenario.variants` (a name and the YAML applied on top of the
scenario) on the same trajectory and returns the results with `metrics.comparison_metrics`.
`speed_limit` bisects the scenario's `speed_scale` per variant for the fastest run without
contact loss, and stops at the actuator limits (torque or joint-velocity saturation).
"""

import dataclasses as dc
from pathlib import Path

from . import visualization
from .builder import build_diagram
from .metrics import comparison_metrics
from .scenario import Scenario, ScenarioError, apply_scenario_text
from .simulation import Interrupted, SimulationResult, run_station, simulate


def variant_scenario(scenario: Scenario, name: str, source: str | None = None,
                     **overrides) -> Scenario:
    """The scenario of one variant, with dataclass-field overrides (e.g. speed_scale);
    `source` names them in errors (default: the variant)."""
    if name not in scenario.variants:
        raise ScenarioError(f"variants: no variant '{name}'; the scenario has: "
                            + ", ".join(scenario.variants))
    return apply_scenario_text(dc.replace(scenario, **overrides), scenario.variants[name],
                               source or f"variants.{name}")


def _in_run(error: Interrupted, variant: str, where: str) -> Interrupted:
    error.variant, error.where = variant, where
    return error


def compare(scenario: Scenario, names=None, progress: bool = True, log=print,
            html_dir=None) -> dict[str, tuple[SimulationResult, dict]]:
    """Runs the variants (all by default); returns name -> (result, metrics). With
    `html_dir`, each run is recorded in Meshcat and saved as `html_dir/<name>.html`."""
    runs = {}
    for name in names or list(scenario.variants):
        log(f"running variant '{name}' ...")
        variant = variant_scenario(scenario, name)
        try:
            if html_dir is None:
                result = simulate(variant, progress=progress)
            else:
                meshcat = visualization.start_meshcat(port=0)
                station = build_diagram(variant, meshcat=meshcat)
                result = run_station(station, variant.duration, progress,
                                     before_run=visualization.recording_hook(meshcat))
        except Interrupted as e:
            raise _in_run(e, name, f"variant '{name}'; done: {', '.join(runs) or 'none'}") \
                from None
        if html_dir is not None:
            page = Path(html_dir) / f"{name}.html"
            page.parent.mkdir(parents=True, exist_ok=True)
            size = visualization.record_to_html(meshcat, page)
            log(f"wrote the playback page {page} ({size / 1e6:.2f} MB)")
        runs[name] = (result, comparison_metrics(result))
    return runs


@dc.dataclass
class SpeedLimit:
    variant: str
    speed_scale: float  # the fastest scale found without contact loss
    stopped_at_actuator_limit: bool  # the search ended on saturation, not on contact loss
    limited_by: str  # "contact loss", "actuator limit" or "search range"
    metrics: dict  # comparison_metrics of the run at speed_scale (or at `low` if none works)

    def as_dict(self) -> dict:
        """The JSON object of `hfic speed-limit --json`: the metrics plus the search result."""
        return {"speed_scale": self.speed_scale,
                "stopped_at_actuator_limit": self.stopped_at_actuator_limit,
                "limited_by": self.limited_by, **self.metrics}


def _fails(metrics: dict) -> str | None:
    """Why a run ends the search: contact loss (what is searched for) before saturation."""
    if metrics["contact_loss_count"] > 0:
        return "contact loss"
    if metrics["torque_saturation_time_s"] > 0.0 or metrics["velocity_saturation_time_s"] > 0.0:
        return "actuator limit"
    return None


def speed_limit(scenario: Scenario, name: str, low: float, high: float, iterations: int,
                progress: bool = True, log=print) -> SpeedLimit:
    """Bisects speed_scale in [low, high] for variant `name`: the largest scale whose run
    keeps contact throughout the path phase and never saturates an actuator."""

    def run(scale):
        try:
            result = simulate(variant_scenario(scenario, name, speed_scale=scale),
                              progress=progress)
        except Interrupted as e:
            raise _in_run(e, name, f"variant '{name}' at speed_scale {scale:.4f}") from None
        metrics = comparison_metrics(result)
        # A run ended by a safety limit (safety.on_limit: stop) is over the limits too.
        failure = "actuator limit" if result.partial else _fails(metrics)
        log(f"  {name}: speed_scale {scale:.4f}: peak TCP speed "
            f"{metrics['peak_tcp_speed_m_s']:.3f} m/s, joint-speed norm "
            f"{metrics['peak_joint_speed_norm_rad_s']:.3f} rad/s -> {failure or 'ok'}")
        return metrics, failure

    top_metrics, top_failure = run(high)
    if top_failure is None:
        return SpeedLimit(name, high, False, "search range", top_metrics)
    low_metrics, failure = run(low)
    if failure is not None:  # no speed in the range works: the metrics are of the low run
        return SpeedLimit(name, 0.0, failure == "actuator limit",
                          f"{failure} already at speed_scale {low}", low_metrics)
    good_metrics = low_metrics
    good, bad, bad_failure = low, high, top_failure
    for _ in range(iterations):
        middle = 0.5 * (good + bad)
        metrics, failure = run(middle)
        if failure is None:
            good, good_metrics = middle, metrics
        else:
            bad, bad_failure = middle, failure
    return SpeedLimit(name, good, bad_failure == "actuator limit", bad_failure, good_metrics)
