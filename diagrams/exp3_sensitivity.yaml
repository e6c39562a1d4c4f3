# What it takes to lose contact (REPRODUCTION.md, "What it takes to lose contact at
# 0.8 rad/s"): Experiment 3's conventional controller (literal eq. (5)) with one factor of
# the setup changed per variant. The speed study runs every variant on a grid of speed
# scales (`hfic reproduce --run --only exp3_sensitivity`) and reads off
# where contact is first lost; `--only exp3_sensitivity_hybrid` runs the same setups with the
# controller of Exp. 3's `hybrid` variant, for the like-for-like ratio.
surface: !Cylinder {}
approach: {duration: 1.5, depth: 0.005, hold: 0.6}
path: !Lissajous
  amplitude_uv: [0.06, 0.4]          # (x [m], beta [rad]) as in exp3_cylinder_fast.yaml
  frequency_ratio: [1.0, 2.0]
  peak_speed: 0.2                    # [m/s] times speed_scale
  revolutions: 1.0
  ramp_time: 0.5                     # [s]
desired_force: !ConstantForce {value: 10.0}
controller: !Conventional {}
duration: 6.1
variants:
  baseline: ""
  # The tool: 1.5 kg instead of 0.45 kg, the TCP 0.205 m from the flange instead of 0.105 m.
  heavy_long_tool: "robot: {tool_model: package://hfic_drake/polishing_tool_long_heavy.sdf}"
  # The curvature: a cylinder of half the radius (0.05 m).
  small_cylinder: "surface: !Cylinder {model: package://hfic_drake/cylinder_small.sdf}"
  # The orientation: the cylinder's axis along the world y instead of x.
  turned_cylinder: |
    surface: !Cylinder
      X_WS: {translation: [0.55, 0.0, 0.15], rotation: !Rpy {deg: [0.0, 0.0, 90.0]}}
  # The force: half the desired force.
  low_force: "desired_force: !ConstantForce {value: 5.0}"
  # The pad: ten times stiffer, or with a tenth of its damping.
  stiff_pad: "robot: {pad_hydroelastic_modulus: 30000000.0}"
  low_damping_pad: "robot: {pad_dissipation: 3.0}"
  # The force measurement: the observer four times slower (K_O = 25 /s: 40 ms lag).
  slow_observer: "sensing: {force_source: !MomentumObserver {gain: 25.0}}"
