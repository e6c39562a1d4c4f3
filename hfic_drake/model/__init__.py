"""The models the controllers compute with: the arm and its rigid-body terms, the task space,
the constraint surfaces, the model error, desired motion and paths; math only, no systems."""
