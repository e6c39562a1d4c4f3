"""The driver boundary (drivers/): the wire conventions in one process, and the two processes
`hfic robot` and `hfic control` against each other (or against a faulty driver,
tests/fake_driver.py), each pair in a private network namespace it makes itself
(`unshare -rn`, multicast on its loopback): their traffic reaches no host interface, and
parallel tests cannot cross."""

import json
import math
import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm

from hfic_drake.drivers.bus import DEFAULT_URL, ROUTE_FIX, parse_url
from hfic_drake.drivers.robot import RobotStats, _Driver
from hfic_drake.drivers.wire import (IIWA, PANDA, SKIP, STOP, ControllerWire, RobotWire,
                                     check_command, check_status)
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.scenario.schema import UserError
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.results import SimulationResult
from hfic_drake.station.simulation import simulate

NETNS_SETUP = ("ip link set lo up && ip link set lo multicast on && "
               "ip route add 224.0.0.0/4 dev lo")
HFIC = f"{shlex.quote(sys.executable)} -m hfic_drake.cli"
HYBRID = "controller: !HybridForceImpedance {}"


def _netns_permitted() -> bool:
    try:
        return subprocess.run(["unshare", "-rn", "true"], capture_output=True,
                              timeout=30).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


# (In CI, as for Chromium and the notebook runner, a missing namespace fails the tests.)
needs_netns = pytest.mark.skipif(not os.environ.get("CI") and not _netns_permitted(),
                                 reason="unshare -rn (a private network namespace) is not "
                                 "permitted on this machine")


def in_netns(script: str, route: bool = True, timeout: float = 400,
             user: bool = True) -> subprocess.CompletedProcess:
    """`script` in a private network namespace; in a user namespace of its own too unless
    `user` is False (then it needs root, and keeps root's right to real-time priorities)."""
    setup = NETNS_SETUP if route else "ip link set lo up"
    return subprocess.run(["unshare", "-rn" if user else "-n", "bash", "-c",
                           f"{setup} || exit 97; {script}"],
                          capture_output=True, text=True, timeout=timeout,
                          cwd=Path(__file__).parents[1])


def _codes(stdout: str) -> dict:
    return {k: int(v) for k, v in (w.split("=") for w in stdout.split() if "=" in w)}


def _process(role: str, scenario: Path, text: str, duration: float, out: Path, flags=""):
    return (f"{HFIC} {role} {shlex.quote(str(scenario))} --scenario-text {shlex.quote(text)} "
            f"--duration {duration} --out {out} --json {out}/{role}.json {flags} "
            f"> {out}/{role}.log 2>&1")


def _pair(scenario, text, duration, out, robot_flags="", control_flags="",
          between="wait $C", user=True):
    """Both processes; `between` runs while they do (default: wait for the controller)."""
    return in_netns(f"{_process('robot', scenario, text, duration, out, robot_flags)} & R=$!; "
                    f"{_process('control', scenario, text, duration, out, control_flags)} & "
                    f"C=$!; {between}; wait $C; echo control=$?; wait $R; echo robot=$?",
                    user=user)


def _wait_running(out: Path) -> str:
    """bash: until the robot runs (its log says so)."""
    return f"until grep -q 'running' {out}/robot.log 2>/dev/null; do sleep 0.05; done"


# --- The wire, in one process. --------------------------------------------------------------

@pytest.mark.parametrize("protocol", [PANDA, IIWA], ids=lambda p: p.name)
def test_the_wire_carries_the_drivers_conventions(protocol):
    """Status and command through pydrake's senders and receivers: the torques' signs as on
    the drivers' wire (iiwa measured, Panda external negated) and back, the command's utime
    that of its status, the Panda's torque mode."""
    bus = DrakeLcm("memq://")
    robot = RobotWire(protocol, bus, protocol.status_channel, protocol.command_channel)
    control = ControllerWire(protocol, bus, protocol.status_channel, protocol.command_channel)
    q, v = np.linspace(-1, 1, 7), np.linspace(0.1, 0.7, 7)
    tau, ext = np.arange(7) + 10.0, np.full(7, 3.0)
    robot.send(123000, q, v, tau, np.zeros(7), ext, success_rate=0.97)
    (data,) = control.poll(0)
    msg = control.decode(data)
    assert check_status(protocol, msg) == ("", "")
    if protocol is PANDA:
        assert list(msg.joint_torque) == list(tau)
        assert list(msg.joint_torque_external) == list(-ext)
        assert (msg.control_mode, msg.robot_mode, msg.control_command_success_rate) == \
            (4, 2, 0.97)
    else:
        assert list(msg.joint_torque_measured) == list(-tau)
        assert list(msg.joint_torque_external) == list(ext)
    status = control.read(data, msg)
    assert status.utime == 123000
    np.testing.assert_array_equal(status.q, q)
    np.testing.assert_array_equal(status.v, v)
    np.testing.assert_array_equal(status.tau, tau)
    command = np.arange(7) * 1.5 - 4.0
    for utime in (123000, 1734543210123456):  # the sim's clock, an epoch clock
        control.send(command, utime)
        (data,) = robot.poll(0)
        msg = robot.decode(data)
        assert check_command(protocol, msg) == ""
        received = robot.read(data, msg)
        assert received.utime == utime
        np.testing.assert_array_equal(received.torque, command)
        if protocol is PANDA:
            assert msg.control_mode_expected == 4 and msg.num_joint_position == 0


