"""`python -m snake_mjx.search`: search of CPG parameters (the GA of Sec. 4.2) on a floor.

Without arguments it runs a small real search (hard floor, 32 individuals, 12 generations,
T = 4 s; about 3 minutes on a 2-core CPU, seconds per generation on a GPU, which JAX uses when
present). The paper's setup is `--config experiments/configs/paper_soft.toml`.

While it runs it prints one line per generation. In --out it keeps:
  history.csv      one row per generation: best, mean and worst f, best V and P, diverged count
                   and how many of those lost contacts (cap or block slots)
  best.json        the best parameters (Table 1 keys) with f, V, P and the generation found
  config.toml      the fully resolved configuration
  convergence.png  f over generations (Figure 11 style)
  top_view.png     the best individual's links seen from above (Figures 12-13 style), at the end
  checkpoints/     orbax checkpoints of the whole GA state every N generations (the last k)
With --runs R > 1 (seeds seed .. seed+R-1, simulated together) each run has these files in
run_<seed>/ and convergence.png shows all runs.

Re-running into the same --out continues from its latest checkpoint (--resume requires one);
Ctrl-C or SIGTERM writes a checkpoint of the last finished generation before exiting.

    python -m snake_mjx.search --floor soft --population 64 --generations 50 --out runs/soft
"""

from __future__ import annotations

import snake_mjx  # noqa: F401  (XLA flags before jax)

import sys
from pathlib import Path

from snake_mjx import cli
from snake_mjx.config.files import ConfigError
from snake_mjx.optim.search import Search
from snake_mjx.viz.gait import search_report


def parser():
    p = cli.parser("python -m snake_mjx.search", __doc__)
    p.add_argument("--floor", help="soft or hard (floor.kind)")
    cli.add_config_arguments(p)
    p.add_argument("--floors", help="robust objective: Young's moduli (Pa) of several soft floors, "
                                    "e.g. 3e3,8.75e3,3e4, every individual scored on all (run.floor_E)")
    p.add_argument("--aggregate", choices=("mean", "max"), help="f over --floors: mean or worst case")
    p.add_argument("--out", default="runs/search", help="output folder (default runs/search)")
    p.add_argument("--no-top-view", action="store_true", help="skip the final top-view rollout")
    return p


def main(argv=None) -> int:
    a = parser().parse_args(argv)
    from snake_mjx.optim import sharding

    sharding.initialize()  # multi-host when the cluster variables are set (docs/scaling.md)
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        return cli.fail(f"--out {out} is a file, not a folder: choose a folder to write the search into")
    try:
        cfg = cli.resolve(a)
    except ConfigError as e:
        return cli.fail(str(e))
    if a.resume and not (out / "checkpoints").is_dir():
        return cli.fail(f"--resume: {out} has no checkpoints to resume from")
    search = Search(cfg, out, report=search_report(top_view=not a.no_top_view))
    if a.resume and search.cfg.ga.generations <= _checkpoint_generation(out):
        print(f"nothing to do: {out} already has {cfg.ga.generations} generations "
              f"(raise --generations to go on)")
    return search.run()


def _checkpoint_generation(out: Path) -> int:
    steps = [int(p.name) for p in (out / "checkpoints").iterdir() if p.name.isdigit()]
    return max(steps, default=0)


if __name__ == "__main__":
    sys.exit(main())
