"""Parameter sweeps: a sweep file, its points, and the resumable Dask run of them.

A sweep file (YAML, `SweepSpec`) names a base scenario, the variants to run and the
parameters: a `grid` of dotted scenario paths with lists of values (Cartesian product) and
optionally `random` samples over per-path ranges (every sample with every grid point).
`load_sweep` resolves every point's scenario (variant text, then the overrides, then the
scenario's own validation) before anything runs. `run_sweep` submits one task per point to
a Dask client; each finished run is written at once to `DIR/runs/<key>.json` (atomically)
and the table `DIR/results.csv` is rewritten, so an interrupted sweep rerun on the same
folder only runs the keys it lacks. `SweepResult.load(DIR)` reads the table back.
"""

import dataclasses as dc
import hashlib
import itertools
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..scenario.loader import (differences, dump_scenario, load_yaml, read_scenario_file,
                              scenario_from_text)
from ..scenario.schema import Scenario, UserError
from ..station.preflight import load_scenario
from ..station.simulation import TenthLines
from .compare import variant_scenario

@dc.dataclass
class Range:
    """Uniform in [low, high]; with `log`, uniform in log (low > 0); with `integer`, a
    uniform integer in [low, high] (seeds, tick counts)."""

    low: float = 0.0
    high: float = 1.0
    log: bool = False
    integer: bool = False


@dc.dataclass
class Normal:
    """Normal with `mean` and standard deviation `std` (an error known by its spread)."""

    mean: float = 0.0
    std: float = 1.0


@dc.dataclass
class RandomSamples:
    samples: int = 0  # number of samples (each combined with every grid point)
    seed: int = 0
    ranges: dict[str, Range] = dc.field(default_factory=dict)  # dotted path -> range
    normal: dict[str, Normal] = dc.field(default_factory=dict)  # dotted path -> normal


@dc.dataclass
class SweepSpec:
    """A sweep file."""

    scenario: str = ""  # the base scenario file, relative to the sweep file's folder
    variants: list[str] = dc.field(default_factory=list)  # of the scenario; empty: all
    grid: dict[str, list[float]] = dc.field(default_factory=dict)  # dotted path -> values
    random: RandomSamples | None = None
    duration: float | None = None  # [s] overrides the scenario's simulated time
    metrics: list[str] = dc.field(default_factory=list)  # comparison_metrics kept; empty: all


@dc.dataclass
class Point:
    """One run: a variant of the base scenario with the parameter values applied."""

    index: int
    variant: str
    params: dict[str, float]
    scenario_yaml: str  # resolved: what the worker builds
    key: str  # run_key of its scenario and variant


@dc.dataclass
class Sweep:
    source: str
    spec: SweepSpec
    parameters: list[str]  # the dotted paths: one table column each
    grid_axes: list[str]
    metrics: list[str]
    points: list[Point]


def run_key(scenario: Scenario, variant: str) -> str:
    """The table's row identity, stable across processes and sessions: a hash of the variant
    and of the fields of `scenario` that differ from the schema's defaults
    (`loader.differences`; its `variants` left out), so that a schema change that only adds
    a field with its default keeps every stored run's key. (A change of a default value
    keeps the keys of the runs that leave it unset although they now simulate another
    scenario: such a change removes the stored runs it concerns.)"""
    defaults = type(scenario)()
    changed = differences(dc.replace(scenario, variants=defaults.variants), defaults)
    text = json.dumps(changed, sort_keys=True)
    return hashlib.sha256(f"{variant}\n{text}".encode()).hexdigest()[:16]


def metric_names() -> list[str]:
    """The keys of `comparison_metrics`, in its order."""
    from ..analysis.metrics import COMPARISON_KEYS

    return list(COMPARISON_KEYS)


def _read_spec(path: Path) -> SweepSpec:
    return load_yaml(read_scenario_file(path, "sweep file"), str(path), SweepSpec)