def test_unusable_statuses_and_commands_are_named():
    """A wrong joint count or control mode stops the controller, a non-finite value skips
    the status; a bad command says which field."""
    from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_panda_status

    good = lcmt_iiwa_status()
    good.num_joints = 7
    for name in ("joint_position_measured", "joint_velocity_estimated", "joint_position_commanded",
                 "joint_position_ipo", "joint_torque_measured", "joint_torque_commanded",
                 "joint_torque_external"):
        setattr(good, name, [0.0] * 7)
    assert check_status(IIWA, good) == ("", "")
    six = lcmt_iiwa_status.decode(good.encode())
    six.num_joints = 6
    for name in ("joint_position_measured", "joint_velocity_estimated", "joint_position_commanded",
                 "joint_position_ipo", "joint_torque_measured", "joint_torque_commanded",
                 "joint_torque_external"):
        setattr(six, name, [0.0] * 6)
    kind, what = check_status(IIWA, six)
    assert kind == STOP and "num_joints 6" in what
    nan = lcmt_iiwa_status.decode(good.encode())
    nan.joint_velocity_estimated = [0.0, math.nan] + [0.0] * 5
    kind, what = check_status(IIWA, nan)
    assert kind == SKIP and what.startswith("joint_velocity_estimated not finite")
    panda = lcmt_panda_status()
    panda.num_joints = 7
    for name in ("joint_position", "joint_position_desired", "joint_velocity",
                 "joint_velocity_desired", "joint_acceleration_desired", "joint_torque",
                 "joint_torque_desired", "joint_torque_external"):
        setattr(panda, name, [0.0] * 7)
    panda.control_mode = 1
    kind, what = check_status(PANDA, panda)
    assert kind == STOP and "control_mode 1" in what
    command = lcmt_iiwa_command()
    command.num_torques, command.joint_torque = 7, [0.0] * 6 + [math.inf]
    assert check_command(IIWA, command).startswith("joint_torque not finite")


def test_the_success_rate_is_libfrankas_over_the_last_100_ticks():
    """control_command_success_rate: the fraction of the last 100 ticks whose command came
    in time (the same double as the mean of the window)."""
    driver = _Driver(None, None, RobotStats(), PANDA.expiry, PANDA.max_torque_rate)
    assert driver.success_rate() == 1.0
    rng = np.random.default_rng(0)
    came = rng.random(600) < np.repeat([0.95, 0.3, 0.7], 200)
    for k, c in enumerate(came):
        driver.record(bool(c))
        window = came[max(0, k + 1 - 100):k + 1]
        assert driver.success_rate() == float(np.mean(window)), k
    assert driver.success_rate() < 0.8


def test_the_bus_url_is_checked():
    assert DEFAULT_URL == DrakeLcm().get_lcm_url()  # Drake's default
    assert parse_url(DEFAULT_URL) == ("239.255.76.67", 7667, 0)
    with pytest.raises(UserError, match="--allow-network"):
        parse_url("udpm://239.241.129.92:20185?ttl=1")
    assert parse_url("udpm://239.241.129.92:20185?ttl=1", allow_network=True)[2] == 1
    with pytest.raises(UserError, match="inside one process"):
        parse_url("memq://")
    with pytest.raises(UserError, match="not a multicast group"):
        parse_url("udpm://10.0.0.1:20185?ttl=0")


