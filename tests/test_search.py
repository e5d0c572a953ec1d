"""The search loop and CLI : exact resume, interrupts, NaN individuals, bad input.

The loop tests use a cheap known objective (distance of the decoded parameters to a target), so
they test the GA state handling and not the physics; the CLI test at the end runs the real
rollout on the hard floor with a tiny population and a 1 s horizon.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.optim import engine
from snake_mjx.config import GAConfig, RunConfig, SearchConfig
from snake_mjx.config.files import ConfigError, dumps, loads
from snake_mjx.optim.search import Search
from snake_mjx.search import main

TARGET = jnp.array([1.2, 0.4, 0.8, 1.6, 0.1, 1.9, 0.05, -0.1, 0.15, -0.05])


def quadratic(params, keys, noise=1e-3):
    """f = 1 + squared distance to TARGET, plus a little seeded noise (so keys matter)."""
    f = 1.0 + jnp.sum((params - TARGET) ** 2, -1)
    f = f + noise * jax.vmap(jax.vmap(jax.random.uniform))(keys)
    return engine.Fitness(f, 1.0 / f, jnp.sum(params, -1), jnp.zeros(f.shape, bool), jnp.zeros(f.shape, bool))


def cfg_of(generations=6, population=16, runs=1, every=2) -> SearchConfig:
    return SearchConfig(ga=GAConfig(population=population, generations=generations,
                                    truncation_rank=population // 2),
                        run=RunConfig(runs=runs, checkpoint_every=every))


def run(cfg, out, objective=quadratic, **kw) -> int:
    return Search(cfg, out, objective=objective, log=lambda m: None, **kw).run()


def files(out: Path, names=("history.csv", "best.json")) -> dict:
    return {n: (out / n).read_text() for n in names}


def test_search_improves_and_best_never_worsens(tmp_path):
    exact = lambda p, k: quadratic(p, k, noise=0.0)  # noqa: E731
    assert run(cfg_of(generations=12), tmp_path, objective=exact) == 0
    h = np.loadtxt(tmp_path / "history.csv", delimiter=",", skiprows=1)
    assert h.shape == (12, len(engine.HISTORY_FIELDS))
    best_so_far = np.minimum.accumulate(h[:, 1])
    assert np.all(np.diff(h[:, 1]) <= 0)  # elitism: the best of a generation never gets worse
    assert best_so_far[-1] - 1 < 0.5 * (h[0, 1] - 1)  # distance to the target halved
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["f"] == pytest.approx(best_so_far.min(), rel=1e-6)


def test_internal_genes_reach_best_json_and_load_back(tmp_path):
    """--internal-genes: 15 genes per individual, best.json names all 15, and it loads as a
    parameter file of 15 values (snake_mjx.evaluate --params)."""
    from snake_mjx.control.cpg import INTERNAL_NAMES
    from snake_mjx.control.params import load_params

    target = jnp.concatenate([TARGET, jnp.array([5.0, 3.0, 0.2, 0.4, 1.0])])
    seen = []

    def objective(params, keys):
        seen.append(params.shape)
        f = 1.0 + jnp.sum((params - target) ** 2, -1)
        return engine.Fitness(f, 1.0 / f, jnp.sum(params, -1), jnp.zeros(f.shape, bool), jnp.zeros(f.shape, bool))

    cfg = dataclasses.replace(cfg_of(generations=3), ga=dataclasses.replace(cfg_of().ga, internal_genes=True))
    assert run(cfg, tmp_path, objective=objective) == 0
    assert seen[0][-1] == 15
    best = json.loads((tmp_path / "best.json").read_text())
    assert all(k in best for k in INTERNAL_NAMES) and 1.0 <= best["beta"] <= 10.0
    assert load_params(tmp_path / "best.json").shape == (15,)
    assert loads(dumps(cfg)) == cfg


def test_resume_is_exact(tmp_path):
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert run(cfg_of(generations=6, runs=2), straight) == 0
    assert run(cfg_of(generations=3, runs=2), split) == 0
    assert run(cfg_of(generations=6, runs=2), split) == 0  # continues from the checkpoint at 3
    for name in ("run_0", "run_1"):
        assert files(straight / name) == files(split / name)
    assert len((split / "run_0" / "history.csv").read_text().splitlines()) == 7
    # one compiled generation served all three searches: the fresh state, its successors and
    # the restored checkpoint (a weakly typed or uncommitted state would compile it again)
    cfg = cfg_of(generations=6, runs=2)
    assert engine.make_generation(cfg.ga, quadratic, (0, 1))._cache_size() == 1


def slow_quadratic(params, keys):
    """The quadratic problem, taking ~0.25 s per generation on the host (so a signal can land
    in the middle of one)."""

    def sleep(x):
        import time

        time.sleep(0.25)
        return x

    f = quadratic(params, keys)
    return f._replace(f=jax.pure_callback(sleep, jax.ShapeDtypeStruct(f.f.shape, f.f.dtype), f.f))


def test_sigterm_mid_generation_checkpoints_and_resumes_exactly(tmp_path):
    straight, cut = tmp_path / "straight", tmp_path / "cut"
    cfg = cfg_of(generations=8, every=100)  # no periodic checkpoint: only the interrupt writes one
    assert run(cfg, straight) == 0
    timers = []

    def log(message):  # 0.1 s into the generation after the second one: mid-generation
        if message.startswith("gen    2/") and not timers:
            timers.append(threading.Timer(0.1, os.kill, (os.getpid(), signal.SIGTERM)))
            timers[0].start()

    code = Search(cfg, cut, objective=slow_quadratic, log=log).run()
    timers[0].join()
    assert code == 143
    done = len((cut / "history.csv").read_text().splitlines()) - 1
    # generation 3 was running: dropped if the device was still at work (asynchronous dispatch),
    # kept if the CPU ran it synchronously and it had finished when the loop saw the signal
    assert done in (2, 3)
    assert sorted(p.name for p in (cut / "checkpoints").iterdir() if p.name.isdigit()) == [str(done)]
    assert run(cfg, cut, objective=slow_quadratic) == 0
    assert files(straight) == files(cut)


def test_nan_individual_ranks_last_and_the_run_goes_on(tmp_path):
    def with_nan(params, keys):
        fit = quadratic(params, keys)
        return fit._replace(f=fit.f.at[:, 0].set(jnp.nan), diverged=fit.diverged.at[:, 0].set(True))

    assert run(cfg_of(generations=5), tmp_path, objective=with_nan) == 0
    h = np.loadtxt(tmp_path / "history.csv", delimiter=",", skiprows=1)
    assert np.all(h[:, 6] == 1)  # one diverged individual per generation, counted
    assert np.all(np.isfinite(h[:, 1:6]))  # statistics over the others
    best = json.loads((tmp_path / "best.json").read_text())
    assert np.isfinite(best["f"]) and best["f"] == pytest.approx(h[:, 1].min(), rel=1e-6)


def test_lost_contacts_are_counted_apart_from_the_diverged(tmp_path):
    """An individual that lost a contact with force (f = inf, Fitness.lost_contacts) is counted
    among the diverged and again in `lost_contacts`, in history.csv and the progress line; a
    checkpoint written before that column existed resumes with it unknown (NaN)."""
    def losing(params, keys):
        fit = quadratic(params, keys)
        lost = jnp.zeros(fit.f.shape, bool).at[:, :2].set(True)  # two lost contacts,
        inf = lost.at[:, 2].set(True)  # and one more went non-finite
        return fit._replace(f=jnp.where(inf, jnp.inf, fit.f), diverged=inf, lost_contacts=lost)

    col = {k: i for i, k in enumerate(engine.HISTORY_FIELDS)}
    messages = []
    cfg = cfg_of(generations=2, every=1)
    assert Search(cfg, tmp_path / "a", objective=losing, log=messages.append).run() == 0
    h = np.loadtxt(tmp_path / "a" / "history.csv", delimiter=",", skiprows=1)
    assert np.all(h[:, col["diverged"]] == 3) and np.all(h[:, col["lost_contacts"]] == 2)
    assert any("diverged 3 (2 lost contacts)" in m for m in messages)
    # the same search's checkpoint as an older snake_mjx wrote it: a history of 7 columns
    from snake_mjx.optim.checkpoint import Checkpoints

    ckpt = Checkpoints(tmp_path / "a" / "checkpoints", cfg.run.keep_checkpoints)
    generation, tree = ckpt.latest()
    old = Checkpoints(tmp_path / "b" / "checkpoints", cfg.run.keep_checkpoints)
    old.save(generation, {**tree, "history": tree["history"][..., :col["lost_contacts"]]})
    ckpt.close()
    old.close()
    reread = Checkpoints(tmp_path / "b" / "checkpoints", cfg.run.keep_checkpoints)
    _, history = engine.from_tree(reread.latest()[1], cfg.ga)
    reread.close()
    assert history.shape == (1, 2, len(engine.HISTORY_FIELDS)) and np.all(np.isnan(history[..., -1]))
    assert run(cfg_of(generations=3, every=1), tmp_path / "b", objective=losing) == 0
    rows = (tmp_path / "b" / "history.csv").read_text().splitlines()
    assert rows[0].endswith(",diverged,lost_contacts") and rows[1].endswith(",3,nan") and rows[3].endswith(",3,2")
    np.testing.assert_array_equal(np.loadtxt(tmp_path / "b" / "history.csv", delimiter=",", skiprows=1)[:2, :-1],
                                  h[:, :-1])  # the resumed search is the same one


def test_config_file_round_trip_and_errors():
    cfg = SearchConfig()
    assert loads(dumps(cfg)) == cfg
    with pytest.raises(ConfigError, match="unknown config key ga.popsize"):
        loads("[ga]\npopsize = 3\n")
    with pytest.raises(ConfigError, match="unknown config section"):
        loads("[gaa]\npopulation = 3\n")
    with pytest.raises(ConfigError, match="ga.population must be an integer"):
        loads("[ga]\npopulation = 3.5\n")


@pytest.mark.parametrize("section, key, old, new", [
    ("sim", "newton_hessian", "dense", "arrow"), ("sim", "solver_loop", "while", "auto"),
    ("sim", "line_search", "zoom", "auto"), ("sim", "schur_solve", "cholesky", "auto"),
    ("sim", "max_contact_points", 0, 384), ("sim", "cap_overflow", "scored", "diverged"),
    ("floor", "slots_overflow", "scored", "diverged")])
def test_saved_config_from_before_a_new_field_keeps_its_old_value(section, key, old, new):
    """A run saved before `sim.newton_hessian` existed ran MJX's dense solve, and one saved before
    the solver choices became "auto" ran MJX's loops, and one saved before the default contact
    cap ran every contact, scored as simulated, and one saved before the slots' check scored a
    run that lost contacts at the slots as simulated: each must resume with what it ran; a
    hand-written config without the key gets the new default. Saved files of those versions
    state no schema_version (version 1)."""
    old_text = "\n".join(line for line in dumps(SearchConfig()).splitlines()
                         if not line.startswith((key, "schema_version")))
    assert getattr(getattr(loads(old_text), section), key) == old
    # a file of the schema version that added the key, without it, is a hand edit: the default
    from snake_mjx.config.files import ADDED_IN

    added = next(v for v, keys in ADDED_IN.items() if (section, key) in keys)
    version_before = old_text.replace("\n", f"\nschema_version = {added - 1}\n", 1)
    assert getattr(getattr(loads(version_before), section), key) == old  # e.g. a schema-8 run
    same_version = old_text.replace("\n", f"\nschema_version = {added}\n", 1)
    assert getattr(getattr(loads(same_version), section), key) == new
    assert getattr(getattr(loads("[sim]\niterations = 4\n"), section), key) == new
    assert getattr(getattr(loads(dumps(SearchConfig())), section), key) == new


def test_saved_auto_resumes_with_what_it_meant_on_the_backend():
    """A GPU run saved with line_search "auto" under schema 9 ran the sorted exact search (auto's
    GPU choice then), so resumed on the GPU it keeps "exact"; on the CPU "auto" meant zoom then as
    now, so it stays "auto"; a schema-10 file, a file read with no backend (nothing runs it) and a
    hand-written config keep "auto"; an explicit choice is never touched."""
    from snake_mjx.config.files import AUTO_BEFORE

    assert AUTO_BEFORE[10] == {"gpu": {("sim", "line_search"): "exact"}}
    saved = dumps(SearchConfig())
    assert 'line_search = "auto"' in saved and "schema_version = 10" in saved
    v9 = saved.replace("schema_version = 10", "schema_version = 9")
    assert loads(v9, backend="gpu").sim.line_search == "exact"
    assert loads(v9, backend="gpu").sim.resolved("gpu").line_search == "exact"
    assert loads(v9, backend="cpu").sim.line_search == "auto"
    assert loads(v9).sim.line_search == "auto"
    assert loads(saved, backend="gpu").sim.line_search == "auto"
    assert loads(saved, backend="gpu").sim.resolved("gpu").line_search == "exact_fused"
    assert loads("[sim]\niterations = 4\n", backend="gpu").sim.line_search == "auto"
    explicit = v9.replace('line_search = "auto"', 'line_search = "zoom"')
    assert loads(explicit, backend="gpu").sim.line_search == "zoom"
    # the other "auto" choices did not change their meaning: they stay "auto"
    assert loads(v9, backend="gpu").sim.schur_solve == "auto"


def test_a_re_run_continues_an_old_gpu_search_with_the_choice_it_ran(tmp_path, monkeypatch):
    """Re-running the same command (no --resume) on a GPU over a search saved with "auto" under
    schema 9 goes on with "exact", what that search ran, not with today's GPU choice; the same
    after a resume has rewritten its config.toml at schema 10 with "exact"; an explicit choice
    that differs from the saved one is refused; on the CPU "auto" stays "auto"."""
    import jax

    from snake_mjx import cli
    from snake_mjx.config.files import apply
    from snake_mjx.optim.search import check_saved_config
    from snake_mjx.search import parser

    (tmp_path / "config.toml").write_text(
        dumps(SearchConfig()).replace("schema_version = 10", "schema_version = 9"))
    assert check_saved_config(tmp_path, SearchConfig()).sim.line_search == "auto"  # the tests' CPU
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    cfg = check_saved_config(tmp_path, SearchConfig())
    assert cfg.sim.line_search == "exact" and cfg.sim.resolved("gpu").line_search == "exact"
    assert cfg.sim.schur_solve == "auto"  # its "auto" meant the same then
    for resume in ([], ["--resume"]):  # the command line's paths
        assert cli.resolve(parser().parse_args(["--out", str(tmp_path)] + resume)).sim.line_search == "exact"
    (tmp_path / "config.toml").write_text(dumps(cfg))  # what a resumed search writes back
    assert check_saved_config(tmp_path, SearchConfig()).sim.line_search == "exact"
    with pytest.raises(ConfigError, match="sim.line_search"):
        check_saved_config(tmp_path, apply(SearchConfig(), {"sim": {"line_search": "exact_fused"}}))


@pytest.mark.parametrize("path", sorted((Path(__file__).parents[1] / "experiments" / "configs").glob("*.toml")),
                         ids=lambda p: p.name)
def test_every_experiment_config_loads(path):
    """A typo in an experiment's config would otherwise first show on a device machine."""
    from snake_mjx.config.files import load

    cfg = load(path)
    assert loads(dumps(cfg)) == cfg