def draw_samples(spec: SweepSpec, source: str) -> list[dict]:
    """The parameter values of every point before the variants: grid x random."""
    for path, values in spec.grid.items():
        if not values:
            raise UserError(f"{source}: 'grid.{path}' is an empty list; give at least "
                                "one value")
    grid = [dict(zip(spec.grid, values)) for values in itertools.product(*spec.grid.values())]
    r = spec.random
    if r is None:
        return grid
    if r.samples < 1:
        raise UserError(f"{source}: 'random.samples' = {r.samples}; allowed: >= 1")
    if not r.ranges and not r.normal:
        raise UserError(f"{source}: 'random' has neither 'ranges' nor 'normal'; give "
                            "dotted paths with {low, high} or {mean, std}")
    both = [p for p in r.normal if p in r.ranges]
    if both:
        raise UserError(f"{source}: '{both[0]}' is in both 'random.ranges' and "
                            "'random.normal'")
    for path, normal in r.normal.items():
        if path in spec.grid:
            raise UserError(f"{source}: '{path}' is in both 'grid' and 'random.normal'")
        if not (math.isfinite(normal.mean) and math.isfinite(normal.std) and
                normal.std >= 0.0):
            raise UserError(f"{source}: 'random.normal.{path}' has mean = {normal.mean}, "
                                f"std = {normal.std}; allowed: finite, std >= 0")
    for path, span in r.ranges.items():
        where = f"random.ranges.{path}"
        if path in spec.grid:
            raise UserError(f"{source}: '{path}' is in both 'grid' and 'random.ranges'")
        if span.integer and (span.log or not (float(span.low).is_integer() and
                                              float(span.high).is_integer())):
            raise UserError(f"{source}: '{where}' draws integers: give whole low and high "
                                "and no log")
        if not (math.isfinite(span.low) and math.isfinite(span.high) and
                span.low <= span.high):
            raise UserError(f"{source}: '{where}' has low = {span.low} > high = "
                                f"{span.high}; allowed: finite low <= high")
        if span.log and span.low <= 0.0:
            raise UserError(f"{source}: '{where}' is log-uniform and needs low > 0, got "
                                f"{span.low}")
    rng = np.random.default_rng(r.seed)
    drawn = []
    for _ in range(r.samples):
        values = {}
        for path, span in r.ranges.items():
            if span.integer:
                values[path] = int(rng.integers(int(span.low), int(span.high), endpoint=True))
            elif span.log:
                values[path] = float(np.exp(rng.uniform(np.log(span.low), np.log(span.high))))
            else:
                values[path] = float(rng.uniform(span.low, span.high))
        for path, normal in r.normal.items():
            values[path] = float(rng.normal(normal.mean, normal.std))
        drawn.append(values)
    return [{**g, **d} for g in grid for d in drawn]


def load_sweep(path, duration: float | None = None,
               grid: dict[str, list[float]] | None = None) -> Sweep:
    """Reads a sweep file and resolves (and validates) the scenario of every point;
    `duration` overrides the file's, and `grid` its grid (e.g. one widened past an edge).
    Raises UserError naming the file and the key."""
    path = Path(path)
    source = str(path)
    spec = _read_spec(path)
    if grid is not None:
        spec = dc.replace(spec, grid=grid)
    if not spec.scenario:
        raise UserError(f"{source}: 'scenario' (the base scenario file) is missing")
    if not spec.grid and spec.random is None:
        raise UserError(f"{source}: give the parameters in 'grid' and/or 'random'")
    if not (path.parent / spec.scenario).is_file():
        raise UserError(f"{source}: 'scenario': no such file {path.parent / spec.scenario} "
                            "(the path is relative to the sweep file's folder)")
    base = load_scenario(path.parent / spec.scenario)
    variants = spec.variants or list(base.variants)
    unknown = [v for v in variants if v not in base.variants]
    if unknown:
        raise UserError(f"{source}: 'variants': unknown {unknown}; {spec.scenario} has: "
                            + ", ".join(base.variants))
    known = metric_names()
    bad = [m for m in spec.metrics if m not in known]
    if bad:
        raise UserError(f"{source}: 'metrics': unknown {bad}; allowed: "
                            + ", ".join(known))
    duration = spec.duration if duration is None else duration
    fixed = {} if duration is None else {"duration": duration}
    samples = draw_samples(spec, source)
    points = []
    for variant in variants:
        for params in samples:
            shown = ", ".join(f"{k}={v:g}" for k, v in params.items())
            scenario = variant_scenario(base, variant, {**params, **fixed},
                                        f"{source}: variant '{variant}', point {shown}")
            points.append(make_point(len(points), variant, params, scenario))
    keys = [p.key for p in points]
    if len(set(keys)) != len(keys):
        raise UserError(f"{source}: some points resolve to the same scenario (repeated "
                            "values?); each run must differ")
    parameters = list(spec.grid) + (list(spec.random.ranges) + list(spec.random.normal)
                                    if spec.random else [])
    return Sweep(source, spec, parameters, list(spec.grid), spec.metrics or known, points)