class _CountingTrajectory:
    def __init__(self, trajectory):
        self.trajectory, self.calls = trajectory, 0

    def motion(self, t):
        self.calls += 1
        return self.trajectory.motion(t)


def test_the_desired_motion_prepared_ahead_is_the_ticks_value():
    """`hfic control` computes the next tick's desired motion while it waits for the status
    (sources.prepare): an evaluation at that time reads exactly those values without
    computing them; at any other time it computes."""
    from hfic_drake.station.builder import build_halves

    halves = build_halves(load_scenario(diagrams_dir() / "exp1_figure_eight_flat.yaml"))
    source = halves.controller.GetSubsystemByName("desired_motion_source")
    counting = _CountingTrajectory(halves.plan.trajectory)
    vars(source)["_trajectory"] = counting
    context = source.CreateDefaultContext()
    port = source.get_output_port()
    t = 2.345
    expected = halves.plan.trajectory.motion(t).to_vector()
    source.prepare(t)
    assert counting.calls == 1
    context.SetTime(t)
    assert np.array_equal(port.Eval(context), expected) and counting.calls == 1
    context.SetTime(t + 0.001)
    assert np.array_equal(port.Eval(context),
                          halves.plan.trajectory.motion(t + 0.001).to_vector())
    assert counting.calls == 2


@pytest.mark.parametrize("flags, message", [
    ("--cpu 99", "--cpu 99: this process may run on CPUs"),
    ("--rt-priority 0", "--rt-priority 0: SCHED_FIFO's priorities are 1 to 99")])
def test_real_time_options_are_checked_before_anything_runs(tmp_path, capsys, flags, message):
    from hfic_drake.cli import main

    code = main(["control", str(diagrams_dir() / "exp1_figure_eight_flat.yaml"), "--out",
                 str(tmp_path), *flags.split()])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())


# --- Two processes. -------------------------------------------------------------------------

def _equal_to_hfic_run(scenario: Path, text: str, duration: float, log: Path):
    reference = simulate(load_scenario(scenario, f"{text}\nduration: {duration}"),
                         progress=False)
    lockstep = SimulationResult.load(log)
    assert len(lockstep.t) == len(reference.t)
    for name in ("q", "v", "tau_commanded", "tau_applied", "contact_wrench", "normal_force",
                 "F_desired", "p_desired"):
        assert np.array_equal(getattr(lockstep, name), getattr(reference, name)), name
    return reference


@needs_netns
@pytest.mark.parametrize("scenario", ["exp1_figure_eight_flat.yaml",
                                      "panda/exp3_cylinder_fast.yaml", "press_cylinder.yaml"])
def test_lockstep_reproduces_hfic_run(tmp_path, scenario):
    """Lockstep on both arms gives `hfic run`'s logs bit for bit: the gravity the driver adds
    (the true model) is the one the controller took off (its exact model), and the
    command of a status drives the plant steps after the status's own, as in the diagram.
    (press_cylinder: 0.3 s in contact, pressing 10 N.)"""
    path = diagrams_dir() / scenario
    run = _pair(path, HYBRID, 0.3, tmp_path, "--lockstep", "--lockstep")
    assert _codes(run.stdout) == {"control": 0, "robot": 0}, \
        (tmp_path / "robot.log").read_text() + (tmp_path / "control.log").read_text()
    (log,) = tmp_path.glob("*_robot_*.npz")
    reference = _equal_to_hfic_run(path, HYBRID, 0.3, log)
    if scenario == "press_cylinder.yaml":
        assert reference.normal_force[-1] > 5.0  # (in contact)
    control = json.loads((tmp_path / "control.json").read_text())
    assert control["stats"]["ticks"] == 300
    # The latency's three phases (status read, controller half, command) add up to it.
    (control_log,) = tmp_path.glob("*_control_*.npz")
    ticks = np.load(control_log)
    assert ticks["phases_us"].shape == (300, 3) and (ticks["phases_us"] > 0.0).all()
    assert np.allclose(ticks["phases_us"].sum(axis=1), ticks["latency_us"], rtol=0, atol=1e-6)
    assert json.loads((tmp_path / "robot.json").read_text())["driver"]["late_ticks"] == 0


def _root_netns_permitted() -> bool:
    try:
        return os.geteuid() == 0 and subprocess.run(
            ["unshare", "-n", "true"], capture_output=True, timeout=30).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


