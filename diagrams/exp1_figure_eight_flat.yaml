# Seed Experiment 1 (Fig. 4): the tool kept normal to the table while the TCP runs a
# dynamically demanding figure-eight, peak TCP speed about 0.55 m/s, 10 N pressed. The
# robot as in the experiments: flexible-joint torque loop, the momentum observer as the only
# force source, one tick of measurement delay, Table I experiment gains.
surface: !Plane {}
approach: {duration: 1.5, depth: 0.005, hold: 0.6}
path: !Lissajous
  amplitude_uv: [0.15, 0.08]         # [m] x, y
  frequency_ratio: [1.0, 2.0]        # a figure-eight
  peak_speed: 0.55                   # [m/s] seed: about 0.55 m/s
  revolutions: 1.0
  ramp_time: 0.5                     # [s]
desired_force: !ConstantForce {value: 10.0}
duration: 5.3
variants:
  hybrid: "controller: !HybridForceImpedance {}"
  conventional: "controller: !Conventional {}"
  # The same, with its spring-free normal direction damped like a translational one.
  conventional_damped: "controller: !Conventional {normal_damping_stiffness: 1500.0}"
  # Eq. (6): the damped form with a force PI, gains chosen by diagrams/sweeps/exp1_conventional_pi_tuning.yaml.
  conventional_pi: "controller: !Conventional {kp: 1.0, ki: 30.0, normal_damping_stiffness: 1500.0}"
  # Eq. (20), gains chosen by diagrams/sweeps/exp1_hybrid_pi_tuning.yaml.
  hybrid_pi: "controller: !HybridForceImpedance {force_pi: {kp: 1.0, ki: 0.0}}"
