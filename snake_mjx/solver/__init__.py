"""The constraint solver: MJX pipeline stages that this package replaces for its models.

Written against mujoco-mjx 3.17.0 (`mujoco.mjx._src`: `smooth`, `solver`, `constraint`): each
module mirrors one MJX stage and is checked against it in the tests. The solver knows nothing of
the snake: it sees an MJX model whose degrees of freedom split into one dense part (the robot)
and many small independent blocks (the floor's sprung blocks, the servos' references), the
"arrow" structure of `arrow`, and solves MuJoCo's Newton problem on it.

- `arrow`: the arrow split of the mass matrix and of the constraint rows;
- `treepass`: kinematic tree passes as dense products over the chain;
- `smooth`: the smooth dynamics (MJX's `smooth`/`passive`/`actuation` for the arrow layout);
- `linesearch`: the exact line search along a Newton direction;
- `linesearch_kernel`: the same search as one fused Pallas kernel (GPU; interpret mode on CPU);
- `cholesky_kernel`: the fused Pallas Schur-complement solve (GPU; interpret mode on CPU);
- `newton`: the Newton iterations that tie them together.
"""