@pytest.mark.skipif(not _root_netns_permitted(), reason="SCHED_FIFO and unshare -n need root")
def test_lockstep_at_real_time_priority_on_its_own_cpu_reproduces_hfic_run(tmp_path):
    """--rt-priority (SCHED_FIFO, the memory locked) and --cpu change when the ticks run,
    not what they compute."""
    path = diagrams_dir() / "exp1_figure_eight_flat.yaml"
    cpus = sorted(os.sched_getaffinity(0))
    run = _pair(path, HYBRID, 0.3, tmp_path, f"--lockstep --cpu {cpus[0]}",
                f"--lockstep --cpu {cpus[-1]} --rt-priority 20", user=False)
    assert _codes(run.stdout) == {"control": 0, "robot": 0}, \
        (tmp_path / "robot.log").read_text() + (tmp_path / "control.log").read_text()
    (log,) = tmp_path.glob("*_robot_*.npz")
    _equal_to_hfic_run(path, HYBRID, 0.3, log)


@needs_netns
def test_a_refused_real_time_priority_is_one_line_before_any_command(tmp_path):
    """In a user namespace SCHED_FIFO is refused: the controller says so, with what to
    set, once it is built and before it answers anything."""
    path = diagrams_dir() / "exp1_figure_eight_flat.yaml"
    run = in_netns(f"{HFIC} control {path} --duration 0.1 --rt-priority 50 --out {tmp_path}")
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "--rt-priority 50: SCHED_FIFO refused" in lines[0]
    assert "rtprio 99" in lines[0]


@needs_netns
def test_the_controller_stops_when_the_robot_dies(tmp_path):
    """The robot killed mid-run: the controller publishes nothing more and stops within
    100 ms of its timeout, with one line and exit code 4; its log is kept."""
    path = diagrams_dir() / "exp1_figure_eight_flat.yaml"
    run = _pair(path, HYBRID, 5.0, tmp_path, between=f"{_wait_running(tmp_path)}; "
                "sleep 0.4; kill -9 $R")
    codes = _codes(run.stdout)
    assert codes["control"] == 4
    control = json.loads((tmp_path / "control.json").read_text())
    # Within 100 ms of its timeout, counted from the last status heard, once the tick that
    # status started is done (on a loaded machine a tick can take tens of ms).
    (log,) = tmp_path.glob("*_control_*.npz")
    last_tick = np.load(log)["latency_us"][-1] * 1e-6
    assert 0.5 <= control["stats"]["silence_s"] <= 0.6 + last_tick
    errors = [line for line in (tmp_path / "control.log").read_text().splitlines()
              if line.startswith("hfic control:")]
    assert errors == [errors[0]] and "the robot: no status for 0.5 s" in errors[0]


@needs_netns
def test_the_robot_falls_back_when_the_controller_dies(tmp_path):
    """The controller killed mid-run: the robot's commands expire (iiwa: 50 ms) and the
    driver's fallback holds the arm to the end, counted and kept as a phase; exit 0."""
    path = diagrams_dir() / "exp1_figure_eight_flat.yaml"
    run = _pair(path, HYBRID, 1.2, tmp_path, between=f"{_wait_running(tmp_path)}; "
                "sleep 0.3; kill -9 $C")
    assert _codes(run.stdout)["robot"] == 0, (tmp_path / "robot.log").read_text()
    driver = json.loads((tmp_path / "robot.json").read_text())["driver"]
    assert driver["fallback_ticks"] > 100 and len(driver["fallback_phases"]) == 1
    start, end = driver["fallback_phases"][0]
    assert end == pytest.approx(1.199, abs=2e-3) and 0.0 < start < 1.1  # (the robot may lag)
    assert driver["late_ticks"] > 100
    result = SimulationResult.load(next(tmp_path.glob("*_robot_*.npz")))
    assert np.isfinite(result.q).all() and np.abs(result.v[-100:]).max() < 0.1  # held


@needs_netns
def test_sigint_ends_both_with_code_130_and_their_logs(tmp_path):
    path = diagrams_dir() / "exp1_figure_eight_flat.yaml"
    run = _pair(path, HYBRID, 5.0, tmp_path, between=f"{_wait_running(tmp_path)}; "
                "sleep 0.3; kill -INT $C $R")
    assert _codes(run.stdout) == {"control": 130, "robot": 130}
    assert list(tmp_path.glob("*_robot_*.npz")) and list(tmp_path.glob("*_control_*.npz"))
    assert "interrupted by SIGINT" in (tmp_path / "robot.log").read_text()


