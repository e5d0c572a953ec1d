"""The dofs split along the arrow (robot dofs dense; the soft floor's block slots and the servo
references diagonal, on either floor), and the constraint Jacobian in that split, built without
ever forming the dense efc_J.

Why: every block slot's slide dof hangs from the world, and so does every servo reference's
hinge; every constraint row (a link-block or link-ground contact, a servo's row, a joint limit)
touches at most one of these "block" dofs (`Simulator.arrow` passes both), so efc_J (nefc x nv:
1052 x 574 per member at cap 256) is in fact its robot columns (20) plus one entry per row.
MJX's `make_constraint` builds the dense matrix from an (nv, 3) Jacobian pair per contact body,
and the Newton solve then reads it twice per iteration (docs/design.md, "Constraint rows without
the dense Jacobian"). `constraint_rows` builds the same rows in the compact form (`RowBlocks`:
the contact Jacobians over the robot's dofs and the block's one, as MJX 3.17.0's
`_efc_contact_pyramidal` takes them over all nv), `ArrowJacobian` multiplies by them, and
`snake_mjx.solver.newton` solves the arrow-shaped Hessian with them. The rows are MJX's to float
round-off (tests/test_newton.py).

This reaches into MJX's private constraint module (`mujoco.mjx._src.constraint`: `_Efc`, `_kbi`
and the row builders of every row type but pyramidal contacts), which is why mujoco and
mujoco-mjx are pinned (3.17.0).
"""

from __future__ import annotations

from typing import NamedTuple, Optional

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import constraint as mjx_constraint
from mujoco.mjx._src import support
from mujoco.mjx._src.types import DisableBit

from snake_mjx.solver.treepass import TreePasses, tree_passes


class ArrowLayout(NamedTuple):
    """Static index arrays (numpy) that split the dofs into robot (dense) and block (diagonal)."""

    robot_dof: np.ndarray  # (nr,) dofs of the dense part
    block_dof: np.ndarray  # (nb,) dofs whose rows and columns of M are diagonal
    rr_row: np.ndarray  # lower-triangle entries of M inside the robot part: row, col in [0, nr)
    rr_col: np.ndarray
    rr_adr: np.ndarray  # their addresses in MJX's sparse M (or flat index in the dense M)
    block_diag_adr: np.ndarray  # (nb,) address of each block dof's diagonal entry of M
    body_robot_mask: np.ndarray  # (nbody, nr) bool: robot dof j moves body b
    body_block: np.ndarray  # (nbody,) index into block_dof of the body's dof, -1 if not a block
    tree: TreePasses  # the body tree's passes (the blocks are leaves): snake_mjx.solver.treepass
    # every block dof can be touched by one row group at most (`groups_per_block`): the Newton
    # direction's Schur complement is then formed in the groups' space, without the (nr, nb)
    # block coupling (newton.arrow_hessian_solve)
    blocks_exclusive: bool

    def assemble(self, robot_part: jax.Array, block_part: jax.Array) -> jax.Array:
        """The (nv,) vector with these values at the robot and at the block dofs.

        Two scatters into zeros, not `static_rows.place`'s slices: in one H100 call the slices'
        concatenation made the soft step at batch 256 slower (3.04-3.08 against 2.80-2.81 ms,
        the other static rows as slices in both), with the hard step at batch 1024 within the
        call's spread (1.29-1.30 ms as slices, 1.32-1.43 scattered; docs/performance.md's A/B
        table), though it is the same data movement."""
        n = self.robot_dof.size + self.block_dof.size
        return jnp.zeros(n, robot_part.dtype).at[self.robot_dof].set(robot_part).at[self.block_dof].set(block_part)


