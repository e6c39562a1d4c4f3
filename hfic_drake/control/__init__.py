"""The seed's control laws (compiled kernels) and their LeafSystems: the controllers, the PI
force loop (20), the activation blending, the one model evaluation per tick they share, and
output-port callbacks that do not keep their system alive."""
