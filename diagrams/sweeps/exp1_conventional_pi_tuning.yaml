# Tuning of the conventional baseline's force PI, eq. (6), on exp1_figure_eight_flat.yaml: the recorded
# procedure behind the gains of its `conventional_pi` variant (normal direction damped, as in
# `conventional_damped`). Chosen: the lowest force RMS error among the runs with no
# contact-loss phase that stay inside the robot's envelope. The hybrid controller's optional
# PI (20) gets the same grid: exp1_hybrid_pi_tuning.yaml.
#   hfic sweep diagrams/sweeps/exp1_conventional_pi_tuning.yaml --best force_rms_error_N
# `hfic reproduce --tune` widens the grid past an outer edge that the
# choice lies on, the same for every sweep (REPRODUCTION.md, section Tuning).
scenario: ../exp1_figure_eight_flat.yaml
variants: [conventional_pi]
grid:
  controller.kp: [0.0, 0.3, 1.0, 3.0]        # K_fp [-]
  controller.ki: [0.0, 10.0, 30.0, 100.0]    # K_fi [1/s]
