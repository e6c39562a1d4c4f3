"""`hfic robot` and `hfic control` in real time against their lockstep run: 20 s of Exp. 1
(hybrid) on each arm, both processes in a private network namespace.

    python benchmarks/bench_realtime.py [--duration 20] [--arms lwr,panda] [--out DIR]
                                        [--plain]

The two processes run as a real setup would run them (docs/hardware.md): the robot on CPU 0,
the controller on CPU 1 at SCHED_FIFO priority 80 with its memory locked (`--cpu`,
`--rt-priority`; the namespace is then `unshare -n`, which needs root, as the priority does).
`--plain` runs both on the normal scheduler wherever the kernel puts them (`unshare -rn`).

Prints per arm: the controller's latency (status received -> command published) p50 / p99 /
p99.9 / max, its ticks over 1 ms and its phases (drivers/control.py); the robot's late commands (not in within its deadline,
0.7 ms), ticks on the expiry fallback, ticks it started behind the wall clock and its largest
lag; the force RMS error (the path phase, metrics.force_errors) of the real-time run and of
the lockstep run, and their ratio. Goals on this 2-core machine class (issue 27): p99 <= 500
us, p99.9 <= 1 ms, at most 0.1 % of ticks over 1 ms, force RMS within 10 % of lockstep.
Run it on a free machine: the figures are wall-clock ones.
"""

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

from hfic_drake.analysis.metrics import force_errors
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.results import SimulationResult

SETUP = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"
REALTIME = {"robot": "--cpu 0", "control": "--cpu 1 --rt-priority 80"}
FILES = {"lwr": "exp1_figure_eight_flat.yaml", "panda": "panda/exp1_figure_eight_flat.yaml"}
HFIC = f"{shlex.quote(sys.executable)} -m hfic_drake.cli"


def pair(scenario: Path, duration: float, out: Path, flags: str, plain: bool) -> dict:
    """Both processes in a namespace; their JSON summaries and the robot's log."""
    robot_flags, control_flags = ("", "") if plain else (REALTIME["robot"],
                                                         REALTIME["control"])
    out.mkdir(parents=True, exist_ok=True)
    common = (f"{shlex.quote(str(scenario))} --scenario-text "
              f"'controller: !HybridForceImpedance {{}}' --duration {duration} --out {out} "
              f"--overwrite {flags}")
    # (The controller's timeout is long: a robot that falls behind the wall clock is a
    # figure to report, not a lost robot.)
    script = (f"{SETUP} || exit 97; {HFIC} robot {common} {robot_flags} --json "
              f"{out}/robot.json > {out}/robot.log 2>&1 & R=$!; {HFIC} control {common} "
              f"{control_flags} --timeout 30 --json {out}/control.json > {out}/control.log "
              "2>&1; C=$?; wait $R; echo $C $?")
    run = subprocess.run(["unshare", "-rn" if plain else "-n", "bash", "-c", script],
                         capture_output=True, text=True)
    codes = run.stdout.split()
    if codes != ["0", "0"]:
        print(f"{scenario.name} {flags or 'real time'}: exit codes (control, robot) {codes}; "
              f"see {out}")
    return {"codes": codes, "robot": json.loads((out / "robot.json").read_text()),
            "control": json.loads((out / "control.json").read_text()),
            "log": SimulationResult.load(next(out.glob("*_robot_*.npz")))}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--arms", default="lwr,panda")
    parser.add_argument("--out", default=None, help="keep the runs here (default: a temp dir)")
    parser.add_argument("--plain", action="store_true",
                        help="no CPUs, no priority: the normal scheduler (unshare -rn)")
    args = parser.parse_args()
    if not args.plain and os.geteuid() != 0:
        parser.error("the real-time setup needs root (SCHED_FIFO, unshare -n); or --plain")
    root = Path(args.out or tempfile.mkdtemp(prefix="bench_realtime_"))
    print("setup: " + ("the normal scheduler, no CPU pinning" if args.plain else
                       f"robot {REALTIME['robot']}; controller {REALTIME['control']}"))
    for arm in args.arms.split(","):
        scenario = diagrams_dir() / FILES[arm]
        real = pair(scenario, args.duration, root / arm / "realtime", "", args.plain)
        lock = pair(scenario, args.duration, root / arm / "lockstep", "--lockstep", args.plain)
        lat, driver = real["control"]["latency"], real["robot"]["driver"]
        ticks = lat["ticks"]
        rms = {k: force_errors(r["log"])["force_rms_error_N"]
               if r["log"].t[-1] > r["log"].path_end_time else float("nan")
               for k, r in (("realtime", real), ("lockstep", lock))}
        print(f"{arm}: Exp. 1 hybrid, {args.duration:g} s in real time (robot real-time factor "
              f"{real['log'].realtime_factor:.3f}, simulated {real['log'].duration:.3f} s"
              f"{', ' + real['log'].stop_reason if real['log'].stop_reason else ''})")
        print(f"  controller latency: p50 {lat['p50_us']:.0f} us, p99 {lat['p99_us']:.0f} us, "
              f"p99.9 {lat['p99.9_us']:.0f} us, max {lat['max_us']:.0f} us; "
              f"{lat['over_1ms']} of {ticks} ticks over 1 ms "
              f"({100.0 * lat['over_1ms'] / ticks:.2f} %)")
        print("    of which, p50 (p99): " + ", ".join(
            f"{name} {lat[key + '_p50_us']:.0f} ({lat[key + '_p99_us']:.0f}) us" for name, key in
            (("status read", "read"), ("controller half", "controller"),
             ("command", "command"))))
        print(f"  robot: {driver['late_ticks']} late commands of {driver['ticks']} ticks "
              f"({100.0 * driver['late_ticks'] / max(1, driver['ticks']):.2f} %), "
              f"{driver['fallback_ticks']} on the expiry fallback, {driver['behind_ticks']} "
              f"ticks behind the wall clock (max lag {driver['max_lag_ms']:.2f} ms)")
        print(f"  force RMS error: real time {rms['realtime']:.4f} N, lockstep "
              f"{rms['lockstep']:.4f} N, ratio {rms['realtime'] / rms['lockstep']:.3f}")
    print(f"runs in {root}")


if __name__ == "__main__":
    main()
