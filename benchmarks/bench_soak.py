"""Soak: a sweep of many short runs on a LocalCluster of 2 workers; each worker's resident
memory over the sweep, the throughput, and that every run's row is in the table once.

    python benchmarks/bench_soak.py [--runs N] [--duration S] [--workers W]

The runs are the hybrid controller of `circle_flat.yaml`, N distinct speed scales of
`--duration` simulated seconds each: short, so that the figures are those of building a
diagram and starting a run, which a long study repeats thousands of times. Each worker runs
one point first (its imports, its kernels, its first diagram), then the sweep starts;
a worker's memory is the resident set of its process and of every process it started (its
run processes: the figure a batch system's memory limit sees), printed at the start, every 100
runs and at the end. The table is checked at the end: every planned key once, no other,
every run `ok`.
"""

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

from hfic_drake.runs.executor import dask_client, in_run_process
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.runs.sweep import SweepResult, load_sweep, run_point, run_sweep

_MIB = 2.0 ** 20


def resident_mib() -> float:
    """On a worker: the resident memory of this process and its descendants [MiB]."""
    import psutil

    process = psutil.Process()
    total = process.memory_info().rss
    for child in process.children(recursive=True):
        try:
            total += child.memory_info().rss
        except psutil.NoSuchProcess:
            pass
    return total / _MIB


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=500)
    parser.add_argument("--duration", type=float, default=0.1, help="simulated s per run")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--every", type=int, default=100, help="runs between memory lines")
    args = parser.parse_args()
    scales = [round(0.5 + i / args.runs, 6) for i in range(args.runs)]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "soak.yaml"
        path.write_text(f"scenario: {diagrams_dir() / 'circle_flat.yaml'}\n"
                        f"variants: [hybrid]\ngrid: {{speed_scale: {scales}}}\n"
                        f"duration: {args.duration}\n")
        sweep = load_sweep(path)
        out = Path(tmp) / "out"
        print(f"{len(sweep.points)} runs of {args.duration:g} s simulated (circle_flat, "
              f"hybrid) on {args.workers} workers; load average "
              f"{' '.join(f'{x:.1f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
        with dask_client(workers=args.workers) as client:
            # Each worker's warm-up, as its tasks run (in its run process).
            client.run(in_run_process, f"{run_point.__module__}:{run_point.__name__}",
                       sweep.points[0].scenario_yaml)
            lines = []

            def memory(done: int) -> None:
                rss = client.run(resident_mib)
                lines.append((done, rss))
                print(f"  {done:5d} runs: " + ", ".join(
                    f"worker {i} {mib:7.1f} MiB" for i, mib in enumerate(rss.values())),
                    flush=True)

            memory(0)
            status = {}
            start = time.perf_counter()
            thread = threading.Thread(target=lambda: status.update(
                run=run_sweep(sweep, out, client, progress=False)))
            thread.start()
            mark = args.every
            while thread.is_alive():
                thread.join(0.2)
                done = len(list((out / "runs").glob("*.json"))) if out.is_dir() else 0
                if done >= mark and thread.is_alive():
                    memory(done)
                    mark += args.every
            wall = time.perf_counter() - start
            if lines[-1][0] != len(sweep.points):
                memory(len(sweep.points))
        first, last = lines[0][1], lines[-1][1]
        for i, worker in enumerate(first):
            print(f"  worker {i}: {first[worker]:.1f} -> {last[worker]:.1f} MiB, grew "
                  f"{last[worker] - first[worker]:.1f} MiB "
                  f"({(last[worker] - first[worker]) / len(sweep.points) * args.workers:.2f}"
                  " MiB per run it ran, if shared evenly)")
        table = SweepResult.load(out)
        inside = float(table["wall_time_s"].mean())
        print(f"  {len(sweep.points) / wall * 60:.1f} runs per minute ({wall:.1f} s wall); a "
              f"run takes {inside:.3f} s inside its process and "
              f"{wall * args.workers / len(sweep.points) - inside:.3f} s around it (building "
              "its diagram, the executor, the table)")
        planned = {p.key for p in sweep.points}
        keys = list(table["key"])
        missing, foreign = planned - set(keys), set(keys) - planned
        twice = len(keys) - len(set(keys))
        failed = int((table["status"] != "ok").sum())
        print(f"  table: {len(keys)} rows for {len(planned)} planned runs; missing "
              f"{len(missing)}, twice {twice}, foreign {len(foreign)}, not ok {failed}; "
              f"sweep reported ran {status['run'].ran}, failed {status['run'].failed}")
        if missing or foreign or twice or failed:
            raise SystemExit("the soak's table is not complete and exact")


if __name__ == "__main__":
    main()
