# Approach the horizontal cylinder (radius 0.10 m, axis along world x, top at z = 0.25 m)
# under Cartesian impedance (seed eq. (3)-(4)) and press on its crest with a set-point
# below the surface.
surface: !Cylinder {}
controller: !CartesianImpedance
  normal_stiffness: 1500.0   # [N/m] Table I, experiments
approach:
  duration: 1.5    # [s]
  depth: 0.005     # [m] set-point below the surface
  hold: 1.0        # [s]
path: !Hold
  uv: [0.0, 0.3]   # (axial x [m], angle beta [rad]): 0.3 rad off the crest
duration: 3.0
