"""The registry of the compiled kernels (numba njit, cache=True) and of their warm-ups.

A kernel is declared where it is defined, with `@kernel` (njit(cache=True), registered by its
qualified name); each module that defines kernels registers, with `@warm_up`, one function
that calls them (directly or through their Python wrappers) on the types a tick gives them,
from a `WarmUpSample` of the arm at a moving configuration. `station.kernels.load_kernels`
runs every registered warm-up before a simulation, and tests/test_kernels.py checks that
every registered kernel is then loaded, that no kernel of the package escapes the registry
and that a run compiles nothing more. A new kernel is one decorator; a new module of kernels
adds its warm-up next to them.
"""

import dataclasses as dc

import numpy as np
from numba import njit

KERNELS: dict = {}  # "module.name" -> the compiled dispatcher
WARM_UPS: list = []  # functions of a WarmUpSample, in registration (import) order


def kernel(function):
    """`function` compiled with njit(cache=True) (no fastmath: the bit-for-bit reference),
    and registered."""
    compiled = njit(cache=True)(function)
    KERNELS[f"{function.__module__}.{function.__qualname__}"] = compiled
    return compiled


def warm_up(function):
    """Registers `function(sample: WarmUpSample)`, which calls its module's kernels once."""
    WARM_UPS.append(function)
    return function


@dc.dataclass
class WarmUpSample:
    """What the warm-ups call the kernels with: the controllers' model of the arm at q moving
    at qdot, on the surface the controllers believe in."""

    dynamics: object  # arm.ArmDynamics
    surface: object  # surfaces.SurfaceGeometry
    nullspace_joint: int  # 0-based
    q: object  # (n,) np.ndarray
    qdot: object  # (n,)
    terms: object  # arm.RobotTerms at (q, qdot)
    ts: object  # task_space.TaskSpace at (q, qdot) on `surface`


@kernel
def all_finite(x) -> bool:
    """Whether every entry of x is finite: the systems' per-tick check of what they read or
    computed, in one call (numpy's isfinite().all() is two, and a temporary)."""
    return bool(np.isfinite(x).all())


def read_only(x: np.ndarray) -> np.ndarray:
    """A read-only copy of x: what a kernel gets from a connected input port or a discrete
    state's get_value(), a type of its own to numba (the warm-ups call with both)."""
    x = np.array(x)
    x.flags.writeable = False
    return x


@warm_up
def _load_kernels(sample) -> None:
    all_finite(sample.q)  # (a computed torque, an estimate)
    all_finite(read_only(sample.q))  # (the estimated state)


def warm_up_all(sample: WarmUpSample) -> None:
    """Runs every registered warm-up."""
    for function in WARM_UPS:
        function(sample)
