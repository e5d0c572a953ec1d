"""The searches committed in experiments/results resume: each config.toml (saved under an older
config schema) loads, its newest checkpoint restores into this version's search state, and the
restored state is the one its files describe (generations, best f and parameters). No
simulation: a resumed search would go on from exactly this state."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from snake_mjx.config.files import load
from snake_mjx.optim import engine
from snake_mjx.optim.checkpoint import Checkpoints
from snake_mjx.optim.search import run_dirs

RESULTS = Path(__file__).resolve().parents[1] / "experiments" / "results"
SEARCHES = sorted(p.parent for p in RESULTS.glob("*/checkpoints") if (p.parent / "config.toml").exists())


def test_there_are_committed_searches():
    assert SEARCHES, "no committed search with a checkpoint"


@pytest.mark.parametrize("folder", SEARCHES, ids=lambda p: p.name)
def test_a_committed_search_restores_as_its_files_say(folder):
    cfg = load(folder / "config.toml")
    ckpt = Checkpoints(folder / "checkpoints", cfg.run.keep_checkpoints)
    try:
        step, tree = ckpt.latest()
    finally:
        ckpt.close()
    state, history = engine.from_tree(tree, cfg.ga)
    generations = np.asarray(engine.generation(state))
    assert np.all(generations == step) and history.shape[1] == step
    params, best_f = (np.asarray(x) for x in engine.best_params(state, cfg.ga))
    names = [f"run_{cfg.run.seed + i}" for i in range(cfg.run.runs)]
    for i, d in enumerate(run_dirs(folder, names)):
        best = json.loads((d / "best.json").read_text())
        if best["generation"] < step:  # best.json is at least as new as the checkpoint
            assert best["f"] == pytest.approx(float(best_f[i]), rel=1e-6)
            assert best["W_t-p"] == pytest.approx(float(params[i][0]), abs=1e-6)
