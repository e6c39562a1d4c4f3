"""What the Python systems framework alone costs on this plant: the floor under the goals of
issue 11 (full diagram within 1.5x / 2x of the C++ anchor, a 150 us controller tick).

    python benchmarks/bench_floor.py [--duration S]

1. For Sim. 1 and Exp. 3 (hybrid): the full diagram; the number of its Python LeafSystems
   and of the Python callbacks Drake makes into them per controller tick on the path
   (counted with sys.setprofile); then the C++ anchor of bench_sim.py (same plant,
   InverseDynamicsController at 1 kHz), the anchor plus as many trivial Python LeafSystems
   (each one periodic update that reads a 14-vector and stores it), the anchor plus as many
   trivial callbacks per tick as the full diagram makes, the anchor plus one Python
   system that reads the contact results and body poses every tick (what logging the
   contact wrench needs), and for flexible joints (Exp. 3) the anchor plus the torque loop
   (torque_loop.py, C++ primitives at the plant's rate) stepping alongside on the anchor's
   torque. CPU time (time.process_time) per simulated second, all in one run.
2. The tick's floor at the first state of the Exp. 3 path (the last one of a shorter run):
   the Drake calls the shared model needed with Drake alone (five mass matrices and
   Jacobians for M, Mdot, J, Jdot by finite differences; bias, gravity, pose: the reference
   of issue 17's ratios), the Pinocchio calls that give the same terms now
   (`rigid_body_terms.RigidBodyTerms.evaluate_into`, Jdot and Mdot = C + C^T exact), the numpy
   linear-algebra calls of the task space and the hybrid law (inv, SVD, two eigh), and one
   trivial Python discrete update (its input set anew each time, so the update is not a
   cache hit; the FixValue alone subtracted); medians of perf_counter.
"""

import argparse
import sys
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, LeafSystem

from bench_sim import SCENARIOS, anchor_diagram, cpu_per_second
from hfic_drake.model.arm import NUM_JOINTS, RobotTerms
from hfic_drake.runs.compare import variant_scenario
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.scenario.schema import FlexibleJoint, torque_loop_of
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario
from hfic_drake.systems.torque_loop import JointDrive, make_torque_loop

COUNT_WINDOW = 0.2  # [s] of the path over which the callbacks are counted


class TrivialTick(LeafSystem):
    """One Python callback per tick: reads `u` (14) and stores it (output `y`)."""

    def __init__(self, period: float):
        super().__init__()
        self._u = self.DeclareVectorInputPort("u", 2 * NUM_JOINTS)
        self._x = self.DeclareDiscreteState(2 * NUM_JOINTS)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("y", self._x)

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._x, self._u.Eval(context))


class ContactRead(LeafSystem):
    """Reads the plant's contact results and body poses every tick (and nothing else)."""

    def __init__(self, period: float):
        super().__init__()
        self._contact = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._x = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _update(self, context, discrete_state):
        results = self._contact.Eval(context)
        self._poses.Eval(context)
        discrete_state.set_value(self._x, [results.num_hydroelastic_contacts()])


def python_leaf_systems(diagram) -> list:
    """Every hfic_drake LeafSystem of the diagram, those of its sub-diagrams (the halves) too."""
    systems = []
    for s in diagram.GetSystems():
        if isinstance(s, Diagram):
            systems += python_leaf_systems(s)
        elif type(s).__module__.startswith("hfic_drake"):
            systems.append(s)
    return systems


def callbacks_per_tick(scenario, period: float) -> float:
    """Python functions that Drake's C++ calls (directly, or nested inside another callback's
    Eval) per controller tick, over COUNT_WINDOW seconds from the path start."""
    station = build_diagram(scenario)
    simulator = Simulator(station.diagram)
    simulator.Initialize()
    start = station.trajectory.path_start_time
    simulator.AdvanceTo(start)
    stack, count = [], [0]

    def profile(frame, event, arg):
        if event == "c_call":
            stack.append("c")
        elif event == "call":
            if stack and stack[-1] == "c":
                count[0] += 1
            stack.append("py")
        elif event in ("return", "c_return", "c_exception") and stack:
            stack.pop()

    sys.setprofile(profile)
    simulator.AdvanceTo(start + COUNT_WINDOW)
    sys.setprofile(None)
    return count[0] / (COUNT_WINDOW / period)


def median_us(f, n: int = 2000, before=None) -> float:
    """The median wall time of f() [us] over n calls after one warm-up; `before(i)`, if
    given, runs untimed before the i-th call (e.g. to fix a new input)."""
    f()
    times = []
    for i in range(n):
        if before is not None:
            before(i)
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return 1e6 * float(np.median(times))


