"""From a scenario to a run: the preflight checks, the scene and the plan, the builder (its
robot and controller halves), the kernels loaded before a run, the simulation, and its result
(`results`, which needs no simulator)."""
