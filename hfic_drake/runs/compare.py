"""Running a scenario's controller variants side by side, and on a grid of speed scales.

`compare` runs every entry of `scenario.variants` (a name and the YAML applied on top of the
scenario) on the same trajectory and returns the results with `metrics.comparison_metrics`.
`speed_curves` runs variants on a grid of `speed_scale` values: the curves of
`speed_study`, with their contact-loss and actuator-limit onsets. Given a Dask client
(`executor.dask_client`), both run their simulations in parallel on its workers.
"""

from pathlib import Path

from ..analysis.metrics import comparison_metrics
from ..analysis.speed_study import SpeedCurve
from ..scenario.loader import apply_scenario_text, dump_scenario, scenario_from_text
from ..scenario.overrides import with_overrides
from ..scenario.schema import Scenario, UserError, path_start_time
from ..station.results import SimulationResult
from ..station.simulation import Interrupted, simulate
from ..systems import visualization
from .executor import gather, simulate_text, total_threads


def variant_scenario(scenario: Scenario, name: str, overrides: dict | None = None,
                     source: str | None = None) -> Scenario:
    """The scenario of one variant, then the dotted `overrides` (e.g. {"speed_scale": 2.0},
    see overrides.with_overrides) on top, validated; errors name `source` (default: the
    variant)."""
    if name not in scenario.variants:
        raise UserError(f"variants: no variant '{name}'; the scenario has: "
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
            html_dir=None, client=None, stop=None,
            title: str = "scenario") -> dict[str, tuple[SimulationResult, dict]]:
    """Runs the variants (all by default); returns name -> (result, metrics). With
    `html_dir`, each run is recorded in Meshcat and saved as `html_dir/<name>.html`, titled
    "`title`: variant <name>" (in this process: workers never start Meshcat); otherwise,
    with a Dask `client`, the variants run in parallel on its workers (`stop`: see
    executor.gather)."""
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
        page = None if html_dir is None else Path(html_dir) / f"{name}.html"
        try:
            result = simulate(variant, progress=progress, html=page,
                              title=f"{title}: variant {name}", meshcat=(
                None if page is None else visualization.start_meshcat(port=0)))
        except Interrupted as e:
            raise _in_run(e, name, f"variant '{name}'; done: {', '.join(runs) or 'none'}") \
                from None
        if page is not None:
            log(f"wrote the playback page {page} ({page.stat().st_size / 1e6:.2f} MB)")
        runs[name] = (result, comparison_metrics(result))
    return runs


def metrics_of_text(scenario_yaml: str) -> dict:
    """Task: the comparison metrics of one run (the logs stay in the worker)."""
    return comparison_metrics(simulate_text(scenario_yaml))


def covering_duration(scenario: Scenario, speed_scale: float) -> float:
    """The simulated time that holds the whole path at `speed_scale`, from the scenario's own
    duration (which holds it at the scenario's speed scale): a path run k times slower
    takes at most k times as long (its speed ramps do not stretch)."""
    start = path_start_time(scenario)
    return start + (scenario.duration - start) * max(1.0, scenario.speed_scale / speed_scale)


def speed_curves(scenario: Scenario, names: list[str], scales: list[float],
                 progress: bool = True, log=print, client=None,
                 stop=None) -> dict[str, SpeedCurve]:
    """Every variant of `names` at every speed scale (each run long enough for its whole
    path), in parallel on a Dask `client` if given; returns variant -> SpeedCurve."""
    scales = sorted(float(s) for s in scales)
    probes = [(n, s) for n in names for s in scales]
    texts = []
    for n, scale in probes:
        variant = variant_scenario(scenario, n)
        texts.append(dump_scenario(with_overrides(
            variant, {"speed_scale": scale, "duration": covering_duration(variant, scale)},
            f"variants.{n} at speed_scale {scale}")))
    log(f"running {len(texts)} runs ({len(names)} variants x {len(scales)} speed scales)"
        + (f" on {total_threads(client)} Dask workers ..." if client else " ..."))
    if client is None:
        metrics = []
        for (n, scale), text in zip(probes, texts):
            try:
                metrics.append(comparison_metrics(simulate(
                    scenario_from_text(text, dumped=True), progress=progress)))
            except Interrupted as e:
                raise _in_run(e, n, f"variant '{n}' at speed_scale {scale:.4f}") from None
    else:
        metrics = gather(client, client.map(metrics_of_text, texts, pure=False), stop)
    return {n: SpeedCurve(n, scales, [m for (pn, _), m in zip(probes, metrics) if pn == n])
            for n in names}
