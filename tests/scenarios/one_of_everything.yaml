# Every tag of the scenario schema at once (tests/test_scenarios.py builds and runs each
# variant for 0.1 s, on each arm): the base takes one branch of each tagged union, the variants
# the others; the test puts the other arm, !Panda, on top (with its own torque loop).
robot: {arm: !Lwr4Plus {}, pad_hydroelastic_modulus: 3.0e6, pad_dissipation: 30.0}
surface: !Cylinder
  X_WS:
    translation: [0.55, 0.0, 0.15]
    rotation: !AngleAxis {angle_deg: 0.0, axis: [0.0, 0.0, 1.0]}
controller: !HybridForceImpedance
  force_pi: {kp: 0.3, ki: 10.0}
approach:
  duration: 1.5
  depth: 0.005
  hold: 0.5
  controller: {normal_stiffness: 1500.0}
path: !Lissajous {amplitude_uv: [0.05, 0.3], peak_speed: 0.2, revolutions: 0.5}
desired_force: !ForceSteps {values: [10.0, 5.0], times: [0.5]}
sensing:
  force_source: !WristFTSensor {force_noise_std: 0.05, torque_noise_std: 0.005, cutoff_hz: 100.0}
  position_noise_std: 1.0e-5
torque_loop: !IdealTorque {}
variants:
  wrist_ft_hybrid: ""
  conventional_flat_observer: |
    surface: !Plane
      X_WS: {translation: [0.55, 0.0, 0.25], rotation: !Identity {}}
    controller: !Conventional {kp: 0.3, ki: 10.0, kd: 0.001}
    path: !Circle {radius: 0.05, peak_speed: 0.2, revolutions: 1.0}
    desired_force: !ConstantForce {value: 10.0}
    sensing: {force_source: !MomentumObserver {}}
    torque_loop: !FlexibleJoint {}
  impedance_arc_ground_truth: |
    surface: !Plane
      X_WS: {translation: [0.55, 0.0, 0.25], rotation: !Rpy {deg: [0.0, 0.0, 0.0]}}
    controller: !CartesianImpedance {}
    path: !Arc {peak_speed: 0.2, revolutions: 1.0}
    sensing: {force_source: !GroundTruth {}}
  floating_hold: |
    controller: !GravityCompensation {}
    path: !Hold {uv: [0.0, 0.0]}
  hybrid_without_approach: |
    surface: !Sphere {}
    approach: null
    path: !Hold {uv: [-1.5708, 1.1]}
    desired_force: !ConstantForce {value: 10.0}
