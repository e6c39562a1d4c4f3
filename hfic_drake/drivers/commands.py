"""The two commands on the driver messages: `hfic robot` and `hfic control` (their options,
output and exit codes; cli.py loads the scenario and checks the output paths first).

    hfic robot   SCENARIO [--lcm URL [--allow-network]] [--status-channel C]
                 [--command-channel C] [--lockstep] [--cpu N] [--timeout S] [--deadline S] ...
    hfic control SCENARIO [--lcm URL [--allow-network]] [--status-channel C]
                 [--command-channel C] [--lockstep] [--cpu N] [--rt-priority N]
                 [--timeout S] [--max-bad N] ...

Exit codes: drivers/__init__.py.
"""

import dataclasses as dc
import json
import sys

from .bus import DEFAULT_URL  # (the rest is imported by the commands: --help stays light)

EXIT_NUMERICAL_FAULT, EXIT_SAFETY, EXIT_PEER_LOST, EXIT_PROTOCOL, EXIT_INTERRUPTED = \
    1, 3, 4, 5, 130


def add_arguments(parser, role: str) -> None:
    """The bus options of both commands, and the role's own ("robot" or "control")."""
    parser.add_argument("--lcm", default=DEFAULT_URL,
                        help=f"LCM URL (default: Drake's, {DEFAULT_URL}: this host only)")
    parser.add_argument("--allow-network", action="store_true",
                        help="allow a URL with ttl > 0 (its messages leave this host: anyone "
                        "on the network could then command the arm)")
    parser.add_argument("--status-channel", default=None,
                        help="status channel (default: PANDA_STATUS or IIWA_STATUS, by arm)")
    parser.add_argument("--command-channel", default=None,
                        help="command channel (default: PANDA_COMMAND or IIWA_COMMAND)")
    parser.add_argument("--lockstep", action="store_true",
                        help="the robot waits for each status's command: deterministic, "
                        "reproduces hfic run (both processes need it)")
    parser.add_argument("--json", default=None, help="write the summary as JSON")
    parser.add_argument("--cpu", type=int, default=None,
                        help="run on this CPU only (e.g. the robot on 0, the controller on 1)")
    if role == "robot":
        parser.add_argument("--timeout", type=float, default=10.0,
                            help="lockstep: seconds without a command before giving up "
                            "(exit 4; default 10)")
        parser.add_argument("--deadline", type=float, default=0.7,
                            help="real time: ms after its status within which a command is "
                            "in time (default 0.7; later ones are counted late)")
    else:
        parser.add_argument("--timeout", type=float, default=None,
                            help="seconds without a status before the controller stops "
                            "(exit 4; default 0.5, with --lockstep 5: a loaded machine may "
                            "stall the robot, which waits)")
        parser.add_argument("--max-bad", type=int, default=20,
                            help="unusable (non-finite) statuses in a row that stop it "
                            "(exit 5; default 20)")
        parser.add_argument("--rt-priority", type=int, default=None,
                            help="answer the statuses at this SCHED_FIFO priority (1-99) with "
                            "the memory locked, as libfranka does (needs root or an rtprio "
                            "limit; default: the normal scheduler)")


def check_options(args) -> None:
    """The URL, the multicast route and the real-time settings, before the scenario is even
    loaded."""
    from . import realtime
    from .bus import check_route, parse_url

    realtime.check(args.cpu, getattr(args, "rt_priority", None))
    group, port, _ = parse_url(args.lcm, args.allow_network)
    check_route(group, port)


def _bus(args) -> dict:
    timeout = args.timeout if args.timeout is not None else 5.0 if args.lockstep else 0.5
    return dict(url=args.lcm, allow_network=args.allow_network,
                status_channel=args.status_channel, command_channel=args.command_channel,
                lockstep=args.lockstep, timeout=timeout, cpu=args.cpu)


def _write_json(path, values: dict) -> None:
    from pathlib import Path

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(values, indent=2) + "\n")
    print(f"wrote the summary to {path}")


