"""The simulated world: a TurtleBot 2 in a furnished pybullet room (no torch in here)."""