def arrow_layout(mj_model: mujoco.MjModel, block_dof: np.ndarray) -> ArrowLayout:
    """Check that `block_dof` give an arrow-shaped Hessian and return the index arrays.

    Raises ValueError where the structure does not hold: a block dof that couples to another dof
    through M (its body is not a world child with this one dof), or a constraint row that could
    touch two block dofs (a contact pair of two block geoms, a block geom in automatic collision,
    a tendon through two block joints, any equality constraint), or elliptic cones (MJX's elliptic
    Hessian adds per-contact cone blocks that this solve does not form).
    """
    block_dof = np.unique(np.asarray(block_dof, np.int64).ravel())
    nv = mj_model.nv
    if block_dof.size and (block_dof.min() < 0 or block_dof.max() >= nv):
        raise ValueError(f"block dofs must lie in [0, {nv}), got {block_dof.min()}..{block_dof.max()}")
    if mj_model.opt.cone != mujoco.mjtCone.mjCONE_PYRAMIDAL:
        raise ValueError("the arrow Newton solver supports pyramidal cones only")
    if mj_model.neq:
        raise ValueError("the arrow Newton solver does not handle equality constraints")
    is_block = np.zeros(nv, bool)
    is_block[block_dof] = True
    robot_dof = np.flatnonzero(~is_block)
    pos = np.full(nv, -1)
    pos[robot_dof] = np.arange(robot_dof.size)
    body = mj_model.dof_bodyid[block_dof]  # a block body: child of the world, moved by this one dof
    bad = (mj_model.body_parentid[body] != 0) | (mj_model.body_dofnum[body] != 1)
    if np.any(bad):
        dof = block_dof[np.argmax(bad)]
        raise ValueError(f"dof {dof} (body {mj_model.dof_bodyid[dof]}) is not the single dof of a "
                         "world child")
    block_body = np.zeros(mj_model.nbody, bool)
    block_body[body] = True
    on_block = block_body[mj_model.geom_bodyid]  # (ngeom,)
    if np.any(on_block[mj_model.pair_geom1] & on_block[mj_model.pair_geom2]):
        raise ValueError("a contact pair joins two block geoms: its rows touch two block dofs")
    if np.any(on_block & ((mj_model.geom_contype | mj_model.geom_conaffinity) != 0)):
        raise ValueError("block geoms must collide through explicit <pair>s only (contype = "
                         "conaffinity = 0), so that no automatic contact joins two blocks")
    # A tendon row (servo frictionloss, tendon limit) may touch one block dof, as a contact row
    # does (the servo references are block dofs: each servo's tendon joins its robot joint and its
    # reference), but not two, and no tendon armature may couple a block dof through M.
    block_joint = np.zeros(mj_model.njnt, bool)
    block_joint[mj_model.dof_jntid[block_dof]] = True
    joint_wraps = np.flatnonzero(mj_model.wrap_type == mujoco.mjtWrap.mjWRAP_JOINT)
    on_block_joint = joint_wraps[block_joint[mj_model.wrap_objid[joint_wraps]]]
    tendon_of_wrap = np.searchsorted(mj_model.tendon_adr, on_block_joint, side="right") - 1
    if np.any(np.bincount(tendon_of_wrap, minlength=mj_model.ntendon) > 1):
        raise ValueError("a tendon runs through two block joints: its rows touch two block dofs")
    if np.any(mj_model.tendon_armature[tendon_of_wrap] != 0):
        raise ValueError("a tendon with armature runs through a block joint: it couples the block "
                         "dof through the mass matrix")
    # Lower-triangle (i, j) entries of M in MuJoCo's sparse pattern, row by row (as MJX's
    # support.full_m reads them), addressed as MJX stores M: in that order when it is sparse
    # (nv >= 60), row-major otherwise.
    rows = np.repeat(np.arange(nv), mj_model.M_rownnz)
    cols = np.asarray(mj_model.M_colind, np.int64)
    adrs = np.arange(rows.size) if support.is_sparse(mj_model) else rows * nv + cols
    off_diag = rows != cols
    if np.any(off_diag & (is_block[rows] | is_block[cols])):
        raise ValueError("a block dof couples to another dof through the mass matrix")
    robot = ~is_block[rows]
    diag_adr = np.zeros(nv, np.int64)
    diag_adr[rows[~off_diag]] = adrs[~off_diag]
    # which robot dofs move each body: those of the body and of its ancestors (support.jac's mask)
    moves = np.zeros((mj_model.nbody, nv), bool)
    for b in range(1, mj_model.nbody):
        moves[b] = moves[mj_model.body_parentid[b]]
        moves[b, mj_model.dof_bodyid == b] = True
    body_block = np.full(mj_model.nbody, -1, np.int64)
    body_block[body] = np.arange(block_dof.size)
    exclusive = bool(groups_per_block(mj_model, block_dof).max(initial=0) <= 1)
    return ArrowLayout(
        robot_dof=robot_dof,
        block_dof=block_dof,
        rr_row=pos[rows[robot]],
        rr_col=pos[cols[robot]],
        rr_adr=adrs[robot],
        block_diag_adr=diag_adr[block_dof],
        body_robot_mask=moves[:, robot_dof],
        body_block=body_block,
        tree=tree_passes(mj_model),
        blocks_exclusive=exclusive,
    )


