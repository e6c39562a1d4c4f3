# Polish a dome: the sphere of models/sphere.sdf (radius 0.15 m, centre 0.25 m below the
# tool's start, so its top is at z = 0.25 m, the table's height) under the hybrid
# force-impedance controller at 10 N. The path is a circle in the surface coordinates
# (azimuth, elevation) [rad] on the side of the dome toward -y, 45 to 73 deg above the
# equator: the tool tilts with the normal by 17 to 45 deg (its x axis, -t1, turned a
# quarter turn from the table's), and stays below the pole cone (82 deg), where the
# sphere's frame switches its tangent reference (preflight checks both).
surface: !Sphere {}
controller: !HybridForceImpedance
  force_pi: {kp: 0.3, ki: 10.0}
approach:
  duration: 1.5    # [s]
  depth: 0.005     # [m] set-point below the surface
  hold: 0.5        # [s]
path: !Circle
  center_uv: [-1.5708, 1.03]   # (azimuth, elevation) [rad] of the circle's centre
  radius: 0.25                 # [rad] in both coordinates
  peak_speed: 0.2              # [m/s]
  revolutions: 1.0
  ramp_time: 0.3
desired_force: !ConstantForce {value: 10.0}
duration: 3.8
