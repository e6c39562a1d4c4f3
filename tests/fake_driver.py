"""A faulty robot driver for tests/test_drivers.py: publishes hand-made statuses, 1 ms of
utime apart, on the iiwa's or the Panda's channels (never through pydrake's senders: it
makes what they cannot), records the commands it gets, and writes them as JSON. It waits
for the answer to each status the controller should answer (so that on a loaded machine no
status is superseded) and 50 ms after any other.

    python tests/fake_driver.py ARM FAULT OUT_JSON Q0_DEG... (ARM: iiwa | panda)

FAULT: joints (the statuses have 6 joints), mode (Panda: control_mode 1, position), bad
(statuses 400-409 carry a NaN velocity, 450-459 repeat older utimes, and every 50th message,
from the 25th, is not a status), none.
"""

import json
import math
import sys
import time

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_panda_command, lcmt_panda_status
from pydrake.lcm import DrakeLcm

STATUSES = 600  # of utime 0 to 0.6 s
GUARD = 250  # the statuses of the iiwa's start guard (unanswered)
NAN, BACKWARDS = range(400, 410), range(450, 460)  # the statuses made bad ("bad")


def status(arm: str, utime: int, q, fault: str, i: int):
    n = 6 if fault == "joints" else 7
    q = list(q[:n])
    v = [math.nan if fault == "bad" and i in NAN else 0.0] + [0.0] * (n - 1)
    if arm == "iiwa":
        m = lcmt_iiwa_status()
        m.utime, m.num_joints = utime, n
        m.joint_position_measured, m.joint_velocity_estimated = q, v
        m.joint_position_commanded = m.joint_position_ipo = q
        m.joint_torque_measured = m.joint_torque_commanded = m.joint_torque_external = [0.0] * n
        return m
    m = lcmt_panda_status()
    m.utime, m.num_joints = utime, n
    m.joint_position = m.joint_position_desired = q
    m.joint_velocity = v
    m.joint_velocity_desired = m.joint_acceleration_desired = [0.0] * n
    m.joint_torque = m.joint_torque_desired = m.joint_torque_external = [0.0] * n
    m.control_mode = 1 if fault == "mode" else 4
    m.robot_mode, m.control_command_success_rate, m.robot_utime = 2, 1.0, utime
    return m


def main():
    arm, fault, out = sys.argv[1:4]
    q0 = np.deg2rad([float(x) for x in sys.argv[4:11]])
    lcm = DrakeLcm()
    prefix, command_type = (("IIWA", lcmt_iiwa_command) if arm == "iiwa"
                            else ("PANDA", lcmt_panda_command))
    commands = []
    lcm.Subscribe(f"{prefix}_COMMAND",
                  lambda data: commands.append(command_type.decode(data)))
    guard = GUARD if arm == "iiwa" else 0
    fatal = fault in ("joints", "mode")  # (the controller stops at the first: none answered)
    for i in range(50 if fatal else STATUSES):
        utime = 1000 * i
        garbage = fault == "bad" and i % 50 == 25
        if fault == "bad" and i in BACKWARDS:
            utime = 1000 * (i - 50)
        if garbage:
            lcm.Publish(f"{prefix}_STATUS", b"not a status")
        else:
            lcm.Publish(f"{prefix}_STATUS", status(arm, utime, q0, fault, i).encode())
        answered = (not fatal and i >= guard and not garbage
                    and not (fault == "bad" and (i in NAN or i in BACKWARDS)))
        until = time.perf_counter() + (10.0 if answered else 0.05)
        while time.perf_counter() < until and not (
                answered and commands and commands[-1].utime == utime):
            lcm.HandleSubscriptions(1)
    torques = [list(c.joint_torque) for c in commands]
    with open(out, "w") as f:
        json.dump({"commands": len(commands),
                   "finite": bool(np.isfinite(np.array(torques)).all()) if torques else True,
                   "utimes": [c.utime for c in commands]}, f)


if __name__ == "__main__":
    main()
