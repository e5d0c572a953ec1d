"""Variants of a commit's package for an A/B of the static-rows sites (bench_revisions.sh).

    python experiments/static_rows_variants.py REV      # e.g. bcf21c8
    bash experiments/bench_revisions.sh run OUT -- --floors soft --solvers Newton --batches 256 --steps 200 --no-c

Writes revisions/REV_<site>_scatter for each group of call sites of `solver/static_rows.py`
(`place`, `set_rows`): the commit's package with that group's rows written by `.at[].set`
again, as before the module existed, and every other site left as the commit has it. Sites go
by the calling module: assemble (`solver/arrow.py`: the Newton solve's robot-and-block
vectors), treepass (the tree passes), floor (the block slots' qpos, qvel and body_pos), servo
(`physics/sim.py`: the servo references' qvel); mass puts `arrow.mass_parts`' symmetric gather
back to a scatter into M's lower triangle. docs/performance.md's A/B table ran these for
bcf21c8. The patch is textual and checks that it applied; a commit whose code differs is refused.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

HOOK = '''
import sys as _sys
_SCATTER_SITES = {sites!r}  # experiments/static_rows_variants.py


def _caller_site():
    """The module that called place or set_rows (two frames up), by its last name."""
    return _sys._getframe(2).f_globals["__name__"].rsplit(".", 1)[-1]
'''
PLACE_SCATTER = '''    if _caller_site() in _SCATTER_SITES:
        out = None
        for index, values in parts:
            values = jnp.asarray(values)
            if out is None:
                out = jnp.zeros((n,) + values.shape[1:], values.dtype)
            out = out.at[np.asarray(index)].set(values)
        return out
'''
SET_ROWS_SCATTER = '''    if _caller_site() in _SCATTER_SITES:
        index = np.asarray(index)
        return base.at[index].set(jnp.asarray(values, base.dtype).reshape((index.size,) + base.shape[1:]))
'''
PLACE_AT = '    if not parts:\n        raise ValueError("place needs at least one (index, values) part")\n'
SET_ROWS_AT = '    n = base.shape[0]\n    index = _static_index(index, n, "set_rows")\n'
MASS_GATHER_START = "    index = np.full((nr, nr), M.shape[0])"
MASS_GATHER_END = "M[arrow.block_diag_adr]\n"
MASS_SCATTER = '''    lower = jnp.zeros((nr, nr), M.dtype).at[arrow.rr_row, arrow.rr_col].set(M[arrow.rr_adr])
    return lower + jnp.tril(lower, -1).T, M[arrow.block_diag_adr]
'''
# variant -> modules whose place/set_rows calls scatter; "mass" patches arrow.mass_parts instead
VARIANTS = {"assemble": {"arrow"}, "treepass": {"treepass"}, "floor": {"floor"}, "servo": {"sim"}, "mass": set()}


def patch_static_rows(text: str, sites: set[str]) -> str:
    for anchor in ("import numpy as np\n", PLACE_AT, SET_ROWS_AT):
        if text.count(anchor) != 1:
            raise SystemExit(f"error: static_rows.py has no single {anchor.strip()!r}: another version")
    text = text.replace("import numpy as np\n", "import numpy as np\n" + HOOK.format(sites=sites), 1)
    text = text.replace(PLACE_AT, PLACE_AT + PLACE_SCATTER, 1)
    return text.replace(SET_ROWS_AT, SET_ROWS_SCATTER + SET_ROWS_AT, 1)


def patch_mass_parts(text: str) -> str:
    start = text.find(MASS_GATHER_START)
    if start < 0:
        raise SystemExit("error: arrow.mass_parts has no symmetric gather: another version")
    end = text.index(MASS_GATHER_END, start) + len(MASS_GATHER_END)
    return text[:start] + MASS_SCATTER + text[end:]


def archive(rev: str, name: str) -> Path:
    """revisions/REV_NAME holding REV's package (`git archive`, as bench_revisions.sh prepare),
    emptied first."""
    root = Path("revisions") / f"{rev}_{name}"
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    subprocess.run(f"git archive {rev} snake_mjx | tar -x -C {root}", shell=True, check=True)
    return root


def main(rev: str) -> None:
    for name, sites in VARIANTS.items():
        root = archive(rev, f"{name}_scatter")
        rows = root / "snake_mjx/solver/static_rows.py"
        rows.write_text(patch_static_rows(rows.read_text(), sites))
        if name == "mass":
            arrow = root / "snake_mjx/solver/arrow.py"
            arrow.write_text(patch_mass_parts(arrow.read_text()))
        print(f"wrote {root}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    main(sys.argv[1])
