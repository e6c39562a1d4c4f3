# The hybrid force-impedance controller pressing 10 N on the crest of the cylinder
# (radius 0.10 m, axis along world x), starting on the surface.
surface: !Cylinder {}
controller: !HybridForceImpedance {}     # Table I, experiment gains
approach: null
path: !Hold
  uv: [0.0, 0.0]                          # (axial x [m], angle beta [rad]): the crest
desired_force: !ConstantForce {value: 10.0, ramp_time: 0.2}
duration: 1.0
