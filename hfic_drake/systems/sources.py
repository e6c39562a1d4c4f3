"""The source systems of the desired motion and force: a `DesiredTrajectory` and a
`ForceProfile` (paths.py) sampled at the context's time.

Both are functions of time only, so a real-time loop can compute a tick's value before the
tick, while it waits for the status that starts it (`prepare`): the tick then reads the same
values instead of computing them on its deadline (`hfic control`, drivers/control.py)."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..control.callbacks import weak
from ..model.motion import DesiredMotion
from ..model.paths import DesiredTrajectory, ForceProfile


class _TimeSource(LeafSystem):
    """A vector output that is a function of time only, `_compute(t)`, which `prepare(t)`
    may compute ahead for one time (an evaluation at exactly that time takes it; any other
    time is computed then)."""

    def __init__(self, name: str, size: int):
        super().__init__()
        self._ahead = None  # (t, value) from prepare
        self.DeclareVectorOutputPort(name, BasicVector(size), weak(self._calc),
                                     prerequisites_of_calc={self.time_ticket()})

    def _compute(self, t: float) -> np.ndarray:
        raise NotImplementedError

    def prepare(self, t: float) -> None:
        """Computes the output at time `t` now, for the evaluation at `t`."""
        self._ahead = (t, self._compute(t))

    def _calc(self, context, output):
        t = context.get_time()
        ahead = self._ahead
        output.SetFromVector(ahead[1] if ahead is not None and ahead[0] == t
                             else self._compute(t))


class DesiredMotionSource(_TimeSource):
    """The desired TCP motion of a DesiredTrajectory at the current time.

    .. pydrake_system::

        name: DesiredMotionSource
        output_ports:
        - desired_motion

    - `desired_motion` (24): `DesiredMotion.to_vector()` (pose, twist and acceleration).
    """

    def __init__(self, trajectory: DesiredTrajectory):
        super().__init__("desired_motion", DesiredMotion.SIZE)
        self._trajectory = trajectory

    def _compute(self, t: float) -> np.ndarray:
        return self._trajectory.motion(t).to_vector()


class DesiredForceSource(_TimeSource):
    """The desired contact force of a ForceProfile at the current time.

    .. pydrake_system::

        name: DesiredForceSource
        output_ports:
        - desired_force

    - `desired_force` (1): F^des(t) [N].
    """

    def __init__(self, profile: ForceProfile):
        super().__init__("desired_force", 1)
        self._profile = profile

    def _compute(self, t: float) -> np.ndarray:
        return np.array([self._profile.value(t)])


def desired_logs(trajectory: DesiredTrajectory, profile: ForceProfile,
                 times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The outputs of DesiredMotionSource and DesiredForceSource at each of `times` (the same
    functions of the same doubles, so equal to a log of the sources at those times): the
    robot process fills its log with them after the run instead of evaluating the sources
    every tick. Rows: (len(times), DesiredMotion.SIZE) and (len(times), 1)."""
    times = [float(t) for t in times]
    motion = np.array([trajectory.motion(t).to_vector() for t in times]).reshape(
        len(times), DesiredMotion.SIZE)
    force = np.array([profile.value(t) for t in times]).reshape(len(times), 1)
    return motion, force
