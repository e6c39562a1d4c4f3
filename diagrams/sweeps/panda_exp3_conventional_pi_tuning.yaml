# Tuning of the conventional baseline's force PI, eq. (6), on the Panda's
# panda/exp3_cylinder_fast.yaml: the LWR's exp3_conventional_pi_tuning.yaml (the same grid, the
# same choice: the lowest force RMS error among the runs with no contact-loss phase that stay
# inside the robot's envelope) on the second arm; with panda_exp3_hybrid_pi_tuning.yaml the same
# tuning budget for both. Run by
# `hfic reproduce --tune` (with the edge rule); the scenario carries its choice.
#   hfic sweep diagrams/sweeps/panda_exp3_conventional_pi_tuning.yaml --best force_rms_error_N
scenario: ../panda/exp3_cylinder_fast.yaml
variants: [conventional_pi]
grid:
  controller.kp: [0.0, 0.3, 1.0, 3.0]        # K_fp [-]
  controller.ki: [0.0, 10.0, 30.0, 100.0]    # K_fi [1/s]
