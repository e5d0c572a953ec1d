"""`make figures`: every figure and table of docs/results.md from result files alone."""

from __future__ import annotations

import csv
import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np

from snake_mjx.control.cpg import PARAM_NAMES

ROOT = Path(__file__).resolve().parents[1]


def load_figures():
    spec = importlib.util.spec_from_file_location("figures", ROOT / "experiments" / "figures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def write_validation(folder: Path, rows: list[list]) -> None:
    """validate.py's validation.csv in `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "validation.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["params", "feedback", "floor", "run", "f", "V", "P", "displacement", "diverged"])
        w.writerows(rows)


def make_fixture(results: Path, rng) -> dict:
    """Small results in the layout the experiments write: 2 seeds per floor, a validation matrix."""
    bests = {}
    for floor in ("soft", "hard"):
        for seed in (0, 1):
            d = results / f"search_{floor}" / f"run_{seed}"
            d.mkdir(parents=True)
            f = np.sort(rng.uniform(100, 1000, 5))[::-1]
            rows = ["generation,best_f,mean_f,worst_f,best_V,best_P,diverged"]
            rows += [f"{g},{f[g]},{f[g] * 2},{f[g] * 3},0.01,5.0,0" for g in range(5)]
            (d / "history.csv").write_text("\n".join(rows) + "\n")
            rec = {k: float(rng.uniform(0, 0.2)) for k in PARAM_NAMES} | {"f": float(f[-1]), "V": 0.01,
                                                                          "P": 5.0, "generation": 4}
            (d / "best.json").write_text(json.dumps(rec))
            bests[(floor, seed)] = rec
    names = ["alpha", "beta", "alpha'", "beta'", "paper alpha", "paper beta", "paper alpha'",
             "paper beta'", "before search"]
    write_validation(results, [[n, "'" not in n, floor, r, rng.uniform(100, 900), 0.02, 3.0, 0.6, False]
                               for n in names for floor in ("soft", "hard") for r in range(3)])
    # a search sweep, a robust gait and alpha over two soft floors and the hard one
    floors = [("soft", "1000", "1"), ("soft", "100000", "1"), ("hard", "", "1")]
    for name, extra in (("sweep_search", "generations"), ("sweep_eval_robust", "f_std"),
                        ("sweep_cpu_eval_alpha", "f_std")):
        (results / name).mkdir()
        params = ",".join(PARAM_NAMES) if extra == "generations" else ""
        lines = [f"kind,E,friction,f_mean,V_mean,P_mean,{extra}" + (f",{params}" if params else "")]
        lines += [f"{k},{E},{mu},{rng.uniform(600, 2000):.3f},0.2,500,{3 if params else 50}"
                  + ("," + ",".join(f"{x:.3f}" for x in rng.uniform(-1, 2, 10)) if params else "")
                  for k, E, mu in floors]
        (results / name / "sweep.csv").write_text("\n".join(lines) + "\n")
    # the matrix on the hard floor alone, from another search (validate.py --floors hard)
    # (its last rows: the soft T = 30 s search's best, appended under its own name)
    write_validation(results / "validation_hard_rolling_T30",
                     [[n, "'" not in n, "hard", r, 1000.0 + r, 0.1, 500.0, 3.0, r == 1 and n == "beta"]
                      for n in names for r in range(2)] +
                     [["alpha T30", True, "hard", r, 3000.0 + r, 0.1, 400.0, 3.0, False] for r in range(2)])
    # the matrix on the soft floor alone with both T = 30 s searches (Figure 14 at T = 30 s)
    write_validation(results / "validation_soft_T30_searches",
                     [[n, "'" not in n, "soft", r, 2000.0 + r, 0.05, 300.0, 1.5, False] for n in names for r in range(2)])
    # a plain-MuJoCo re-run (experiments/check_in_c.py), one of its runs diverged
    runs = [{"run": r, "f": 900.0 + r, "displacement": 1.0} for r in range(2)] + [
        {"run": 2, "f": None, "diverged_at_s": 9.8}]
    (results / "check_in_c_fixture.json").write_text(json.dumps(
        {"params": "x.json", "label": "fixture gait", "floor": "hard", "feedback": True, "duration": 30.0,
         "contacts": {"condim": 6, "torsional_friction": 0.0, "rolling_friction": 1e-3}, "runs": runs}))
    # an evaluate CLI result (python -m snake_mjx.evaluate --set sim.timestep=0.004 --out), one run diverged
    (results / "evaluate_fixture.json").write_text(json.dumps(
        {"floor": "soft", "feedback": False, "duration": 30.0, "seed": 0,
         "model_overrides": {"sim": {"timestep": 0.004}}, "runs": [
            {"f": 1000.0 + 2 * r, "V": 0.1, "P": 500.0, "displacement": 3.0, "W": 1.5e4, "diverged": False}
            for r in range(2)] + [{"f": float("inf"), "V": 0.0, "P": 0.0, "displacement": 0.0, "W": 0.0,
                                   "diverged": True}]}))
    # the soft floor's matrix at T = 30 s, condition by condition with the evaluate CLI
    for stem, f0 in (("alpha", 2000.0), ("beta", 9000.0), ("before_search", 5000.0)):
        (results / f"evaluate_{stem}_soft_T30_cpu.json").write_text(json.dumps(
            {"floor": "soft", "feedback": True, "duration": 30.0, "seed": 0, "runs": [
                {"f": f0 + 10 * r, "V": 0.05, "P": 500.0, "displacement": 1.5, "W": 1.5e4, "diverged": False}
                for r in range(3)]}))
    lp = np.cumsum(rng.normal(0, 0.01, (40, 15, 3)), 0)
    np.savez(results / "top_view_traces.npz", dt=np.float32(0.05),
             **{"soft/before search": lp, "soft/alpha": lp, "hard/before search": lp, "hard/beta": lp})
    np.savez(results / "validation_hard_rolling_T30" / "top_view_traces.npz", dt=np.float32(0.05),
             **{"hard/before search": lp, "hard/beta": lp})
    return bests


def test_figures_regenerate_from_results_alone(tmp_path):
    rng = np.random.default_rng(0)
    results, figures = tmp_path / "results", tmp_path / "figures"
    bests = make_fixture(results, rng)
    doc = tmp_path / "results.md"
    shutil.copy(ROOT / "docs" / "results.md", doc)
    assert load_figures().main(["--results", str(results), "--figures", str(figures), "--doc", str(doc)]) == 0
    for name in ("fig11_convergence.png", "fig14_validation_ours.png", "fig14_validation_paper.png",
                 "fig12_13_top_views.png", "sweep_compare.png", "sweep_search/sweep_params.png",
                 "fig12_13_validation_hard_rolling_T30.png", "fig14_soft_T30.png", "fig14_T30_ours.png",
                 "fig14_T30_paper.png"):
        assert (figures / name).stat().st_size > 5000, name
    text = doc.read_text()
    soft_best = min((bests[("soft", s)] for s in (0, 1)), key=lambda r: r["f"])
    assert f"{soft_best['W_t-p']:.4f}" in text  # Table 1 holds the best soft seed's value
    assert "| alpha' |" in text and "| paper beta |" in text
    assert "| 3 | hard | paper beta | " in text  # the claims table, one row per comparison
    block = text.split("<!-- BEGIN generated:validation_hard_rolling_T30 -->")[1].split("<!-- END")[0]
    assert "f on soft" not in block and "| beta | 1000.0 ± 0.0 | 1000.0 | 1/1 |" in block  # hard only
    # Figure 14 at T = 30 s: the soft-only and hard-only matrices side by side, the hard floor's
    # alpha taken from its "alpha T30" rows (the T = 5 s alpha's rows left out)
    block = text.split("<!-- BEGIN generated:validation_T30 -->")[1].split("<!-- END")[0]
    assert "| alpha | 2000.5 ± 0.5 | 2000.5 | 2/2 |" in block and "| 3000.5 ± 0.5 | 3000.5 | 2/2 |" in block
    assert "alpha T30" not in block
    block = text.split("<!-- BEGIN generated:claims_T30 -->")[1].split("<!-- END")[0]
    # medians with bootstrap intervals, Cliff's delta (every beta run below every alpha run)
    assert "| 2 | hard | beta | 1000; 1000 [1000, 1000] | alpha | 3000; 3000 [3000, 3001] | -1.00 |" in block
    block = text.split("<!-- BEGIN generated:validation_soft_T30 -->")[1].split("<!-- END")[0]
    assert "f on hard" not in block and "| before search | 5010.0 ± 8.2 | 5010.0 | 3/3 |" in block
    assert "| alpha' |" not in block  # a condition without its file is left out
    block = text.split("<!-- BEGIN generated:claims_soft_T30 -->")[1].split("<!-- END")[0]
    assert "| 1 | soft | alpha | 2010; 2010 [2000, 2020] | before search | 5010; 5010 [5000, 5020] | -1.00 |" in block
    assert "| 2 | soft | alpha |" in block and "| 3 |" not in block  # claim 3 needs alpha'
    # the C re-runs: the diverged run is counted and left out of the mean
    assert "| fixture gait | `check_in_c_fixture` | 30 | condim 6, rolling 0.001 m | 900, 901, diverged | 900.5 ± 0.5; 900.5 | 2/3 | 1 |" in text
    assert ("| `evaluate_fixture` | soft | sim.timestep = 0.004 | off | 30 | 1000, 1002, diverged | 1001 ± 1; 1001 | "
            "0.1000 ± 0.0000 | 500.0 ± 0.0 | 2/3 | 1 |") in text
    block = text.split("<!-- BEGIN generated:sweeps -->")[1].split("<!-- END generated:sweeps -->")[0]
    sweep_rows = [line for line in block.splitlines() if line.startswith(("| 1,000 |", "| 100,000 |", "| hard |"))]
    assert len(sweep_rows) == 3 and all(line.count("|") == 5 for line in sweep_rows)  # E, search, 2 series
    # running it again gives the same page (blocks are replaced, not appended)
    assert load_figures().main(["--results", str(results), "--figures", str(figures), "--doc", str(doc)]) == 0
    assert doc.read_text() == text


def test_the_optimiser_comparison_is_a_table_and_a_figure(tmp_path):
    """compare_optimizers.py's outputs (histories, timing, rescored.json) -> docs/results.md's
    optimiser table and optimizers_soft.png; with none, the block says it has not run."""
    fig = load_figures()
    results, figures = tmp_path / "results", tmp_path / "figures"
    figures.mkdir()
    assert "Not run yet" in fig.optimizers_md(results) and fig.fig_optimizers(results, figures) is None
    bests = []
    for name, f0 in (("ga", 3000.0), ("cma_es", 2000.0)):
        d = results / "optimizers_soft" / name
        (d / "run_0").mkdir(parents=True)
        (d / "config.toml").write_text("[ga]\npopulation = 8\n")
        rows = ["generation,best_f,mean_f,worst_f,best_V,best_P,diverged"]
        rows += [f"{g},{f0 - 100 * g},{f0},{2 * f0},0.1,300,0" for g in range(4)]
        (d / "run_0" / "history.csv").write_text("\n".join(rows) + "\n")
        (d / "timing.csv").write_text("generation,seconds,includes_compile,device\n1,90,1,H100\n"
                                      "2,12,0,H100\n3,12,0,H100\n4,12,0,H100\n")
        bests.append({"optimizer": name, "run": "run_0", "f": [f0, f0 + 10, f0 + 20]})
    (results / "optimizers_soft" / "rescored.json").write_text(json.dumps({"runs": 3, "bests": bests}))
    text = fig.optimizers_md(results)
    # 4 generations of 8; device time 4 x 12 s (the compiled generation counted at the others' median)
    assert "| the paper's GA | 1 | 4 | 32 | 0.8 (H100) | 2700 | run_0: 3010 [" in text
    assert "| CMA-ES | 1 | 4 | 32 | 0.8 (H100) | 1700 | run_0: 2010 [" in text
    assert fig.fig_optimizers(results, figures).stat().st_size > 5000