def groups_per_block(mj_model: mujoco.MjModel, block_dof: np.ndarray) -> np.ndarray:
    """(nb,) the most row groups (`RowGroups`: a contact's rows together, every other row alone)
    that can touch each of `block_dof` in any state, from the model's structure alone: a dof's
    frictionloss row, a limited joint's row, a row of each tendon through the joint with
    frictionloss or a limit, and the contacts of every geom pair with a geom on the dof's body (as
    many as MJX 3.17.0's collision function for the pair's types emits). An overcount is safe: it
    only keeps the block coupling. On the package's floors each block slot's sphere is paired with
    its own link's capsule (one contact) and has no other row, and each servo reference has its
    tendon's frictionloss row, so every count is 0 or 1."""
    from mujoco.mjx._src import collision_driver

    block_dof = np.asarray(block_dof, np.int64)
    count = np.zeros(mj_model.nv, np.int64)
    count += mj_model.dof_frictionloss > 0
    joint_dof = mj_model.jnt_dofadr
    slide_hinge = np.isin(mj_model.jnt_type, (mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE))
    np.add.at(count, joint_dof[slide_hinge & (mj_model.jnt_limited != 0)], 1)
    tendon_rows = (mj_model.tendon_frictionloss > 0).astype(np.int64) + (mj_model.tendon_limited != 0)
    for tendon in np.flatnonzero(tendon_rows):
        wraps = slice(mj_model.tendon_adr[tendon], mj_model.tendon_adr[tendon] + mj_model.tendon_num[tendon])
        joints = mj_model.wrap_objid[wraps][mj_model.wrap_type[wraps] == mujoco.mjtWrap.mjWRAP_JOINT]
        np.add.at(count, joint_dof[joints], tendon_rows[tendon])
    body_dof = np.full(mj_model.nbody, -1, np.int64)
    body_dof[mj_model.dof_bodyid[block_dof]] = block_dof
    for key, pairs in collision_driver._geom_groups(mj_model).items():
        ncon = collision_driver._COLLISION_FUNC[key.types].ncon
        for g1, g2, _ in pairs:
            for dof in {body_dof[mj_model.geom_bodyid[g1]], body_dof[mj_model.geom_bodyid[g2]]} - {-1}:
                count[dof] += ncon
    return count[block_dof]