def make_point(index: int, variant: str, params: dict, scenario) -> Point:
    """The point that runs `scenario` (resolved: the variant applied), shown in the table
    as `variant` with `params`."""
    # A run's key is what it simulates: the other variants' texts do not change it (so
    # writing tuned gains into a variant leaves the stored runs of the others).
    text = dump_scenario(dc.replace(scenario, variants={}))
    return Point(index, variant, params, text, run_key(scenario, variant))


class RunTimeout(RuntimeError):
    """A run exceeded the sweep's --run-timeout."""


def _deadline_hook(run_timeout: float | None):
    """before_run hook of run_station: a monitor that stops the run past the wall-clock
    deadline (checked at every simulator step)."""
    if run_timeout is None:
        return None
    from pydrake.systems.framework import EventStatus

    def hook(simulator):
        deadline = time.perf_counter() + run_timeout

        def monitor(context):
            if time.perf_counter() > deadline:
                raise RunTimeout(f"the run took longer than {run_timeout:g} s wall time "
                                 f"(stopped at t = {context.get_time():.3f} s)")
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)

    return hook


def run_point(scenario_yaml: str, run_timeout: float | None = None) -> dict:
    """Task: runs one point inside a worker; returns status, error, wall time, real-time
    factor and the comparison metrics. Any exception of the run (a numerical fault, a
    singularity stop, an invalid point) becomes an `error` result instead of ending the
    sweep."""
    from ..station.builder import build_diagram
    from ..analysis.metrics import comparison_metrics
    from ..station.simulation import run_station

    start = time.perf_counter()
    try:
        scenario = scenario_from_text(scenario_yaml, "task scenario", dumped=True)
        result = run_station(build_diagram(scenario), scenario.duration, progress=False,
                             before_run=_deadline_hook(run_timeout))
    except RunTimeout as e:
        return {"status": "timeout", "error": str(e),
                "wall_time_s": time.perf_counter() - start}
    except Exception as e:  # noqa: BLE001 -- the fault is the row's content
        return {"status": "error", "error": f"{type(e).__name__}: {e}",
                "wall_time_s": time.perf_counter() - start}
    return {"status": "ok", "error": "", "wall_time_s": result.wall_time_s,
            "realtime_factor": result.realtime_factor, **comparison_metrics(result)}


