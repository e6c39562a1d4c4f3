# Tuning of the hybrid controller's optional force PI, eq. (20), on sim1_circle_flat.yaml, with the
# same grid (the same tuning budget) as the conventional baseline's
# sim1_conventional_pi_tuning.yaml, and the same choice: the lowest force RMS error among
# the runs with no contact-loss phase that stay inside the robot's envelope.
#   hfic sweep diagrams/sweeps/sim1_hybrid_pi_tuning.yaml --best force_rms_error_N
# `hfic reproduce --tune` widens the grid past an outer edge that the
# choice lies on, the same for every sweep (REPRODUCTION.md, section Tuning).
scenario: ../sim1_circle_flat.yaml
variants: [hybrid_pi]
grid:
  controller.force_pi.kp: [0.0, 0.3, 1.0, 3.0]      # [-]
  controller.force_pi.ki: [0.0, 10.0, 30.0, 100.0]  # [1/s]
