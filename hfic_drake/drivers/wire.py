"""Each arm's robot-driver protocol on the wire, through pydrake's senders and receivers.

The Panda speaks drake-franka-driver's (`lcmt_panda_status` in, `lcmt_panda_command` out,
`--control_mode=torque`: control_mode_expected 4 and torques only); the LWR speaks
drake-iiwa-driver's torque-only one (`lcmt_iiwa_*`, `--torque_only`; the iiwa is the LWR's
successor with the same 7-joint messages). Both drivers add gravity to the torque they get,
expire a command by its utime (Panda 0.1 s, iiwa 50 ms) and fall back to a damped hold.

Signs on the wire (Drake's manipulation README): the iiwa's joint_torque_measured and the
Panda's joint_torque_external are negated; `RobotWire` writes and `ControllerWire` reads
them so, and both hand out the "correct" sign of an in-process diagram.

Every received message is decoded and checked here (`check_status`, `check_command`) before
pydrake's receiver sees it: the receivers stop the process (a failed DRAKE_DEMAND) on a
wrong joint count. The checked bytes reach the receivers over a private in-process memq://
bus. The senders publish onto the bus, except the Panda's status sender: its messages leave
by the memq:// bus too, to get the four fields PandaStatusSender leaves at zero
(control_mode, robot_mode, control_command_success_rate, robot_utime), which
drake-franka-driver fills.
"""

import dataclasses as dc
import math

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_panda_command, lcmt_panda_status
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import (IiwaCommandReceiver, IiwaCommandSender, IiwaControlMode,
                                  IiwaStatusReceiver, IiwaStatusSender, PandaCommandReceiver,
                                  PandaCommandSender, PandaControlMode, PandaStatusReceiver,
                                  PandaStatusSender)
from pydrake.systems.framework import DiagramBuilder, TriggerType
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem

from ..model.arm import NUM_JOINTS
from ..scenario import schema as sc

PANDA_TORQUE_MODE = int(PandaControlMode.kTorque)  # 4
PANDA_ROBOT_MODE_IDLE, PANDA_ROBOT_MODE_MOVE = 1, 2  # libfranka's RobotMode kIdle, kMove


@dc.dataclass(frozen=True)
class Protocol:
    """One real driver's conventions."""

    name: str  # "panda" or "iiwa"
    driver: str  # the real driver and its mode
    status_type: type
    command_type: type
    status_channel: str  # the drivers' default channels
    command_channel: str
    expiry: float  # [s] a command older than this (by the status utime) gets the fallback
    start_guard: float  # [s] no command this soon after the driver's first status
    max_torque_rate: float  # [Nm/s] libfranka's limit on the commanded torque's rate


PANDA = Protocol("panda", "drake-franka-driver --control_mode=torque", lcmt_panda_status,
                 lcmt_panda_command, "PANDA_STATUS", "PANDA_COMMAND", expiry=0.1,
                 start_guard=0.0, max_torque_rate=1000.0)
IIWA = Protocol("iiwa", "drake-iiwa-driver --torque_only --time_step=0.001", lcmt_iiwa_status,
                lcmt_iiwa_command, "IIWA_STATUS", "IIWA_COMMAND", expiry=0.05,
                start_guard=0.25, max_torque_rate=math.inf)


def protocol_of(scenario: sc.Scenario) -> Protocol:
    """The Panda's protocol for robot.arm !Panda, the iiwa's for the LWR."""
    return PANDA if isinstance(scenario.robot.arm, sc.Panda) else IIWA


SKIP, STOP = "skip", "stop"  # what a receiver does with a message it cannot use


def _status_arrays(protocol: Protocol, msg) -> dict:
    if protocol is PANDA:
        return {"joint_position": msg.joint_position, "joint_velocity": msg.joint_velocity,
                "joint_torque": msg.joint_torque}
    return {"joint_position_measured": msg.joint_position_measured,
            "joint_velocity_estimated": msg.joint_velocity_estimated,
            "joint_torque_measured": msg.joint_torque_measured}


def check_status(protocol: Protocol, msg) -> tuple[str, str]:
    """("", "") for a status the controller can use; else (STOP or SKIP, what is wrong,
    naming the field). A wrong joint count or control mode is a misconfigured driver: stop;
    a non-finite value is one bad sample: skip it."""
    arrays = _status_arrays(protocol, msg)
    if msg.num_joints != NUM_JOINTS or any(len(a) != NUM_JOINTS for a in arrays.values()):
        return STOP, (f"num_joints {msg.num_joints}: the arm has {NUM_JOINTS} joints "
                      f"(a {protocol.name} status of another robot?)")
    if protocol is PANDA and msg.control_mode != PANDA_TORQUE_MODE:
        return STOP, (f"control_mode {msg.control_mode}: the controller sends torques "
                      f"(control_mode {PANDA_TORQUE_MODE}); run {protocol.driver}")
    for name, values in arrays.items():
        if not all(map(math.isfinite, values)):
            return SKIP, f"{name} not finite: {list(values)}"
    return "", ""


