# The conventional controller's explicit force loop on seed Experiment 3 (the fast
# figure-eight on the cylinder): which PI gains K_fp x K_fi, with the spring-free normal
# direction undamped (0) or damped like a translational one (1500 N/m), keep the tool in
# contact and track the 10 N best?   hfic sweep diagrams/sweeps/conventional_force_gains.yaml
scenario: ../exp3_cylinder_fast.yaml
variants: [conventional]
grid:
  controller.kp: [0.0, 0.3, 1.0]                      # K_fp [-]
  controller.ki: [0.0, 10.0, 30.0]                    # K_fi [1/s]
  controller.normal_damping_stiffness: [0.0, 1500.0]  # [N/m]
duration: 5.8       # [s] approach, hold, and the whole path phase (2.1 ... 5.74 s)