def mass_parts(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> tuple[jax.Array, jax.Array]:
    """(robot part of M as a dense nr x nr matrix, diagonal of M at the block dofs): all of M, which
    has no block-robot and no block-block entries (`arrow_layout` checks). Both are gathers with
    static indices from M's stored entries (each lower-triangle entry read at (i, j) and at (j, i),
    a zero where M's pattern has none)."""
    M = d._impl.M if support.is_sparse(m) else d._impl.M.reshape(-1)
    nr = arrow.robot_dof.size
    index = np.full((nr, nr), M.shape[0])  # past M's end: the zero appended below
    index[arrow.rr_row, arrow.rr_col] = arrow.rr_adr
    index[arrow.rr_col, arrow.rr_row] = arrow.rr_adr
    return jnp.append(M, jnp.zeros((), M.dtype))[index], M[arrow.block_diag_adr]


def solve_mass(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout, x: jax.Array,
               damping: Optional[jax.Array] = None) -> jax.Array:
    """(M + diag(damping))^-1 x for an (nv,) x in the arrow split: a dense nr x nr Cholesky for the
    robot's dofs and a division per block dof, where MJX factorises all nv dofs through the
    kinematic tree (`factor_m`, then `solve_m`: sequential passes over the tree's depth, a few
    kernels a level). `damping` (nv,) defaults to none."""
    r, b = arrow.robot_dof, arrow.block_dof
    m_rr, m_bb = mass_parts(m, d, arrow)
    if damping is not None:
        m_rr, m_bb = m_rr + jnp.diag(damping[r]), m_bb + damping[b]
    factor = jax.scipy.linalg.cho_factor(m_rr)
    return arrow.assemble(jax.scipy.linalg.cho_solve(factor, x[r]), x[b] / m_bb)


class RowBlocks(NamedTuple):
    """Constraint Jacobian rows in the arrow split: their robot columns, and for each row the one
    block dof it touches and its entry there (block 0 with entry 0 for a row that touches none;
    `arrow_layout` rules out two).

    The robot columns are held dof-major, (nr, nefc), so that every product the solver forms
    over the rows (J^T f, J^T D J, the block coupling) sums along the arrays' minor axis. Held
    row-major, (nefc, nr), XLA on the GPU turns J^T f into a reduction over the major axis with
    nr = 20 outputs and fuses it with the Newton direction's D J (a sibling reading the same
    array), one thread per output looping over the rows: at cap 384 three such kernels were 1.0
    of a batch-256 soft step's 4.1 ms (docs/performance.md, "Where a soft step's time goes")."""

    jac_robot_t: jax.Array  # (nr, nefc): the rows' robot columns, dof-major
    block: jax.Array  # (nefc,) int: index into arrow.block_dof
    value: jax.Array  # (nefc,)

    def times(self, v: jax.Array, arrow: ArrowLayout) -> jax.Array:
        """(nefc,) = J v for an (nv,) vector v."""
        return v[arrow.robot_dof] @ self.jac_robot_t + self.value * v[arrow.block_dof][self.block]

    @staticmethod
    def concatenate(parts: "list[RowBlocks]") -> "RowBlocks":
        """The rows of `parts`, in order, as one RowBlocks."""
        return RowBlocks(jnp.concatenate([p.jac_robot_t for p in parts], axis=1),
                         jnp.concatenate([p.block for p in parts]), jnp.concatenate([p.value for p in parts]))


class RowGroups(NamedTuple):
    """Static runs of constraint rows that touch one block dof together, in `constraint_rows`'
    (MJX's `make_constraint`'s) row order: the rows other than pyramidal contacts first, a group
    each, then the pyramidal contacts of each condim (3, 4, 6), `rows_each` rows a contact one
    after another; a contact's rows all touch its pair's block (or none)."""

    n_single: int  # rows before the pyramidal contacts, each its own group
    spans: tuple  # ((contacts, rows_each), ...) per condim with contacts

    def _contacts(self, x: jax.Array) -> list[jax.Array]:
        """x's (..., nefc) pyramidal rows as (..., contacts, rows_each) blocks, one per span."""
        blocks, start = [], self.n_single
        for count, each in self.spans:
            blocks.append(x[..., start: start + count * each].reshape(x.shape[:-1] + (count, each)))
            start += count * each
        return blocks

    def sum(self, x: jax.Array) -> jax.Array:
        """(..., nefc) -> (..., ngroups): each group's rows summed (a contact's rows added first,
        so that a scatter into the blocks adds one term a contact, not one a row)."""
        return jnp.concatenate([x[..., : self.n_single]] + [c.sum(-1) for c in self._contacts(x)], axis=-1)

    def first(self, x: jax.Array) -> jax.Array:
        """(nefc,) -> (ngroups,): each group's first row (its block, the same for all its rows)."""
        return jnp.concatenate([x[: self.n_single]] + [c[:, 0] for c in self._contacts(x)])


def row_groups(d: mjx.Data, nefc: int) -> RowGroups:
    """The `RowGroups` of `constraint_rows`' nefc rows for the contacts in `d` (their condims are
    static: MJX sizes the contact arrays when it builds Data)."""
    dims = np.asarray(d._impl.contact.dim)
    spans = tuple((int(np.sum(dims == condim)), 2 * (condim - 1)) for condim in (3, 4, 6)
                  if np.any(dims == condim))
    n_single = nefc - sum(count * each for count, each in spans)
    if n_single < 0:
        raise ValueError(f"{nefc} rows cannot hold the pyramidal rows of {dims.size} contacts")
    return RowGroups(n_single, spans)


def split_rows(jac: jax.Array, arrow: ArrowLayout) -> RowBlocks:
    """Dense (n, nv) Jacobian rows in the arrow split."""
    jac_b = jac[:, arrow.block_dof]
    block = jnp.argmax(jac_b != 0, axis=1)
    return RowBlocks(jac[:, arrow.robot_dof].T, block, jnp.take_along_axis(jac_b, block[:, None], 1)[:, 0])


class ArrowJacobian(NamedTuple):
    """efc_J as an operator on the arrow split: `J @ v` and `J.T @ f` from `RowBlocks`, O(nefc *
    (nr + 1)) instead of O(nefc * nv).

    It stands in for `efc_J` in the `Data` that MJX's solver functions see during the solve
    (`Context.create`, `_linesearch` and `_update_constraint` only form `efc_J @ v` and
    `efc_J.T @ f`), so those functions run unchanged; the products differ from the dense ones by
    summation order alone. With the rows' `groups` (`row_groups`), J^T f's block part sums each
    contact's rows before it adds them into their block, one term a contact in the scatter
    instead of one a row, as the Newton direction does."""

    rows: RowBlocks
    arrow: ArrowLayout
    transposed: bool = False
    groups: Optional[RowGroups] = None

    @property
    def T(self) -> "ArrowJacobian":  # noqa: N802 (numpy's name)
        return self._replace(transposed=not self.transposed)

    def __matmul__(self, x: jax.Array) -> jax.Array:
        rows = self.rows
        if self.transposed:  # (nv,) = J^T f
            terms, block = rows.value * x, rows.block
            if self.groups is not None:
                terms, block = self.groups.sum(terms), self.groups.first(block)
            on_block = jax.ops.segment_sum(terms, block, self.arrow.block_dof.size)
            return self.arrow.assemble(rows.jac_robot_t @ x, on_block)
        return rows.times(x, self.arrow)  # (nefc,) = J v


def _tiled(n: int, *args):
    """MJX's `_row` for compact rows: every argument repeated to n rows."""
    return [a if a.shape and a.shape[0] == n else jnp.tile(a, (n,) + (1,) * a.ndim) for a in args]


def _contact_pyramidal(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout,
                       condim: int) -> Optional[mjx_constraint._Efc]:
    """MJX's `_efc_contact_pyramidal` with each contact body's point Jacobian taken over the
    robot's dofs (masked by `body_robot_mask`) and the block's one, not over all nv, and the
    pyramid's rows formed before they meet the dofs.

    MJX takes each body's point Jacobian (jacp = v + w x o per dof, o the contact point from the
    body's root subtree centre of mass; jacr = w), projects their difference on the contact
    frame, then combines the frame's rows into the pyramid's edges (n +- mu_i t_i). All three
    are linear, so each edge is first a 6-vector per body, q = [o x a + r, a] (a the edge's
    translational direction, r its rotational one, condim > 3), and a row's entry at a dof is
    q . cdof there: a sum of six products per row and dof, written straight into the dof-major
    robot columns, with no (ncon, nr + 1, 3) Jacobian pair per body between (the same rows to
    float round-off)."""
    con_id = np.nonzero(d._impl.contact.dim == condim)[0]
    if con_id.size == 0:
        return None
    cdof_r, cdof_b = d.cdof[arrow.robot_dof], d.cdof[arrow.block_dof]  # (nr, 6), (nb, 6)
    body_block, robot_mask = jnp.asarray(arrow.body_block), jnp.asarray(arrow.body_robot_mask)
    n_rows = 2 * (condim - 1)
    edge = np.arange(n_rows)

    @jax.vmap
    def rows(c):
        pos = c.dist - c.includemargin
        active = pos < 0
        bodies = jnp.asarray(m.geom_bodyid)[c.geom]  # (2,): body1, body2
        fri = jnp.repeat(c.friction[: condim - 1], 2, axis=0).at[1::2].mul(-1)
        # the edges in the contact frame's coordinates (n_rows, condim): e_0 + fri_k e_(1 + k // 2)
        edges = jnp.zeros((n_rows, condim)).at[:, 0].set(1.0).at[edge, 1 + edge // 2].set(fri)
        trans = edges[:, :3] @ c.frame  # (n_rows, 3) in the world
        rot = edges[:, 3:] @ c.frame[: condim - 3] if condim > 3 else jnp.zeros_like(trans)
        offset = c.pos - d.subtree_com[jnp.asarray(m.body_rootid)[bodies]]  # (2, 3)
        # (2, n_rows, 6) per body and edge, against cdof's (angular, linear); body1's negated
        q = jnp.concatenate([jnp.cross(offset[:, None], trans[None]) + rot[None],
                             jnp.broadcast_to(trans, (2, n_rows, 3))], axis=-1)
        q = q * (jnp.array([-1.0, 1.0]) * active)[:, None, None]
        blk = body_block[bodies]
        value = jnp.sum(q * (cdof_b[jnp.maximum(blk, 0)] * (blk >= 0)[:, None])[:, None], axis=(0, 2))
        block = jnp.maximum(jnp.max(blk), 0)
        invweight = m.body_invweight0[bodies[0], 0] + m.body_invweight0[bodies[1], 0]
        invweight = invweight + fri[0] * fri[0] * invweight
        invweight = invweight * 2 * fri[0] * fri[0] / m.opt.impratio
        efc = mjx_constraint._Efc(None, *_tiled(n_rows, pos * active, pos, invweight, c.solref,
                                                c.solimp, c.includemargin, jnp.zeros_like(pos)))
        return efc, q, robot_mask[bodies], jnp.full(n_rows, block), value

    contact = jax.tree_util.tree_map(lambda x: x[con_id], d._impl.contact)
    efc, q, moved, block, value = rows(contact)  # (ncon, ...): the contacts' rows, one after another
    # (nr, ncon, n_rows): each body's q . cdof where the robot dof moves that body, summed; the
    # twelve products written out, so that XLA makes them one elementwise kernel, not a
    # reduction over an axis of six
    jac_robot_t = sum(sum(q[None, :, b, :, x] * cdof_r[:, x, None, None] for x in range(6))
                      * moved[:, b].T[:, :, None] for b in range(2))
    jac = RowBlocks(jac_robot_t.reshape(cdof_r.shape[0], -1), block.reshape(-1), value.reshape(-1))
    return jax.tree_util.tree_map(jnp.concatenate, efc).replace(J=jac)


def constraint_rows(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> tuple[mjx.Data, RowBlocks]:
    """MJX's `make_constraint` (same rows, same order) with the Jacobian in the arrow split: the
    returned `Data` has efc_D, efc_aref, efc_pos, efc_margin and efc_frictionloss as MJX sets
    them, and efc_J as it came in (the solve uses the returned rows instead). Rows other than
    pyramidal contacts (servo frictionloss, joint limits; a few dozen) come from MJX's own
    builders and are split afterwards."""
    if m.opt.disableflags & DisableBit.CONSTRAINT:
        raise ValueError("constraint_rows needs constraints enabled")

    def split(efc):
        return None if efc is None else efc.replace(J=split_rows(efc.J, arrow))

    c = mjx_constraint
    efcs = tuple(split(fn(m, d)) for fn in (
        c._efc_equality_connect, c._efc_equality_weld, c._efc_equality_joint,
        c._efc_equality_tendon, c._efc_friction, c._efc_limit_ball, c._efc_limit_slide_hinge,
        c._efc_limit_tendon, c._efc_contact_frictionless))
    efcs += tuple(_contact_pyramidal(m, d, arrow, dim) for dim in (3, 4, 6))
    efcs = tuple(efc for efc in efcs if efc is not None)
    if not efcs:
        raise ValueError("the model has no constraint rows (use mjx.step)")
    jac = RowBlocks.concatenate([efc.J for efc in efcs])
    efc = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), *(efc.replace(J=None) for efc in efcs))
    jv = jac.times(d.qvel, arrow)

    @jax.vmap
    def fn(efc, jv):
        k, b, imp = c._kbi(m, efc.solref, efc.solimp, efc.pos_imp)
        r = jnp.maximum(efc.invweight * (1 - imp) / imp, mujoco.mjMINVAL)
        aref = -b * jv - k * imp * efc.pos_aref
        return aref, r, efc.pos_aref + efc.margin, efc.margin, efc.frictionloss

    aref, r, pos, margin, frictionloss = fn(efc, jv)
    d = d.tree_replace({"_impl.efc_D": 1 / r, "_impl.efc_aref": aref, "_impl.efc_pos": pos,
                        "_impl.efc_margin": margin, "_impl.efc_frictionloss": frictionloss})
    return d, jac
