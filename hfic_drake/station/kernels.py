"""Loads every compiled kernel (numba njit, cache=True) before a simulation.

A kernel is compiled at its first call, or loaded from numba's cache (the package's
`__pycache__`, or ~/.cache/numba for a read-only install): about 0.6 s for the first and
10-70 ms for each further one, which, paid mid-run, would stall the tick that first needs
it (the hybrid law's at contact, say). Each kernel is registered where it is defined
(`model.compiled.kernel`), and each module of kernels registers its warm-up; `load_kernels`
runs them all, on the types the systems give the kernels, while the diagram is built
(tests/test_kernels.py checks that a simulation then compiles nothing more).

Loaded kernels are a large graph of Python objects that the cyclic garbage collector would
walk at every full collection and at exit (~0.3 s: a Ctrl-C'd run took that much longer to
end); the first `load_kernels` of a process moves everything then alive out of its reach
(gc.freeze).
"""

import gc

import numpy as np

# The modules of kernels, imported so that their kernels and warm-ups are registered (the
# systems import them anyway).
from ..control import activation, laws  # noqa: F401
from ..model import motion, rigid_body_terms, surfaces, task_space  # noqa: F401
from ..model.arm import ArmDynamics
from ..model.compiled import KERNELS, WarmUpSample, warm_up_all
from ..model.surfaces import SurfaceGeometry
from ..systems import observer, safety  # noqa: F401


def load_kernels(dynamics: ArmDynamics, surface: SurfaceGeometry, nullspace_joint: int,
                 q: np.ndarray):
    """Calls every registered kernel once at the configuration q (moving) on `surface`
    (`nullspace_joint` 0-based)."""
    q = np.asarray(q, dtype=float)
    qdot = np.linspace(-0.5, 0.5, len(q))
    terms = dynamics.evaluate(q, qdot)
    ts = task_space.compute_task_space(terms, surface, nullspace_joint)
    warm_up_all(WarmUpSample(dynamics=dynamics, surface=surface,
                             nullspace_joint=nullspace_joint, q=q, qdot=qdot, terms=terms,
                             ts=ts))
    if gc.get_freeze_count() == 0:
        gc.freeze()


def kernels_cached() -> bool:
    """Whether numba's cache holds every kernel for the sources as they are: false after
    an install or an update, when the first `load_kernels` compiles them all (about a
    minute on a free core, once; later processes load them in about a second). Read from
    numba's cache index, whose stamp is the source file's; where that cannot be read it
    answers true (nothing is announced)."""
    try:
        return all(bool(d._cache._cache_file._load_index()) for d in KERNELS.values())
    except (AttributeError, OSError):  # (numba's private layout changed)
        return True
