"""Push motion in SE(2): swept-path checks, a configuration-space grid, OMPL paths."""
