"""The controllers' model of the arm, evaluated once per tick for every system that needs it.

The LeafSystem is `RobotModel` (its ports in its docstring). The controller, the approach
controller and the momentum observer read its ports instead of evaluating the model
themselves: the systems framework caches an output port per context, so every reader of one
tick gets the same evaluation (both ports depend only on `estimated_state`).
"""

import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from ..model.arm import ArmDynamics, NUM_JOINTS, RobotTerms
from ..model.compiled import all_finite
from ..model.surfaces import SurfaceGeometry
from ..model.task_space import TaskSpace, compute_task_space_into
from .callbacks import weak


def abstract_model_value(cls) -> AbstractValue:
    """The model value of a port carrying a `RobotTerms` or `TaskSpace` (fields unset)."""
    return AbstractValue.Make(cls(*[None] * len(dc.fields(cls))))


class SingularityError(RuntimeError):
    """J_bar became too ill-conditioned and the scenario asked to stop."""


class RobotModel(LeafSystem):
    """The model terms and the task space at the estimated state, once per tick.

    .. pydrake_system::

        name: RobotModel
        input_ports:
        - estimated_state
        output_ports:
        - robot_terms
        - task_space

    - `estimated_state` (14): [q; qdot] of the arm, as the controllers see it.
    - `robot_terms` (abstract `arm.RobotTerms`): M, Mdot, C, C qdot, g, the TCP pose, J and
      Jdot at `estimated_state` (`ArmDynamics.evaluate`).
    - `task_space` (abstract `task_space.TaskSpace`): J_bar, its inverse and the terms of eq.
      (11), (14) on the constraint surface, from `robot_terms`.

    Each context holds its own value of each port, allocated once and refilled in place at
    every evaluation (no arrays allocated or boxed per tick; a cloned context deep-copies
    them): a reader copies what it keeps past the next change of `estimated_state`.
    """

    def __init__(self, dynamics: ArmDynamics, surface: SurfaceGeometry, nullspace_joint: int,
                 max_condition: float = 1e4, stop_on_singularity: bool = False):
        """`nullspace_joint`: 0-based index of the joint q_v of the null-space velocity;
        `max_condition`: cond(J_bar) above which J_bar^-1 is damped, or, with
        `stop_on_singularity`, the run stops with a `SingularityError`."""
        super().__init__()
        self._dynamics = dynamics
        self._surface = surface
        self._nullspace_joint = nullspace_joint
        self._max_condition = max_condition
        self._stop_on_singularity = stop_on_singularity
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * NUM_JOINTS)
        state = {self.input_port_ticket(self._state_port.get_index())}
        self._terms_port = self.DeclareAbstractOutputPort(
            "robot_terms", lambda: AbstractValue.Make(RobotTerms.empty()),
            weak(self._calc_terms), prerequisites_of_calc=state)
        self.DeclareAbstractOutputPort(
            "task_space", lambda: AbstractValue.Make(TaskSpace.empty()),
            weak(self._calc_task_space), prerequisites_of_calc=state)

    @property
    def dynamics(self) -> ArmDynamics:
        return self._dynamics

    def _calc_terms(self, context, output):
        x = self._state_port.Eval(context)
        if not all_finite(x):
            raise FloatingPointError(f"{self.get_name()}: estimated_state is not finite: {x}")
        n = NUM_JOINTS
        self._dynamics.evaluate_into(output.get_mutable_value(), x[:n], x[n:])

    def _calc_task_space(self, context, output):
        terms = self._terms_port.Eval(context)
        ts = output.get_mutable_value()
        compute_task_space_into(ts, terms, self._surface, self._nullspace_joint,
                                self._max_condition)
        if ts.condition > self._max_condition and self._stop_on_singularity:
            raise SingularityError(
                f"{self.get_name()}: cond(J_bar) = {ts.condition:.3g} exceeds "
                f"max_jbar_condition = {self._max_condition:.3g} at t = {context.get_time():.4f}"
                f" s, q = {np.round(terms.q, 4)}")
