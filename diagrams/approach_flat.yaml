# Approach the flat table under Cartesian impedance (seed eq. (3)-(4)) and press with a
# set-point below the surface: the contact force settles at K_n * depth (1500 N/m * 5 mm).
surface: !Plane {}
controller: !CartesianImpedance
  normal_stiffness: 1500.0   # [N/m] Table I, experiments
approach:
  duration: 1.5    # [s] minimum-jerk from the initial pose to the press point
  depth: 0.005     # [m] set-point below the surface
  hold: 1.0        # [s]
path: !Hold
  uv: [0.0, 0.0]   # [m] the table's origin
duration: 3.0
