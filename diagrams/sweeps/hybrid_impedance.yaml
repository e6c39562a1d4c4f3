# The hybrid controller's Cartesian impedance of the free directions on seed Experiment 1
# (the 0.55 m/s figure-eight on the table): how do the force error and the path tracking
# change with the translational stiffness and the damping ratio?
#   hfic sweep diagrams/sweeps/hybrid_impedance.yaml
scenario: ../exp1_figure_eight_flat.yaml
variants: [hybrid]
grid:
  impedance.translational_stiffness: [750.0, 1500.0, 3000.0]  # [N/m]
  impedance.damping_ratio: [0.4, 0.7, 1.0]
duration: 5.2       # [s] approach, hold, and the whole path phase (2.1 ... 5.11 s)