def test_every_committed_checkpoint_continues_with_its_config(tmp_path):
    """experiments/search_floor.sh NAME continues experiments/results/search_NAME/ from its
    committed checkpoint with experiments/configs/(NAME|repro_NAME).toml and --runs 3: the saved
    config must be that config (a default that changed since it ran is pinned in the file), and
    the checkpoint must read back into that config's optimiser state."""
    import shutil

    from snake_mjx.config.files import apply, load
    from snake_mjx.optim import engine
    from snake_mjx.optim.checkpoint import Checkpoints
    from snake_mjx.optim.search import check_saved_config

    experiments = Path(__file__).parents[1] / "experiments"
    committed = sorted(d for d in (experiments / "results").glob("search_*") if (d / "checkpoints").is_dir())
    assert committed  # the committed T = 30 s soft search at least
    for dest in committed:
        name = dest.name[len("search_"):]
        config = experiments / "configs" / f"{name}.toml"
        config = config if config.exists() else experiments / "configs" / f"repro_{name}.toml"
        cfg = apply(load(config), {"run": {"runs": 3}})
        check_saved_config(dest, cfg)
        copy = shutil.copytree(dest / "checkpoints", tmp_path / name)  # orbax may tidy what it opens
        ckpt = Checkpoints(copy, cfg.run.keep_checkpoints)
        try:
            restored = ckpt.latest()
        finally:
            ckpt.close()
        assert restored is not None, f"{dest}/checkpoints does not read back"
        generation, tree = restored
        _, history = engine.from_tree(tree, cfg.ga)
        assert history.shape == (3, generation, len(engine.HISTORY_FIELDS))


def digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("argv, message", [
    (["--set", "ga.popsize=3"], "unknown config key ga.popsize"),
    (["--population", "-4"], "population must be at least 2"),
    (["--population", "8", "--set", "ga.truncation_rank=9"], "truncation_rank k_t must be in 1..population"),
    (["--floor", "mud"], "floor kind must be 'soft' or 'hard'"),
    (["--seed", "1"], "holds a search with another config (differs in run.seed)"),
    (["--resume", "--duration", "2"], "differs in objective.duration"),
])
def test_bad_input_exits_nonzero_with_one_line_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    out.mkdir()
    (out / "config.toml").write_text(dumps(SearchConfig()))
    (out / "history.csv").write_text("keep me\n")
    before = digest(out)
    code = main(argv + ["--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code != 0
    assert len(err.splitlines()) == 1 and message in err, err
    assert digest(out) == before


def test_out_that_is_a_file_is_one_error_line(tmp_path, capsys):
    target = tmp_path / "notes.txt"
    target.write_text("mine\n")
    assert main(["--out", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "is a file" in err[0]
    assert target.read_text() == "mine\n"


def test_resume_without_a_search_is_an_error(tmp_path, capsys):
    assert main(["--resume", "--out", str(tmp_path / "nothing")]) == 2
    assert "holds no search" in capsys.readouterr().err
    assert not (tmp_path / "nothing").exists()


def test_first_log_line_names_the_solver_choices_that_run(tmp_path):
    """On either floor (both run the arrow solve) the search says which Newton
    loop and line search its "auto" defaults became on this backend (MJX's own on the CPU) and
    how the Schur complement is solved; with MJX's own step there is no arrow solve to name."""
    import dataclasses

    from snake_mjx.config import FloorConfig, SimConfig

    arrow = "on cpu:0, Newton loop while, line search zoom, Schur solve cholesky"
    soft = dataclasses.replace(cfg_of(generations=1), floor=FloorConfig(kind="soft"))
    hard = cfg_of(generations=1)
    dense = dataclasses.replace(hard, sim=SimConfig(newton_hessian="dense"))
    for k, (cfg, ending) in enumerate(((soft, arrow), (hard, arrow), (dense, "on cpu:0"))):
        messages = []
        assert Search(cfg, tmp_path / str(k), objective=quadratic, log=messages.append).run() == 0
        assert messages[0].startswith(f"search (ga): 1 run(s) x 16 individuals on the {cfg.floor.kind} floor")
        assert messages[0].endswith(ending), messages[0]


def test_corrupt_checkpoint_falls_back_to_the_previous(tmp_path):
    cfg = cfg_of(generations=4, every=2)
    assert run(cfg, tmp_path) == 0  # checkpoints at 2 and 4
    newest = tmp_path / "checkpoints" / "4"
    for p in newest.rglob("*"):
        if p.is_file():
            p.write_bytes(b"\0garbage")  # truncated/corrupt
    messages = []
    cfg6 = cfg_of(generations=6, every=2)
    assert Search(cfg6, tmp_path, objective=quadratic, log=messages.append).run() == 0
    assert any("checkpoint" in m and "unreadable" in m for m in messages), messages
    assert any("resuming" in m and "generation 2" in m for m in messages), messages
    straight = tmp_path.parent / (tmp_path.name + "_straight")
    assert run(cfg6, straight) == 0
    assert files(straight) == files(tmp_path)  # generations 3-4 were redone identically


def test_cli_end_to_end_on_the_hard_floor(tmp_path):
    """The real rollout: every output file is written, and re-running continues the search."""
    out = tmp_path / "cli"
    # the test run's compilation cache (conftest.py): the second run compiles nothing, and the
    # top view's traced rollout is the same program as tests/test_render.py's reference rollout
    env = dict(os.environ)
    def cmd(generations, *extra):
        return [sys.executable, "-m", "snake_mjx.search", "--population", "4", "--generations",
                str(generations), "--duration", "1", "--out", str(out), *extra]

    r = subprocess.run(cmd(2), capture_output=True, text=True, env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = [ln for ln in r.stdout.splitlines() if "gen " in ln and "best f" in ln]
    assert len(lines) == 2 and "ETA" in lines[-1]
    for name in ("history.csv", "best.json", "config.toml", "convergence.png", "top_view.png"):
        assert (out / name).stat().st_size > 0, name
    best = json.loads((out / "best.json").read_text())
    assert set(best) >= {"W_t-p", "F_y-b", "f", "V", "P", "generation"}
    assert np.isfinite(best["f"]) and best["V"] > 0
    r = subprocess.run(cmd(3, "--no-top-view"), capture_output=True, text=True, env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "resuming" in r.stdout
    assert len((out / "history.csv").read_text().splitlines()) == 4


def test_evaluations_score_each_individual_as_the_mean_of_k_draws(tmp_path):
    """run.evaluations = k: an objective that is pure noise (f uniform in [1, 2] per draw) gives
    a generation's best near 1 with one draw (the luckiest of 16) and near the mean 1.5 with 32
    draws each; a draw that diverged makes the individual's f inf."""

    def noise(params, keys):
        f = 1.0 + jax.vmap(jax.vmap(jax.random.uniform))(keys)
        return engine.Fitness(f, 1.0 / f, jnp.ones_like(f), jnp.zeros(f.shape, bool), jnp.zeros(f.shape, bool))

    best = {}
    for k in (1, 32):
        cfg = dataclasses.replace(cfg_of(generations=2), run=RunConfig(evaluations=k))
        assert run(cfg, tmp_path / str(k), objective=noise) == 0
        best[k] = np.loadtxt(tmp_path / str(k) / "history.csv", delimiter=",", skiprows=1)[:, 1]
    assert np.all(best[1] < 1.3) and np.all(np.abs(best[32] - 1.5) < 0.15)

    def one_bad_draw(params, keys):
        fit = noise(params, keys)
        bad = jnp.zeros(fit.f.shape, bool).at[:, 0].set(True)  # draw 0 of individual 0 diverges
        return fit._replace(f=jnp.where(bad, jnp.nan, fit.f), diverged=bad)

    fit = engine.repeated(one_bad_draw, 4)(jnp.zeros((1, 3, 10)), jax.random.split(jax.random.PRNGKey(0), 3)[None])
    assert not np.isfinite(fit.f[0, 0]) and bool(fit.diverged[0, 0])
    assert np.all(np.isfinite(fit.f[0, 1:])) and not np.any(fit.diverged[0, 1:])


def test_patience_stops_a_converged_search_and_a_resumed_one_stays_stopped(tmp_path):
    """run.patience: a search whose best stopped improving ends early (after min_generations),
    checkpointed, and running it again does nothing more; without patience it runs them all."""
    flat = lambda p, k: engine.Fitness(jnp.ones(p.shape[:2]), jnp.ones(p.shape[:2]),  # noqa: E731
                                       jnp.ones(p.shape[:2]), jnp.zeros(p.shape[:2], bool),
                                       jnp.zeros(p.shape[:2], bool))
    cfg = dataclasses.replace(cfg_of(generations=30), run=RunConfig(patience=3, min_generations=5))
    messages = []
    assert Search(cfg, tmp_path / "p", objective=flat, log=messages.append).run() == 0
    h = np.loadtxt(tmp_path / "p" / "history.csv", delimiter=",", skiprows=1)
    assert len(h) == 5 and any("stopping at generation 5" in m for m in messages)
    assert (tmp_path / "p" / "checkpoints" / "5").is_dir()
    assert run(cfg, tmp_path / "p", objective=flat) == 0
    assert len(np.loadtxt(tmp_path / "p" / "history.csv", delimiter=",", skiprows=1)) == 5
    # an improving search is not stopped
    exact = lambda p, k: quadratic(p, k, noise=0.0)  # noqa: E731
    cfg = dataclasses.replace(cfg_of(generations=8), run=RunConfig(patience=3, min_generations=2))
    assert run(cfg, tmp_path / "q", objective=exact) == 0
    assert len(np.loadtxt(tmp_path / "q" / "history.csv", delimiter=",", skiprows=1)) >= 6