@needs_netns
def test_a_command_in_the_iiwa_start_guard_stops_the_robot(tmp_path):
    """A controller that skips the start guard (--lockstep against a real-time robot) is
    refused as drake-iiwa-driver refuses it: exit 5, nothing simulated."""
    path = diagrams_dir() / "exp1_figure_eight_flat.yaml"
    ready = f"until grep -q 'waiting for the robot' {tmp_path}/control.log; do sleep 0.05; done"
    run = in_netns(f"{_process('control', path, HYBRID, 0.5, tmp_path, '--lockstep --timeout 1')}"
                   f" & C=$!; {ready}; {_process('robot', path, HYBRID, 0.5, tmp_path)}; "
                   "echo robot=$?; wait $C; echo control=$?")
    assert _codes(run.stdout) == {"control": 4, "robot": 5}
    assert "start guard" in (tmp_path / "robot.log").read_text()


def _against_fake(tmp_path, arm: str, fault: str):
    scenario = diagrams_dir() / ("panda/" if arm == "panda" else "") / \
        "exp1_figure_eight_flat.yaml"
    q0 = " ".join(str(x) for x in load_scenario(scenario).robot.arm.q0_deg)
    fake = Path(__file__).with_name("fake_driver.py")
    control = _process("control", scenario, HYBRID, 5.0, tmp_path, "--timeout 0.3")
    ready = f"until grep -q 'waiting for the robot' {tmp_path}/control.log; do sleep 0.05; done"
    run = in_netns(f"{control} & C=$!; {ready}; {shlex.quote(sys.executable)} {fake} {arm} {fault} "
                   f"{tmp_path}/fake.json {q0}; wait $C; echo control=$?")
    return (_codes(run.stdout)["control"], json.loads((tmp_path / "fake.json").read_text()),
            json.loads((tmp_path / "control.json").read_text()),
            (tmp_path / "control.log").read_text())


@needs_netns
@pytest.mark.parametrize("arm, fault", [("iiwa", "joints"), ("panda", "mode")])
def test_a_misconfigured_driver_stops_the_controller(tmp_path, arm, fault):
    """A wrong joint count (iiwa) or control mode (Panda): no command at all, exit 5, the
    line names the field."""
    code, fake, control, log = _against_fake(tmp_path, arm, fault)
    assert code == 5 and fake["commands"] == 0
    assert ("num_joints 6" if fault == "joints" else "control_mode 1") in control["stats"]["stop"]


@needs_netns
def test_bad_statuses_are_skipped_counted_and_never_give_a_bad_command(tmp_path):
    """Non-finite statuses, utimes going back (the iiwa driver's -1 at its start) and
    undecodable messages are skipped and counted exactly; every command sent is finite and
    answers an increasing utime after the start guard; the controller runs until the
    statuses stop (exit 4)."""
    code, fake, control, log = _against_fake(tmp_path, "iiwa", "bad")
    stats = control["stats"]
    assert code == 4 and fake["finite"]
    assert fake["commands"] == 600 - 250 - 10 - 10 - 7  # (the guard, NaN, backwards, garbage)
    assert np.all(np.diff(fake["utimes"]) > 0) and min(fake["utimes"]) >= 250000
    assert (stats["bad_statuses"], stats["nonincreasing"], stats["undecodable"]) == (10, 10, 12)
    assert stats["first_bad_status"].startswith("joint_velocity_estimated not finite")
    # The start guard: the 250 statuses of its first 250 ms of utime (less the 5 garbage among
    # them, and any a newer one superseded while the controller was descheduled).
    assert 200 <= stats["guard_statuses"] <= 245


@needs_netns
def test_without_a_multicast_route_the_commands_say_how_to_add_one(tmp_path):
    path = diagrams_dir() / "exp1_figure_eight_flat.yaml"
    run = in_netns(f"{HFIC} control {path} --duration 0.1 --out {tmp_path}", route=False)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hfic: error:") and ROUTE_FIX in lines[0]


def test_a_force_source_off_the_wire_is_refused_before_anything_runs(tmp_path, capsys):
    from hfic_drake.cli import main

    code = main(["control", str(diagrams_dir() / "press_cylinder.yaml"), "--scenario-text",
                 "sensing: {force_source: !WristFTSensor {}}", "--out", str(tmp_path)])
    assert code == 2 and "!MomentumObserver" in capsys.readouterr().err
