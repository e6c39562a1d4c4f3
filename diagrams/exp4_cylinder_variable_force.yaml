# Seed Experiment 4 (Fig. 9-10): a complex path on the cylinder in (beta, x) while the
# desired force moves between 5 and 10 N. Realistic robot: flexible joints, the momentum
# observer as the only force source, measurement delay; Table I experiment gains.
surface: !Cylinder {}
approach: {duration: 1.5, depth: 0.005, hold: 0.6}
path: !Lissajous
  amplitude_uv: [0.12, 0.5]          # (x [m], beta [rad])
  frequency_ratio: [3.0, 2.0]
  peak_speed: 0.3                    # [m/s]
  revolutions: 0.5
  ramp_time: 0.5                     # [s]
desired_force: !ForceSteps
  values: [7.5, 10.0, 5.0, 10.0, 5.0]   # [N]
  times: [0.5, 1.5, 2.5, 3.5]           # [s] after the path starts
  ramp_time: 0.4                        # [s]
duration: 6.7
variants:
  hybrid: "controller: !HybridForceImpedance {}"
  conventional: "controller: !Conventional {}"
  # The same, with its spring-free normal direction damped like a translational one.
  conventional_damped: "controller: !Conventional {normal_damping_stiffness: 1500.0}"
  # Eq. (6): the damped form with a force PI, gains chosen by diagrams/sweeps/exp4_conventional_pi_tuning.yaml.
  conventional_pi: "controller: !Conventional {kp: 1.0, ki: 30.0, normal_damping_stiffness: 1500.0}"
  # Eq. (20), gains chosen by diagrams/sweeps/exp4_hybrid_pi_tuning.yaml.
  hybrid_pi: "controller: !HybridForceImpedance {force_pi: {kp: 1.0, ki: 0.0}}"
