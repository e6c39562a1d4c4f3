"""The seed's control laws (compiled kernels) and their LeafSystems: the controllers, the PI
force loop (20), the activation blending, and the one model evaluation per tick they share."""
