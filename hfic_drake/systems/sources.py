"""The source systems of the desired motion and force: a `DesiredTrajectory` and a
`ForceProfile` (paths.py) sampled at the context's time."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..control.callbacks import weak
from ..model.motion import DesiredMotion
from ..model.paths import DesiredTrajectory, ForceProfile


class DesiredMotionSource(LeafSystem):
    """The desired TCP motion of a DesiredTrajectory at the current time.

    .. pydrake_system::

        name: DesiredMotionSource
        output_ports:
        - desired_motion

    - `desired_motion` (24): `DesiredMotion.to_vector()` (pose, twist and acceleration).
    """

    def __init__(self, trajectory: DesiredTrajectory):
        super().__init__()
        self._trajectory = trajectory
        self.DeclareVectorOutputPort("desired_motion", BasicVector(DesiredMotion.SIZE),
                                     weak(self._calc), prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        output.SetFromVector(self._trajectory.motion(context.get_time()).to_vector())


class DesiredForceSource(LeafSystem):
    """The desired contact force of a ForceProfile at the current time.

    .. pydrake_system::

        name: DesiredForceSource
        output_ports:
        - desired_force

    - `desired_force` (1): F^des(t) [N].
    """

    def __init__(self, profile: ForceProfile):
        super().__init__()
        self._profile = profile
        self.DeclareVectorOutputPort("desired_force", BasicVector(1), weak(self._calc),
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        output.SetAtIndex(0, self._profile.value(context.get_time()))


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
