# Seed Experiment 3 (Fig. 6-8) on the Franka Emika Panda (issue 21): the LWR's
# ../exp3_cylinder_fast.yaml with the same path, force and variants, on the Panda entry
# (models/franka_panda.sdf; its torque loop is ideal, Franka publishing no drive parameters)
# with the momentum observer and one tick of measurement delay. `hfic speed-limit` scales the
# speed toward the Panda's actuator limits.
robot: {arm: !Panda {}}
# The LWR's cylinder, where the Panda reaches the whole path too (tool turned half a turn on
# its flange, scenario.Panda.tool_mount_deg): along the path every joint stays >= 40 deg from
# its limits and cond(J) <= 10.4 (the inverse kinematics of the planned path, 60 samples).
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
  # Eq. (20), gains chosen by diagrams/sweeps/panda_exp3_hybrid_pi_tuning.yaml.
  hybrid_pi: "controller: !HybridForceImpedance {force_pi: {kp: 3.0, ki: 0.0}}"
  conventional: "controller: !Conventional {}"
  # The same, with its spring-free normal direction damped like a translational one.
  conventional_damped: "controller: !Conventional {normal_damping_stiffness: 1500.0}"
  # Eq. (6): the damped form with a force PI, gains chosen by diagrams/sweeps/panda_exp3_conventional_pi_tuning.yaml.
  conventional_pi: "controller: !Conventional {kp: 3.0, ki: 100.0, normal_damping_stiffness: 1500.0}"