def check_command(protocol: Protocol, msg) -> str:
    """"" for a command the robot can apply, else what is wrong (naming the field)."""
    if protocol is PANDA:
        if msg.control_mode_expected != PANDA_TORQUE_MODE:
            return (f"control_mode_expected {msg.control_mode_expected}: the driver runs in "
                    f"torque mode ({PANDA_TORQUE_MODE})")
        if msg.num_joint_position or msg.num_joint_velocity:
            return "joint_position/joint_velocity given: torque mode takes torques only"
        torques, count, field = msg.joint_torque, msg.num_joint_torque, "num_joint_torque"
    else:
        if msg.num_joints not in (0, NUM_JOINTS):
            return f"num_joints {msg.num_joints}: 0 or {NUM_JOINTS}"
        torques, count, field = msg.joint_torque, msg.num_torques, "num_torques"
    if count != NUM_JOINTS or len(torques) != NUM_JOINTS:
        return f"{field} {count}: the arm has {NUM_JOINTS} joints"
    if not np.isfinite(torques).all():
        return f"joint_torque not finite: {list(torques)}"
    return ""


class FixedInput:
    """A vector input port fixed once, then written in place each tick (FixValue allocates
    anew, about 2.5 times the cost; writing through GetMutableData invalidates what depends
    on the port, as FixValue does)."""

    def __init__(self, port, context):
        self._value = port.FixValue(context, np.zeros(port.size()))

    def set(self, value) -> None:
        self._value.GetMutableData().get_mutable_value().SetFromVector(value)


def _time_of(utime: int) -> float:
    """The context time whose stamp (t * 1e6, truncated by the senders) is `utime`."""
    return (utime + 0.5) * 1e-6


class _Wire:
    """The systems of one end, with the memq:// gate between the bus and the receiver (and,
    when `rewrite` is given, between the sender and the bus: each message it sends is
    `rewrite(bytes)` on the bus)."""

    def __init__(self, bus: DrakeLcm, inbound: str, inbound_type, outbound: str,
                 outbound_type, receiver, sender, rewrite=None):
        self.bus, self._outbound, self._rewrite = bus, outbound, rewrite
        self._gate = DrakeLcm("memq://")
        builder = DiagramBuilder()
        subscriber = builder.AddSystem(LcmSubscriberSystem.Make(
            channel=inbound, lcm_type=inbound_type, lcm=self._gate, use_cpp_serializer=True))
        self.receiver = builder.AddSystem(receiver)
        builder.Connect(subscriber.get_output_port(), (
            receiver.get_message_input_port() if hasattr(receiver, "get_message_input_port")
            else receiver.get_input_port()))
        self.sender = builder.AddSystem(sender)
        publisher = builder.AddSystem(LcmPublisherSystem.Make(
            channel=outbound, lcm_type=outbound_type,
            lcm=bus if rewrite is None else self._gate, publish_period=0.0,
            use_cpp_serializer=True, publish_triggers={TriggerType.kForced}))
        builder.Connect(self.sender.get_output_port(), publisher.get_input_port())
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.sender_context = self.sender.GetMyMutableContextFromRoot(self.context)
        self.receiver_context = self.receiver.GetMyContextFromRoot(self.context)
        self._inbox = []
        self._inbound = inbound
        bus.Subscribe(inbound, self._inbox.append)
        if rewrite is not None:
            self._gate.Subscribe(outbound, self._forward)

    def _forward(self, data: bytes) -> None:
        self.bus.Publish(self._outbound, self._rewrite(data))

    def poll(self, timeout_ms: int) -> list[bytes]:
        """The messages that arrived within `timeout_ms` (0: those waiting), oldest first."""
        self.bus.HandleSubscriptions(timeout_ms)
        received, self._inbox[:] = list(self._inbox), []
        return received

    def _accept(self, data: bytes) -> None:
        """Hands checked bytes to the receiver."""
        self._gate.Publish(self._inbound, data)
        self._gate.HandleSubscriptions(0)
        self.diagram.ExecuteForcedEvents(self.context, publish=False)

    def _publish(self) -> None:
        self.diagram.ForcedPublish(self.context)
        if self._rewrite is not None:
            self._gate.HandleSubscriptions(0)  # (-> _forward, onto the bus)


@dc.dataclass
class Status:
    """A checked status, in the in-process sign convention."""

    utime: int
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray  # the measured joint torque (gravity included)


