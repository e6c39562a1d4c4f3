"""A driver process's real-time settings: the CPU it runs on and, for the controller, the
scheduler.

libfranka runs its control loop at SCHED_FIFO priority with its memory locked, and by default
refuses to start without them; `hfic control --rt-priority N` does the same (SCHED_FIFO at N,
mlockall(MCL_CURRENT | MCL_FUTURE)), so that neither another process nor a page fault delays
a tick. It is set once the controller is built and warmed up, just before it answers its
first status. `--cpu N` pins either process to one CPU (on two cores: the simulated robot on
one, the controller on the other). Both are checked before anything runs.
"""

import ctypes
import os
import resource

from ..scenario.schema import UserError

_MCL_CURRENT, _MCL_FUTURE = 1, 2
_PRIORITIES = (1, 99)  # SCHED_FIFO's range on Linux
_LIMITS_FIX = ("run as root, or give the user real-time limits as libfranka needs them "
               "(/etc/security/limits.conf: 'USER - rtprio 99' and 'USER - memlock unlimited')")


def check(cpu: int | None, priority: int | None) -> None:
    """A one-line UserError for a CPU this process may not run on, a priority out of range,
    or a priority the user may not take."""
    if cpu is not None:
        allowed = sorted(os.sched_getaffinity(0))
        if cpu not in allowed:
            raise UserError(f"--cpu {cpu}: this process may run on CPUs {allowed}")
    if priority is None:
        return
    low, high = _PRIORITIES
    if not low <= priority <= high:
        raise UserError(f"--rt-priority {priority}: SCHED_FIFO's priorities are {low} to "
                        f"{high}")
    soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
    if os.geteuid() != 0 and soft != resource.RLIM_INFINITY and soft < priority:
        raise UserError(f"--rt-priority {priority}: the user's real-time priority limit is "
                        f"{soft}; {_LIMITS_FIX}")


def pin(cpu: int | None) -> None:
    """Runs this process on `cpu` only (None: where it may)."""
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})


def make_realtime(priority: int | None) -> None:
    """SCHED_FIFO at `priority` with the memory locked (None: leaves both); a one-line
    UserError if the system refuses either (then neither is left set)."""
    if priority is None:
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError as e:
        raise UserError(f"--rt-priority {priority}: SCHED_FIFO refused ({e.strerror}); "
                        f"{_LIMITS_FIX}") from None
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
        error = os.strerror(ctypes.get_errno())
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        raise UserError(f"--rt-priority {priority}: locking the memory refused ({error}); "
                        f"{_LIMITS_FIX}")