def robot_command(args, scenario, log_path) -> int:
    """`hfic robot`: runs the simulated robot; writes its log as `hfic run` does."""
    from ..analysis.metrics import summary
    from ..analysis.report import format_summary
    from ..station.results import StopKind
    from .robot import PeerLost, ProtocolFault, RobotOptions, run_robot

    options = RobotOptions(**_bus(args), deadline=args.deadline * 1e-3)
    try:
        run = run_robot(scenario, options)
    except PeerLost as e:
        print(f"hfic robot: the controller: {e}; nothing simulated", file=sys.stderr)
        return EXIT_PEER_LOST
    except ProtocolFault as e:
        print(f"hfic robot: protocol fault: {e}; nothing simulated", file=sys.stderr)
        return EXIT_PROTOCOL
    result, stats = run.result, run.stats
    values = summary(result)
    print(format_summary(values))
    print(f"  driver: {stats.ticks} ticks, {stats.late_ticks} late commands, "
          f"{stats.fallback_ticks} ticks on the expiry fallback "
          f"{[[round(a, 3), round(b, 3)] for a, b in stats.fallback_phases]}, "
          f"{stats.bad_commands} bad commands, success rate >= {stats.min_success_rate:.3f}, "
          f"{stats.behind_ticks} ticks behind real time (max lag {stats.max_lag_ms:.2f} ms)")
    log = result.save(log_path)
    print(f"wrote the log to {log}")
    if args.json:
        _write_json(args.json, {**values, "protocol": run.protocol,
                                "lockstep": run.lockstep, "driver": dc.asdict(stats),
                                "stop_reason": result.stop_reason})
    if result.stop_kind == StopKind.SIGNAL:
        print(f"hfic robot: {result.stop_reason}; the partial log is kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    if result.stop_kind == StopKind.DRIVER:
        print(f"hfic robot: {result.stop_reason}", file=sys.stderr)
        return EXIT_PROTOCOL if run.fault else EXIT_PEER_LOST
    if result.stop_kind == StopKind.SAFETY:
        print(f"hfic robot: {result.stop_reason}", file=sys.stderr)
        return EXIT_SAFETY
    return 0


def control_command(args, scenario, log_path) -> int:
    """`hfic control`: runs the controller half; writes its latency log."""
    from .control import ControlOptions, run_control

    options = ControlOptions(**_bus(args), max_bad=args.max_bad, rt_priority=args.rt_priority)
    run = run_control(scenario, options)
    stats = run.stats
    latency = run.latency_summary()
    if latency:
        print(f"  latency (status -> command): p50 {latency['p50_us']:.0f} us, p99 "
              f"{latency['p99_us']:.0f} us, p99.9 {latency['p99.9_us']:.0f} us, max "
              f"{latency['max_us']:.0f} us; {latency['over_1ms']} of {latency['ticks']} "
              "ticks over 1 ms")
        print(f"  of which, p50 (p99): status read {latency['read_p50_us']:.0f} "
              f"({latency['read_p99_us']:.0f}) us, controller half "
              f"{latency['controller_p50_us']:.0f} ({latency['controller_p99_us']:.0f}) us, "
              f"command {latency['command_p50_us']:.0f} ({latency['command_p99_us']:.0f}) us")
    print(f"  statuses: {stats.stale_statuses} stale before the first answer, "
          f"{stats.nonincreasing} with a utime not increasing, "
          f"{stats.bad_statuses} unusable, {stats.undecodable} undecodable, "
          f"{stats.superseded} superseded, {stats.same_tick} on a tick already run, "
          f"{stats.passed_ticks} ticks passed over; clamps: {stats.torque_clamps} torque, "
          f"{stats.rate_limits} rate")
    log = run.save(log_path)
    print(f"wrote the controller's log to {log}")
    if args.json:
        _write_json(args.json, {"latency": latency, "lockstep": args.lockstep,
                                "stats": dc.asdict(stats), "exit_code": run.code})
    if run.code:
        print(f"hfic control: {stats.stop}" + ("; the log is kept" if run.code == 130 else ""),
              file=sys.stderr)
    return run.code