class ControllerWire(_Wire):
    """The controller's end: statuses in (`read`), commands out (`send`)."""

    def __init__(self, protocol: Protocol, bus: DrakeLcm, status_channel: str,
                 command_channel: str):
        self.protocol = protocol
        if protocol is PANDA:
            receiver, sender = (PandaStatusReceiver(NUM_JOINTS),
                                PandaCommandSender(NUM_JOINTS, PandaControlMode.kTorque))
        else:
            receiver, sender = (IiwaStatusReceiver(NUM_JOINTS),
                                IiwaCommandSender(NUM_JOINTS, IiwaControlMode.kTorqueOnly))
        super().__init__(bus, status_channel, protocol.status_type, command_channel,
                         protocol.command_type, receiver, sender)
        self._torque = FixedInput(sender.get_torque_input_port(), self.sender_context)
        self._time = (None if protocol is PANDA
                      else FixedInput(sender.get_time_input_port(), self.sender_context))
        self._receiver_outputs = (
            (receiver.get_position_measured_output_port(),
             receiver.get_velocity_measured_output_port(),
             receiver.get_torque_measured_output_port()) if protocol is PANDA else
            (receiver.get_position_measured_output_port(),
             receiver.get_velocity_estimated_output_port(),
             receiver.get_torque_measured_output_port()))

    def decode(self, data: bytes):
        """The status message of `data` (ValueError if it is not one)."""
        return self.protocol.status_type.decode(data)

    def read(self, data: bytes, msg) -> Status:
        """The values of a status (`data`, decoded as `msg`) that passed `check_status`,
        through pydrake's receiver."""
        self._accept(data)
        c = self.receiver_context
        q, v, tau = (port.Eval(c) for port in self._receiver_outputs)
        # (The iiwa's measured torque is negated on the wire.)
        return Status(msg.utime, q, v, tau if self.protocol is PANDA else -tau)

    def send(self, torque: np.ndarray, utime: int) -> None:
        """Publishes the command `torque` (gravity excluded) answering the status `utime`."""
        self._torque.set(torque)
        if self._time is None:
            self.context.SetTime(_time_of(utime))  # (PandaCommandSender stamps the time)
        else:
            self._time.set([_time_of(utime)])
        self._publish()


@dc.dataclass
class Command:
    utime: int  # of the status it answers
    torque: np.ndarray  # [Nm] gravity excluded (the driver adds it)


class RobotWire(_Wire):
    """The driver's end: commands in (`read`), statuses out (`send`)."""

    def __init__(self, protocol: Protocol, bus: DrakeLcm, status_channel: str,
                 command_channel: str):
        self.protocol = protocol
        if protocol is PANDA:
            receiver, sender = (PandaCommandReceiver(NUM_JOINTS, PandaControlMode.kTorque),
                                PandaStatusSender(NUM_JOINTS))
        else:
            receiver, sender = (IiwaCommandReceiver(NUM_JOINTS, IiwaControlMode.kTorqueOnly),
                                IiwaStatusSender(NUM_JOINTS))
        super().__init__(bus, command_channel, protocol.command_type, status_channel,
                         protocol.status_type, receiver, sender,
                         rewrite=self._fill_panda_status if protocol is PANDA else None)
        self._panda_fields = (0.0, PANDA_ROBOT_MODE_IDLE)
        # The sender's inputs in the order `send` gives them; the Panda's commanded
        # acceleration is always zero.
        if protocol is PANDA:
            names = ("position_commanded", "position_measured", "velocity_commanded",
                     "velocity_measured", "torque_commanded", "torque_measured",
                     "torque_external")
            sender.get_acceleration_commanded_input_port().FixValue(
                self.sender_context, np.zeros(NUM_JOINTS))
        else:
            names = ("position_commanded", "position_measured", "velocity_estimated",
                     "torque_commanded", "torque_measured", "torque_external", "time_measured")
        self._status_inputs = [FixedInput(getattr(sender, f"get_{name}_input_port")(),
                                          self.sender_context) for name in names]
        self.receiver.get_position_measured_input_port().FixValue(
            self.receiver.GetMyMutableContextFromRoot(self.context), np.zeros(NUM_JOINTS))

    def _fill_panda_status(self, data: bytes) -> bytes:
        """The fields PandaStatusSender leaves at zero."""
        msg = lcmt_panda_status.decode(data)
        msg.control_command_success_rate, msg.robot_mode = self._panda_fields
        msg.control_mode, msg.robot_utime = PANDA_TORQUE_MODE, msg.utime
        return msg.encode()

    def decode(self, data: bytes):
        return self.protocol.command_type.decode(data)

    def read(self, data: bytes, msg) -> Command:
        """The torque of a command (`data`, decoded as `msg`) that passed `check_command`,
        through pydrake's receiver."""
        self._accept(data)
        return Command(msg.utime, self.receiver.get_commanded_torque_output_port().Eval(
            self.receiver_context).copy())

    def send(self, utime: int, q, v, tau_measured, tau_commanded, tau_external,
             success_rate: float = 1.0, moving: bool = True) -> None:
        """Publishes a status (torques in the in-process sign convention)."""
        if self.protocol is PANDA:
            self.context.SetTime(_time_of(utime))  # (PandaStatusSender stamps the time)
            values = (q, q, v, v, tau_commanded, tau_measured,
                      -np.asarray(tau_external))  # negated on the wire
            self._panda_fields = (success_rate, PANDA_ROBOT_MODE_MOVE if moving
                                  else PANDA_ROBOT_MODE_IDLE)
        else:
            values = (q, q, v, tau_commanded,
                      -np.asarray(tau_measured),  # negated on the wire
                      tau_external, [_time_of(utime)])
        for fixed, value in zip(self._status_inputs, values):
            fixed.set(value)
        self._publish()