def tick_floor(station, state):
    dynamics = station.dynamics
    plant, context = dynamics.plant, dynamics.create_context()
    q, qdot = state[:NUM_JOINTS], state[NUM_JOINTS:]

    def model_calls():
        for s in (1e-4, -1e-4, 2e-4, -2e-4, 0.0):
            plant.SetPositions(context, q + s * qdot)
            plant.CalcMassMatrix(context)
            dynamics.tcp_jacobian(context)
        plant.SetVelocities(context, qdot)
        plant.CalcBiasTerm(context)
        plant.CalcGravityGeneralizedForces(context)
        dynamics.tcp_pose(context)

    M = plant.CalcMassMatrix(context)
    J_bar = np.vstack([dynamics.tcp_jacobian(context), np.eye(NUM_JOINTS)[:1]])
    Lambda = M[:5, :5]

    def linalg_calls():
        np.linalg.inv(M)
        np.linalg.svd(J_bar)
        np.linalg.eigh(Lambda)  # damped_spd_inverse (6x6 there)
        np.linalg.eigh(Lambda)  # modal_damping

    trivial = TrivialTick(1e-3)
    trivial_context = trivial.CreateDefaultContext()
    port = trivial.get_input_port()

    def update():
        port.FixValue(trivial_context, state)
        trivial.EvalUniquePeriodicDiscreteUpdate(trivial_context)

    fix_only = median_us(lambda: port.FixValue(trivial_context, state))
    terms = RobotTerms.empty()
    pinocchio = median_us(lambda: dynamics.pinocchio_terms.evaluate_into(terms, q, qdot))
    return (median_us(model_calls), pinocchio, median_us(linalg_calls),
            median_us(update) - fix_only)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds per run (default: the scenario's)")
    args = parser.parse_args()
    for name in SCENARIOS:
        scenario = variant_scenario(load_scenario(diagrams_dir() / f"{name}.yaml"), "hybrid")
        duration = scenario.duration if args.duration is None else args.duration
        period = 1.0 / scenario.controller_rate
        station = build_diagram(scenario)
        simulator = Simulator(station.diagram)
        full = cpu_per_second(simulator, duration)
        log = station.loggers["state"].FindLog(simulator.get_context())
        t, q = log.sample_times(), log.data()[:NUM_JOINTS].T
        systems = len(python_leaf_systems(station.diagram))
        callbacks = callbacks_per_tick(scenario, period)

        def trivial(count):
            def extra(builder, scene):
                state = scene.plant.get_state_output_port(scene.arm.arm)
                for i in range(count):
                    system = builder.AddNamedSystem(f"trivial_{i}", TrivialTick(period))
                    builder.Connect(state, system.get_input_port())
            return extra

        def contact(builder, scene):
            system = builder.AddNamedSystem("contact_read", ContactRead(period))
            builder.Connect(scene.plant.get_contact_results_output_port(),
                            system.GetInputPort("contact_results"))
            builder.Connect(scene.plant.get_body_poses_output_port(),
                            system.GetInputPort("body_poses"))

        def run(extra=None):
            return cpu_per_second(Simulator(anchor_diagram(scenario, t, q, extra)), duration)

        def torque_loop(builder, scene):
            drive = JointDrive(torque_loop_of(scenario).drive, scenario.robot.motor_inertia_scale)
            loop = builder.AddNamedSystem("torque_loop", make_torque_loop(
                drive, 1.0 / scenario.torque_loop_rate, q[0]))
            builder.Connect(builder.GetSubsystemByName("torque_hold").get_output_port(),
                            loop.GetInputPort("commanded_torque"))
            builder.Connect(scene.plant.get_state_output_port(scene.arm.arm),
                            loop.GetInputPort("link_state"))

        anchor = run()
        with_systems = run(trivial(systems))
        with_callbacks = run(trivial(int(round(callbacks))))
        with_contact = run(contact)
        flexible = isinstance(torque_loop_of(scenario), FlexibleJoint)
        with_loop = run(torque_loop) if flexible else None
        print(f"{name} (hybrid), {duration:.2f} s simulated, CPU s per simulated s: full "
              f"diagram {full:6.3f} ({full / anchor:5.2f}x the anchor), {systems} Python "
              f"LeafSystems making {callbacks:5.1f} Python callbacks per tick; "
              f"InverseDynamicsController anchor {anchor:6.3f}")
        print(f"  floor: anchor + {systems} trivial Python systems {with_systems:6.3f} "
              f"({with_systems / anchor:5.2f}x); anchor + {int(round(callbacks))} trivial "
              f"callbacks per tick {with_callbacks:6.3f} ({with_callbacks / anchor:5.2f}x); "
              f"anchor + contact results read per tick {with_contact:6.3f} "
              f"({with_contact / anchor:5.2f}x)" + ("" if with_loop is None else
              f"; anchor + the torque loop {with_loop:6.3f} ({with_loop / anchor:5.2f}x)"))
        if name == "exp3_cylinder_fast":
            on_path = np.flatnonzero(t >= station.trajectory.path_start_time)
            state = log.data()[:, on_path[0] if len(on_path) else -1]
            model, pinocchio, linalg, update = tick_floor(station, state)
            print(f"  tick floor: Drake calls of the shared model {model:6.1f} us; Pinocchio "
                  f"calls of the same terms {pinocchio:6.1f} us; numpy "
                  f"linear algebra of the task space and the law (inv, SVD, 2 eigh) "
                  f"{linalg:6.1f} us; one trivial Python discrete update {update:6.1f} us")


if __name__ == "__main__":
    main()
