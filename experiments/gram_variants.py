"""Variants of a commit's package for an A/B of the Newton direction's two small products.

    python experiments/gram_variants.py REV      # e.g. 4b8f9b6
    bash experiments/bench_revisions.sh run OUT -- --floors soft --solvers Newton --batches 256 --steps 200 --no-c

The direction forms two (nr, nr) = 20 x 20 products a Newton iteration, the robot block of
J^T D J (over the 1,564 rows) and the groups' Schur correction (over the row groups), which XLA
gives cuBLAS as batched GEMMs: 8 kernels a soft step, 0.36 ms at batch 256 on an H100
(docs/performance.md, the trace). Writes revisions/REV_<variant> with both products rewritten:
gram_splitk8 and gram_splitk16 (the contraction split in 8 or 16 chunks, their partial products
kept apart by an optimisation barrier and summed), gram_mulreduce (a broadcast multiply and a sum,
which XLA fuses into one reduction), and xla_triton_gemm_any (the commit unchanged, with
`--xla_gpu_triton_gemm_any=true` added to XLA_FLAGS when the package is imported). The
rewrites change the sums' order only: float32 round-off. docs/performance.md's A/B table ran
them for 4b8f9b6; none was faster.
"""

from __future__ import annotations

import sys

from static_rows_variants import archive  # this folder's: both scripts run as `python experiments/...`

ROBOT_BLOCK = "    a = m_rr + weighted_t @ rows.jac_robot_t.T  # (nr, nr)\n"
CORRECTION = "        schur = a - (coupling_groups / c[group_block]) @ coupling_groups.T\n"
SPLIT_K = '''def _gram(x, y, chunks={chunks}):
    """x @ y.T with the contraction in `chunks` parts (experiments/gram_variants.py)."""
    k = x.shape[-1]
    kc = -(-k // chunks)
    xp = jnp.pad(x, ((0, 0), (0, kc * chunks - k))).reshape(x.shape[0], chunks, kc)
    yp = jnp.pad(y, ((0, 0), (0, kc * chunks - k))).reshape(y.shape[0], chunks, kc)
    return jax.lax.optimization_barrier(jnp.einsum("ick,jck->cij", xp, yp)).sum(0)
'''
MUL_REDUCE = '''def _gram(x, y):
    """x @ y.T as a broadcast multiply and a sum (experiments/gram_variants.py)."""
    return jnp.sum(x[:, None, :] * y[None, :, :], axis=-1)
'''
GRAMS = {"gram_splitk8": SPLIT_K.format(chunks=8), "gram_splitk16": SPLIT_K.format(chunks=16),
         "gram_mulreduce": MUL_REDUCE}
XLA_FLAG = ('import os as _os\n_os.environ["XLA_FLAGS"] = (_os.environ.get("XLA_FLAGS", "")'
            ' + " --xla_gpu_triton_gemm_any=true").strip()\n')


def main(rev: str) -> None:
    for name, helper in GRAMS.items():
        newton = archive(rev, name) / "snake_mjx/solver/newton.py"
        text = newton.read_text()
        if text.count(ROBOT_BLOCK) != 1 or text.count(CORRECTION) != 1:
            raise SystemExit("error: newton.arrow_hessian_solve is another version")
        text = text.replace(ROBOT_BLOCK, "    a = m_rr + _gram(weighted_t, rows.jac_robot_t)  # (nr, nr)\n")
        text = text.replace(CORRECTION, "        schur = a - _gram(coupling_groups / c[group_block], coupling_groups)\n")
        text = text.replace("def arrow_hessian_solve(", helper + "\n\ndef arrow_hessian_solve(", 1)
        newton.write_text(text)
        print(f"wrote {newton.parents[2]}")
    init = archive(rev, "xla_triton_gemm_any") / "snake_mjx/__init__.py"
    init.write_text(XLA_FLAG + init.read_text())
    print(f"wrote {init.parents[1]}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    main(sys.argv[1])