def _write_atomic(path: Path, write) -> None:
    """`write(tmp_path)` then a rename: a reader never sees a half-written file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def runs_belong(folder, sweep: Sweep) -> bool:
    """Whether every run stored in `folder` is a point of `sweep` (the same resolved
    scenario): false for the runs of another version of the scenarios or of the sweep."""
    planned = {p.key for p in sweep.points}
    return all(json.loads(path.read_text())["key"] in planned
               for path in (Path(folder) / "runs").glob("*.json"))


class SweepResult:
    """The result folder of a sweep: `runs/<key>.json` per finished run, `sweep.json`
    (the parameters, grid axes and metrics), and the tables `results.csv` and
    `results.parquet`."""

    def __init__(self, folder, sweep: Sweep):
        self.folder = Path(folder)
        self.runs = self.folder / "runs"
        self.sweep = sweep
        self.columns = (["key", "index", "variant"] + sweep.parameters + sweep.metrics +
                        ["status", "valid", "error", "wall_time_s", "realtime_factor"])
        self.rows = {}
        if self.runs.is_dir():
            for path in sorted(self.runs.glob("*.json")):
                row = _judged(json.loads(path.read_text()))
                self.rows[row["key"]] = row
        planned = {p.key for p in sweep.points}
        foreign = [k for k in self.rows if k not in planned]
        if foreign:
            raise UserError(
                f"{self.folder}: holds {len(foreign)} runs of another sweep (or of other "
                "parameter values / duration); give another --out or remove the folder")

    def start(self) -> None:
        self.runs.mkdir(parents=True, exist_ok=True)
        info = {"sweep_file": self.sweep.source, "parameters": self.sweep.parameters,
                "grid_axes": self.sweep.grid_axes, "metrics": self.sweep.metrics,
                "points": len(self.sweep.points)}
        _write_atomic(self.folder / "sweep.json",
                      lambda tmp: tmp.write_text(json.dumps(info, indent=2) + "\n"))

    def add(self, point: Point, outcome: dict) -> dict:
        """Persists one finished run (the JSON file first: it is the record) and rewrites
        the CSV table."""
        row = {"key": point.key, "index": point.index, "variant": point.variant,
               **point.params,
               **{m: outcome.get(m, float("nan")) for m in self.sweep.metrics},
               "status": outcome["status"], "valid": run_is_valid(outcome),
               "error": outcome["error"],
               "wall_time_s": outcome["wall_time_s"],
               "realtime_factor": outcome.get("realtime_factor", float("nan"))}
        _write_atomic(self.runs / f"{point.key}.json",
                      lambda tmp: tmp.write_text(json.dumps(row) + "\n"))
        self.rows[point.key] = row
        self.write_tables(parquet=False)
        return row

    def frame(self):
        import pandas as pd

        rows = sorted(self.rows.values(), key=lambda r: r["index"])
        return pd.DataFrame(rows, columns=self.columns)

    def write_tables(self, parquet: bool = True) -> None:
        frame = self.frame()
        _write_atomic(self.folder / "results.csv", lambda tmp: frame.to_csv(tmp, index=False))
        if parquet:
            _write_atomic(self.folder / "results.parquet",
                          lambda tmp: frame.to_parquet(tmp, index=False))

    @staticmethod
    def load(folder):
        """The table of a result folder as a pandas DataFrame, one row per finished run
        (read from the per-run records, so also of an interrupted sweep)."""
        import pandas as pd

        folder = Path(folder)
        info_path = folder / "sweep.json"
        if not info_path.is_file():
            raise UserError(f"{folder}: not a sweep result folder (no sweep.json)")
        info = json.loads(info_path.read_text())
        rows = [json.loads(p.read_text()) for p in sorted((folder / "runs").glob("*.json"))]
        columns = (["key", "index", "variant"] + info["parameters"] + info["metrics"] +
                   ["status", "valid", "error", "wall_time_s", "realtime_factor"])
        frame = pd.DataFrame(list(map(_judged, rows)), columns=columns)
        frame = frame.sort_values("index", kind="stable").reset_index(drop=True)
        frame.attrs.update(info)
        return frame


@dc.dataclass
class SweepRun:
    """What `run_sweep` did."""

    total: int
    skipped: int  # already in the folder
    ran: int
    failed: int  # error or timeout rows among `ran`
    interrupted: bool


def run_sweep(sweep: Sweep, folder, client, run_timeout: float | None = None,
              stop=None, progress: bool = True) -> SweepRun:
    """Runs the points whose keys `folder` lacks on `client`, persisting each as it
    finishes. With `stop` (a threading.Event) set, cancels the runs in flight and returns
    with `interrupted`; the finished ones are kept."""
    from distributed import wait
    from tqdm import tqdm

    result = SweepResult(folder, sweep)
    result.start()
    todo = [p for p in sweep.points if p.key not in result.rows]
    skipped = len(sweep.points) - len(todo)
    futures = {}
    for p in todo:
        future = client.submit(run_point, p.scenario_yaml, run_timeout,
                               key=f"hfic-run-{p.key}", pure=False)
        futures[future] = p
    failed = ran = 0
    name = Path(sweep.source).stem
    bar = tqdm(total=len(sweep.points), initial=skipped, unit="run", disable=not progress,
               dynamic_ncols=True, desc=name) if sys.stderr.isatty() or not progress else \
        TenthLines(len(sweep.points), skipped, time.perf_counter(), lambda n, total, percent,
                   wall: f"{name}: {n:.0f}/{total} runs ({percent} %), {failed} failed, wall "
                   f"{wall:.0f} s")  # (off a terminal: a line per tenth)
    pending = set(futures)
    interrupted = False
    try:
        while pending:
            if stop is not None and stop.is_set():
                interrupted = True
                break
            try:
                finished = wait(pending, timeout=0.2, return_when="FIRST_COMPLETED").done
            except TimeoutError:
                continue
            for future in finished:
                pending.discard(future)
                point = futures[future]
                try:
                    outcome = future.result()
                except Exception as e:  # noqa: BLE001 -- e.g. KilledWorker after retries
                    outcome = {"status": "error", "error": f"{type(e).__name__}: {e}",
                               "wall_time_s": float("nan")}
                row = result.add(point, outcome)
                ran += 1
                failed += row["status"] != "ok"
                bar.set_postfix(failed=failed, remaining=len(pending), refresh=False)
                bar.update(1)
    finally:
        bar.close()
        if pending:
            client.cancel(list(pending))
    if not interrupted:  # (results.csv is already up to date)
        result.write_tables()
    return SweepRun(len(sweep.points), skipped, ran, failed, interrupted)


VALIDITY_METRICS = ("contact_loss_count", "within_envelope")


def run_is_valid(outcome: dict) -> bool:
    """Whether a run counts (the `valid` column): it finished (`ok`) with no contact-loss
    phase, inside the robot's envelope (no joint at its velocity limit, no commanded torque
    at its limit, no safety stop: metrics.comparison_metrics' `within_envelope`)."""
    return outcome.get("status") == "ok" and outcome.get("contact_loss_count") == 0 and \
        bool(outcome.get("within_envelope"))


def _judged(row: dict) -> dict:
    """A stored run's row, with `valid` from its metrics if it was stored before the column
    existed (and has them)."""
    if "valid" not in row and all(m in row for m in VALIDITY_METRICS):
        row = {**row, "valid": run_is_valid(row)}
    return row


def best_points(frame, metric: str, maximize: bool = False, valid_only: bool = False):
    """Per variant, the `ok` row with the lowest (or highest) `metric`; with `valid_only`,
    among the runs with no contact-loss phase that stay inside the robot's envelope (the
    tuning criterion of the reproduction's baselines)."""
    ok = frame[frame["status"] == "ok"].dropna(subset=[metric])
    if valid_only:  # (a table built by hand may lack the column: judged by its metrics)
        valid = ok["valid"] == True if "valid" in ok.columns else \
            ok.apply(lambda row: run_is_valid(row.to_dict()), axis=1)  # noqa: E712
        ok = ok[valid.astype(bool)]
    if ok.empty:
        return ok
    index = (ok.groupby("variant", sort=False)[metric].idxmax() if maximize else
             ok.groupby("variant", sort=False)[metric].idxmin())
    return ok.loc[index.values]

