# Seed Simulation 1 (Fig. 3): a constant desired force on the table while the TCP runs a
# fast circle in the free x/y directions, in the ideal setting of a simulation: ideal joint
# torques, the true contact wrench, no measurement delay, Table I simulation gains. Compared:
# the hybrid law, the conventional controller, and the hybrid law with qdot = 0 in the last
# term of (19) (the seed's ablation). `hfic compare diagrams/sim1_circle_flat.yaml`
impedance:
  translational_stiffness: 5000.0    # [N/m] Table I, simulation
  rotational_stiffness: 500.0        # [Nm/rad] Table I, simulation
  damping_ratio: 0.7
surface: !Plane {}
torque_loop: !IdealTorque {}
# Ideal torques: the plant steps at the controller rate, with the forces of a 3 kHz plant
# (benchmarks/mesh_convergence.py: 0.12 % RMS deviation of the normal force).
torque_loop_rate: 1000.0
sensing:
  force_source: !GroundTruth {}
  measurement_delay: false
approach: {duration: 1.5, depth: 0.005, hold: 0.6}
path: !Circle
  radius: 0.08                       # [m]
  peak_speed: 0.55                   # [m/s]
  revolutions: 2.0
  ramp_time: 0.4                     # [s]
desired_force: !ConstantForce {value: 10.0}
duration: 4.7
variants:
  hybrid: "controller: !HybridForceImpedance {}"
  conventional: "controller: !Conventional {}"
  # The same, with its spring-free normal direction damped like a translational one.
  conventional_damped: "controller: !Conventional {normal_damping_stiffness: 1500.0}"
  # Eq. (6): the damped form with a force PI, gains chosen by diagrams/sweeps/sim1_conventional_pi_tuning.yaml (grid widened by the edge rule; ki at the validator's limit).
  conventional_pi: "controller: !Conventional {kp: 3.0, ki: 1000.0, normal_damping_stiffness: 1500.0}"
  # Eq. (20), gains chosen by diagrams/sweeps/sim1_hybrid_pi_tuning.yaml (grid widened by the edge rule; both gains at the validator's limits).
  hybrid_pi: "controller: !HybridForceImpedance {force_pi: {kp: 10.0, ki: 1000.0}}"
  hybrid_no_velocity_term: "controller: !HybridForceImpedance {velocity_coupling: false}"
  # Decoupling: the hybrid force error should not change with the free directions' impedance
  # (K_x doubled) or with the speed of the motion (half the speed: one revolution instead
  # of two, so that the path takes as long as the others').
  hybrid_double_stiffness: |
    controller: !HybridForceImpedance {}
    impedance: {translational_stiffness: 10000.0, rotational_stiffness: 1000.0}
  hybrid_half_speed: |
    controller: !HybridForceImpedance {}
    speed_scale: 0.5
    path: !Circle {radius: 0.08, peak_speed: 0.55, revolutions: 1.0, ramp_time: 0.4}
