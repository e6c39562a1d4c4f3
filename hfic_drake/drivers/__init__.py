"""The LCM driver boundary per arm and the two processes on it: `hfic robot` (the simulated
robot as a driver) and `hfic control` (the controller half, one tick per status).

    bus.py      the LCM URL (Drake's default, ttl=0), its checks, the multicast route
    wire.py     each arm's protocol: drake-franka-driver's (lcmt_panda_*, torque mode) and
                drake-iiwa-driver's torque-only one (lcmt_iiwa_*), through pydrake's senders
                and receivers; the checks of a received message
    robot.py    the robot half paced to wall clock (or lockstep), status at the controller
                rate, the latest command applied, the drivers' expiry fallback
    control.py  the controller half driven by statuses: a tick per status, a command each
    realtime.py a process's CPU and, for the controller, SCHED_FIFO with locked memory
    commands.py the two command-line commands (their options and exit codes)

Exit codes (both commands): 0 done; 1 a numerical fault (a non-finite command, never sent);
2 a user error (flags, scenario, no multicast route, ttl > 0 without --allow-network);
3 a safety stop of the robot (the safety monitor, or the Panda's torque-rate reflex);
4 the other process is gone (the controller got no status, or the lockstep robot no
command, for --timeout); 5 a protocol fault (a status or command the process cannot use:
wrong joint count, wrong control mode, the iiwa's start guard broken, or --max-bad bad
messages in a row); 130 interrupted (SIGINT, SIGTERM), the logs kept.
"""
