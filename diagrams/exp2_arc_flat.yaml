# Seed Experiment 2 (Fig. 5): back-and-forth sweeps along an arc on the table at up to
# 0.5 m/s, each controller with and without force-feedback gains (PI of eq. (6) for the
# conventional controller, eq. (20) for the hybrid one). Realistic robot: flexible joints,
# momentum observer, measurement delay; Table I experiment gains.
surface: !Plane {}
approach: {duration: 1.5, depth: 0.005, hold: 0.6}
path: !Arc
  center_uv: [-0.12, 0.0]            # [m] centre of the arc's circle
  radius: 0.2                        # [m]
  half_angle_deg: 35.0
  peak_speed: 0.5                    # [m/s]
  revolutions: 1.5
  ramp_time: 0.4                     # [s]
desired_force: !ConstantForce {value: 10.0}
duration: 5.0
variants:
  hybrid: "controller: !HybridForceImpedance {}"
  # Eq. (20), gains chosen by diagrams/sweeps/exp2_hybrid_pi_tuning.yaml.
  hybrid_pi: "controller: !HybridForceImpedance {force_pi: {kp: 0.3, ki: 0.0}}"
  conventional: "controller: !Conventional {}"
  # The same, with its spring-free normal direction damped like a translational one.
  conventional_damped: "controller: !Conventional {normal_damping_stiffness: 1500.0}"
  # Eq. (6): the damped form with a force PI, gains chosen by diagrams/sweeps/exp2_conventional_pi_tuning.yaml.
  conventional_pi: "controller: !Conventional {kp: 1.0, ki: 30.0, normal_damping_stiffness: 1500.0}"
