# Seed Experiment 3 (Fig. 6-8): a fast figure-eight over the curved surface of the
# cylinder (radius 0.10 m): along the axis x and around it (angle beta), so the rotational
# velocity changes with the curvature met by the motion. `hfic speed-limit` scales the speed
# toward the actuator limits. Realistic robot: flexible joints, momentum observer,
# measurement delay; Table I experiment gains.
surface: !Cylinder {}
approach: {duration: 1.5, depth: 0.005, hold: 0.6}
path: !Lissajous
  amplitude_uv: [0.06, 0.4]          # (x [m], beta [rad]): +-6 cm along, +-23 deg around
  frequency_ratio: [1.0, 2.0]
  peak_speed: 0.2                    # [m/s] times speed_scale
  revolutions: 1.0
  ramp_time: 0.5                     # [s]
desired_force: !ConstantForce {value: 10.0}
duration: 6.1
variants:
  hybrid: "controller: !HybridForceImpedance {}"
  # Eq. (20), gains chosen by diagrams/sweeps/exp3_hybrid_pi_tuning.yaml.
  hybrid_pi: "controller: !HybridForceImpedance {force_pi: {kp: 1.0, ki: 0.0}}"
  conventional: "controller: !Conventional {}"
  # The same, with its spring-free normal direction damped like a translational one.
  conventional_damped: "controller: !Conventional {normal_damping_stiffness: 1500.0}"
  # Eq. (6): the damped form with a force PI, gains chosen by diagrams/sweeps/exp3_conventional_pi_tuning.yaml.
  conventional_pi: "controller: !Conventional {kp: 1.0, ki: 30.0, normal_damping_stiffness: 1500.0}"
