"""The simulated world: the robot and servo MJCF (`model`), the soft floor's block pool (`floor`),
the tactile sensors (`sensors`), one simulation step (`sim`, on top of `snake_mjx.solver`), and
the plain-MuJoCo reference on a full static field (`reference`) the MJX model is checked against.
"""
