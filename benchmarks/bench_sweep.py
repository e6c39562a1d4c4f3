"""Wall time of the same 8 sweep runs on a LocalCluster of 1 worker and of 2 workers, in one
invocation, and the speed-up.

    python benchmarks/bench_sweep.py [--duration S] [--runs N]

The runs are the hybrid controller on the fast circle (`circle_flat.yaml`, on the table from
the start), N distinct speed scales of `--duration` simulated seconds each. Each cluster is
warmed up first (every worker imports pydrake and builds one diagram), so the figures are
of the runs, not of the process start. The time of one run inside its worker tells
contention from overhead: if it grows with the number of workers, the cores were not free
(on a shared machine the ratio is what the free cores allowed: run it on an idle one).
"""

import argparse
import tempfile
import time
from pathlib import Path

from hfic_drake.runs.executor import dask_client
from hfic_drake.scenario.loader import scenario_from_text
from hfic_drake.runs.sweep import SweepResult, load_sweep, run_sweep
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.builder import build_diagram


def warm_up(scenario_yaml: str) -> None:
    """On each worker: import pydrake and the package, build one diagram."""
    build_diagram(scenario_from_text(scenario_yaml, dumped=True))


def timed_sweep(sweep, workers: int, folder: Path) -> tuple[float, float]:
    """(wall time of the sweep, mean wall time of one run inside its worker) [s]."""
    with dask_client(workers=workers) as client:
        client.run(warm_up, sweep.points[0].scenario_yaml)
        start = time.perf_counter()
        status = run_sweep(sweep, folder, client, progress=False)
        wall = time.perf_counter() - start
    if status.ran != len(sweep.points) or status.failed:
        raise RuntimeError(f"the benchmark sweep did not complete: {status}")
    return wall, float(SweepResult.load(folder)["wall_time_s"].mean())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.5, help="simulated s per run")
    parser.add_argument("--runs", type=int, default=8)
    args = parser.parse_args()
    scales = [round(0.5 + 0.25 * i, 2) for i in range(args.runs)]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.yaml"
        path.write_text(f"scenario: {diagrams_dir() / 'circle_flat.yaml'}\n"
                        f"variants: [hybrid]\ngrid: {{speed_scale: {scales}}}\n"
                        f"duration: {args.duration}\n")
        sweep = load_sweep(path)
        walls = {n: timed_sweep(sweep, n, Path(tmp) / f"out{n}") for n in (1, 2)}
    print(f"{len(sweep.points)} runs of {args.duration} s simulated (circle_flat, hybrid)")
    for n, (wall, run) in walls.items():
        print(f"  {n} worker{'s' if n > 1 else ' '}: {wall:7.2f} s wall; one run takes "
              f"{run:.2f} s in its worker")
    print(f"  speed-up on 2 workers: {walls[1][0] / walls[2][0]:.2f}x")


if __name__ == "__main__":
    main()
