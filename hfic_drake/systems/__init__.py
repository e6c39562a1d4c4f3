"""The other LeafSystems of a diagram: the desired motion and force sources, sensors, the
force-torque sensor, the momentum observer, the torque loop, friction, safety, visualization."""
