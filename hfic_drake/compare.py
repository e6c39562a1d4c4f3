"""Running a scenario's controller variants side by side, and searching the speed limit.

`compare` runs every entry of `scenario.variants` (a name and the YAML applied on top of the
scenario) on the same trajectory and returns the results with `metrics.comparison_metrics`.
`speed_limits` searches the scenario's `speed_scale` per variant for the fastest run without
contact loss, and stops at the actuator limits (torque or joint-velocity saturation).
Given a Dask client (`executor.dask_client`), both run their simulations in parallel on its
workers: the variants at once, and several speed scales per search round.
"""

import dataclasses as dc
from pathlib import Path

from . import visualization
from .builder import build_diagram
from .executor import gather, scenario_from_text, simulate_text, total_threads
from .metrics import comparison_metrics
from .scenario import Scenario, ScenarioError, apply_scenario_text, dump_scenario
from .simulation import Interrupted, SimulationResult, run_station, simulate


def variant_scenario(scenario: Scenario, name: str, overrides: dict | None = None,
                     source: str | None = None) -> Scenario:
    """The scenario of one variant, then the dotted `overrides` (e.g. {"speed_scale": 2.0},
    see overrides.with_overrides) on top, validated; errors name `source` (default: the
    variant)."""
    from .overrides import with_overrides

    if name not in scenario.variants:
        raise ScenarioError(f"variants: no variant '{name}'; the scenario has: "
                            + ", ".join(scenario.variants))
    variant = apply_scenario_text(scenario, scenario.variants[name],
                                  source or f"variants.{name}")
    if not overrides:
        return variant
    return with_overrides(variant, overrides, source or f"variants.{name}")


def _in_run(error: Interrupted, variant: str, where: str) -> Interrupted:
    error.variant, error.where = variant, where
    return error


def compare(scenario: Scenario, names=None, progress: bool = True, log=print,
            html_dir=None, client=None,
            stop=None) -> dict[str, tuple[SimulationResult, dict]]:
    """Runs the variants (all by default); returns name -> (result, metrics). With
    `html_dir`, each run is recorded in Meshcat and saved as `html_dir/<name>.html` (in
    this process: workers never start Meshcat); otherwise, with a Dask `client`, the
    variants run in parallel on its workers (`stop`: see executor.gather)."""
    names = names or list(scenario.variants)
    if client is not None and html_dir is None:
        log(f"running {len(names)} variants on {total_threads(client)} Dask workers ...")
        texts = [dump_scenario(variant_scenario(scenario, name)) for name in names]
        results = gather(client, client.map(simulate_text, texts, pure=False), stop)
        return {name: (r, comparison_metrics(r)) for name, r in zip(names, results)}
    runs = {}
    for name in names:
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
    # A run ended by a safety limit (safety.on_limit: stop) is over the limits too.
    if (metrics["torque_saturation_time_s"] > 0.0 or metrics["velocity_saturation_time_s"] > 0.0
            or metrics["safety_stop"]):
        return "actuator limit"
    return None


def metrics_of_run(result: SimulationResult) -> dict:
    """The comparison metrics of a run, and whether a safety stop ended it early."""
    return {**comparison_metrics(result), "safety_stop": result.partial}


def metrics_of_text(scenario_yaml: str) -> dict:
    """Task: the comparison metrics of one run (the logs stay in the worker)."""
    return metrics_of_run(simulate_text(scenario_yaml))


def speed_limit(scenario: Scenario, name: str, low: float, high: float, iterations: int,
                progress: bool = True, log=print, client=None) -> SpeedLimit:
    """`speed_limits` of one variant."""
    return speed_limits(scenario, [name], low, high, iterations, progress, log, client)[name]


def speed_limits(scenario: Scenario, names: list[str], low: float, high: float,
                 iterations: int, progress: bool = True, log=print, client=None,
                 stop=None) -> dict[str, SpeedLimit]:
    """Searches speed_scale in [low, high] per variant: the largest scale whose run keeps
    contact throughout the path phase and never saturates an actuator.

    After the two ends, each of `iterations` rounds probes k scales evenly spaced inside
    the bracket [largest good, smallest failing] of every variant still searching, and
    narrows the bracket to the probes around the first failure: k = 1 (serially, without
    a client) is a bisection; with a Dask client k is the number of workers shared by the
    variants, so a round shrinks the bracket (k + 1) times."""

    def evaluate(probes: list[tuple[str, float]]) -> list[tuple[dict, str | None]]:
        texts = [dump_scenario(variant_scenario(scenario, n, {"speed_scale": scale}))
                 for n, scale in probes]
        if client is None:
            all_metrics = []
            for (n, scale), text in zip(probes, texts):
                try:
                    all_metrics.append(metrics_of_run(simulate(scenario_from_text(text),
                                                               progress=progress)))
                except Interrupted as e:
                    raise _in_run(e, n, f"variant '{n}' at speed_scale {scale:.4f}") \
                        from None
        else:
            all_metrics = gather(client, client.map(metrics_of_text, texts, pure=False),
                                 stop)
        out = []
        for (n, scale), metrics in zip(probes, all_metrics):
            failure = _fails(metrics)
            log(f"  {n}: speed_scale {scale:.4f}: peak TCP speed "
                f"{metrics['peak_tcp_speed_m_s']:.3f} m/s, joint-speed norm "
                f"{metrics['peak_joint_speed_norm_rad_s']:.3f} rad/s -> {failure or 'ok'}")
            out.append((metrics, failure))
        return out

    found = {}
    brackets = {}  # name -> [good scale, good metrics, bad scale, bad failure]
    ends = evaluate([(n, s) for n in names for s in (high, low)])
    for i, n in enumerate(names):
        (top_metrics, top_failure), (low_metrics, low_failure) = ends[2 * i], ends[2 * i + 1]
        if top_failure is None:
            found[n] = SpeedLimit(n, high, False, "search range", top_metrics)
        elif low_failure is not None:  # no speed in the range works: the low run's metrics
            found[n] = SpeedLimit(n, 0.0, low_failure == "actuator limit",
                                  f"{low_failure} already at speed_scale {low}", low_metrics)
        else:
            brackets[n] = [low, low_metrics, high, top_failure]
    for _ in range(iterations):
        if not brackets:
            break
        k = 1 if client is None else max(1, total_threads(client) // len(brackets))
        probes = [(n, b[0] + (b[2] - b[0]) * j / (k + 1))
                  for n, b in brackets.items() for j in range(1, k + 1)]
        results = evaluate(probes)
        for n, b in brackets.items():
            mine = [(scale, m, f) for (pn, scale), (m, f) in zip(probes, results) if pn == n]
            failures = [(scale, f) for scale, _, f in mine if f is not None]
            if failures:
                b[2], b[3] = min(failures, key=lambda x: x[0])
            passing = [(scale, m) for scale, m, f in mine if f is None and scale < b[2]]
            if passing:
                b[0], b[1] = max(passing, key=lambda x: x[0])
    for n, (good, good_metrics, _, bad_failure) in brackets.items():
        found[n] = SpeedLimit(n, good, bad_failure == "actuator limit", bad_failure,
                              good_metrics)
    return {n: found[n] for n in names}
