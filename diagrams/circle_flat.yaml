# The hybrid force-impedance controller (seed eq. (15)-(19)) pressing 10 N on the table while
# the TCP runs a fast circle (0.55 m/s) in the free directions. The robot starts on the
# surface (approach: null). The idealized setting of the seed's Simulation 1: ideal joint
# torques, the true contact wrench, no measurement delay. Switch controllers with
#   --scenario-text 'controller: !Conventional {}'
torque_loop: !IdealTorque {}
sensing:
  force_source: !GroundTruth {}
  measurement_delay: false
surface: !Plane {}
controller: !HybridForceImpedance {}     # Table I, experiment gains
approach: null
settle_time: 0.3                          # [s] F_des ramps up before the circle starts
path: !Circle
  center_uv: [0.0, 0.0]                   # [m] table origin
  radius: 0.08                            # [m]
  peak_speed: 0.55                        # [m/s] (seed Exp. 1: about 0.55 m/s)
  revolutions: 2.0
  ramp_time: 0.4                          # [s]
desired_force: !ConstantForce {value: 10.0, ramp_time: 0.2}
duration: 2.8
