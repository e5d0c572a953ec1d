"""Every figure and table of docs/results.md from the committed result files (`make figures`).

Reads experiments/results/ (search histories and bests, validation.csv, top_view_traces.npz,
sweep results when present) and writes docs/figures/*.png and the tables between the
`<!-- BEGIN generated:NAME -->` / `<!-- END generated:NAME -->` markers of docs/results.md.
Needs no GPU and no simulation.

    python experiments/figures.py [--results DIR] [--figures DIR] [--doc FILE]
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PARAM_NAMES = ("W_t-p", "W_t-y", "W_p-y", "W_p-p", "W_y-p", "W_y-y", "F_p-f", "F_p-b", "F_y-f", "F_y-b")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path) -> Path:
    """Lay out, write and close a figure; return its path."""
    fig.tight_layout()
    fig.savefig(path)
    _plt().close(fig)
    return path


def read_csv(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def histories(folder: Path) -> dict[str, np.ndarray]:
    out = {}
    for h in sorted(folder.glob("run_*/history.csv")) or [folder / "history.csv"]:
        if h.exists():
            out[h.parent.name if h.parent != folder else "run"] = np.loadtxt(h, delimiter=",", skiprows=1, ndmin=2)
    return out


# Our searches (experiments/results/search_NAME) and what each is, for Figure 11 and Table 1:
# the paper's two floors at shorter horizons, the soft floor at the paper's T = 30 s, and the hard
# floor with rolling friction (docs/results.md, "What differs from the paper") at both.
SEARCHES = (("soft", "soft floor"), ("soft_T30", "soft floor, T = 30 s"), ("hard", "hard floor"),
            ("hard_rolling", "hard floor, rolling friction"),
            ("hard_rolling_T30", "hard floor, rolling friction, T = 30 s"))


def fig11(results: Path, figures: Path) -> Path:
    """Left: best f so far over generations per search (mean over seeds, band = min..max over
    seeds). Right: the population's mean f, on a log axis (an individual that stands still
    scores A/V in the millions), so that the left panel's scale shows the best."""
    plt = _plt()
    fig, (ax, ax_mean) = plt.subplots(1, 2, figsize=(11, 4), dpi=120)
    for i, (floor, what) in enumerate(SEARCHES):
        hs = histories(results / f"search_{floor}")
        if not hs:
            continue
        n = min(len(h) for h in hs.values())
        best = np.stack([np.minimum.accumulate(h[:n, 1]) for h in hs.values()])  # best so far
        gen = np.arange(1, n + 1)
        ax.plot(gen, best.mean(0), color=f"C{i}", label=f"{what} ({len(hs)} seeds)")
        ax.fill_between(gen, best.min(0), best.max(0), color=f"C{i}", alpha=0.2)
        mean_f = np.stack([h[:n, 2] for h in hs.values()])
        ax_mean.plot(gen, mean_f.mean(0), color=f"C{i}", label=what)
    ax.set_ylabel("best f so far = A/V + B P (search horizon)")
    ax.set_title("Figure 11: best f over generations", fontsize=10)
    ax.legend(fontsize=7)
    ax_mean.set_yscale("log")
    ax_mean.set_ylabel("population mean f (mean over seeds)")
    ax_mean.set_title("the population's mean f", fontsize=10)
    for a in (ax, ax_mean):
        a.set_xlabel("generation")
        a.grid(True, which="both", alpha=0.3)
    return save(fig, figures / "fig11_convergence.png")


# validate.py run on one floor of another search: (folder under results = results.md's block
# name, what it is, whether results.md has a claims_FOLDER block for it)
EXTRA_VALIDATIONS = (("validation_soft_T30_searches", "MJX, soft floor, T = 30 s, the T = 30 s searches", True),
                     ("validation_hard_rolling_T30", "MJX, hard floor with rolling friction, T = 30 s", False),
                     ("validation_hard_T30", "MJX, hard floor (condim 3), T = 30 s", False))

MOVED_M = 0.05  # |d| over T above which a run counts as having moved (table's "moved" column)

# Figure 14 at the paper's horizon: the soft floor's matrix with both T = 30 s searches' bests
# beside the same sets and keys on the rolling-friction hard floor, whose rows of the soft
# T = 30 s search's best are named "alpha T30" there (None: rows left out, the T = 5 s soft
# search's alpha). "before search" is each floor's own search start.
T30_MATRIX = (("validation_soft_T30_searches", {}),
              ("validation_hard_rolling_T30", {"alpha": None, "alpha'": None, "alpha T30": "alpha",
                                               "alpha T30'": "alpha'"}))


def t30_matrix_rows(results: Path) -> list[dict]:
    """validate.py's rows of both floors of the T = 30 s matrix ([] unless both ran)."""
    rows = []
    for folder, rename in T30_MATRIX:
        path = results / folder / "validation.csv"
        if not path.exists():
            return []
        for r in read_csv(path):
            name = rename.get(r["params"], r["params"])
            if name is not None:
                rows.append(dict(r, params=name))
    return rows


def validation_table(rows: list[dict]) -> dict:
    """(params, floor) -> {f, V, P: (mean, std), runs: {f, V, P: values}, median_f, moved, n}."""
    out = {}
    for r in rows:
        out.setdefault((r["params"], r["floor"]), []).append(r)
    stats = {}
    for key, rs in out.items():
        ok = [r for r in rs if r["diverged"] != "True"]
        vals = {k: np.array([float(r[k]) for r in ok]) for k in ("f", "V", "P", "displacement")}
        stats[key] = {k: (vals[k].mean(), vals[k].std()) if ok else (np.nan, np.nan) for k in ("f", "V", "P")}
        stats[key]["runs"] = vals
        stats[key]["median_f"] = float(np.median(vals["f"])) if ok else np.nan
        stats[key]["moved"] = int(np.sum(vals["displacement"] > MOVED_M))
        stats[key]["n"] = len(ok)
    return stats


def fig14(stats: dict, names: list[str], path: Path, title: str, floors=("soft", "hard")) -> Path:
    """Bars: mean and standard deviation over the runs, as the paper's Figure 14; dots: each run
    (a bimodal condition, some runs standing still, shows as two clusters). f on a log axis: a
    run that barely moves has f = A/V in the millions."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), dpi=120)
    x = np.arange(len(names))
    empty = {"f": (np.nan, np.nan), "V": (np.nan, np.nan), "P": (np.nan, np.nan), "runs": {}}
    width = 0.76 / len(floors)
    for ax, k, label in zip(axes, ("f", "V", "P"), ("f (log)", "V (m/s)", "P (W)")):
        for j, floor in enumerate(floors):
            st = [stats.get((n, floor), empty) for n in names]
            m = np.array([s[k][0] for s in st])
            sd = np.array([s[k][1] for s in st])
            lower = np.minimum(sd, 0.9 * m) if k == "f" else sd  # a log axis has no zero
            off = (j - (len(floors) - 1) / 2) * width
            ax.bar(x + off, m, width, yerr=[lower, sd], capsize=3, alpha=0.8, label=f"on the {floor} floor")
            for i, s in enumerate(st):
                v = s["runs"].get(k, [])
                ax.plot(np.full(len(v), x[i] + off), v, "o", ms=2.5, mfc="none", mec="k", mew=0.5)
        if k == "f":
            ax.set_yscale("log")
        if len(names) > 5:  # the whole matrix in one panel: slanted names
            ax.set_xticks(x, names, fontsize=7, rotation=35, ha="right")
        else:
            ax.set_xticks(x, names, fontsize=8)
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return save(fig, path)


FIG12_13_PANELS = [("soft/before search", "soft floor, before the search"),
                   ("soft/alpha", "soft floor, after (alpha)"),
                   ("hard/before search", "hard floor, before the search"), ("hard/beta", "hard floor, after (beta)")]


def fig12_13(traces: Path, path: Path, panels=FIG12_13_PANELS, what: str = "") -> Path | None:
    """Top views of run 0 of each panel's condition (validate.py's top_view_traces.npz), two a row."""
    if not traces.exists():
        return None
    data = np.load(traces)
    dt = float(data["dt"])
    panels = [pn for pn in panels if pn[0] in data]  # a one-floor validation has two of the four
    from snake_mjx.viz.plots import draw_top_view

    plt = _plt()
    n_rows = (len(panels) + 1) // 2
    fig, axes = plt.subplots(n_rows, 2, figsize=(10, 4.25 * n_rows), dpi=110, squeeze=False)
    for ax, (key, title) in zip(axes.ravel(), panels):
        if key not in data:
            ax.axis("off")
            continue
        lp = data[key]
        draw_top_view(ax, lp, dt, every=2.0, ms=2, lw=1.2)
        com = lp.mean(1)
        d = np.linalg.norm(com[-1, :2] - com[0, :2])
        ax.set_title(f"{title}: {d:.2f} m in {len(lp) * dt:.0f} s", fontsize=9)
    fig.suptitle(f"Figures 12-13{what}: links seen from above every 2 s (colour: time)", fontsize=10)
    return save(fig, path)


def table1(results: Path) -> str:
    """The paper's Table 1 beside the best (smallest f over seeds) of each of our searches."""
    paper = {f: json.loads((ROOT / "snake_mjx" / "control" / "data" / f"table1_{f}.json").read_text())
             for f in ("soft", "hard")}
    ours = {}
    for name, _ in SEARCHES:
        recs = [json.loads(p.read_text()) for p in sorted((results / f"search_{name}").glob("run_*/best.json"))]
        if recs:
            ours[name] = min(recs, key=lambda r: r["f"])
    # paper soft, every soft search of ours, paper hard, then every hard search of ours
    def columns(floor):
        return [(f"ours, {what.replace('floor, ', '')}", ours.get(name))
                for name, what in SEARCHES if name.split("_")[0] == floor]

    cols = ([("paper, soft (alpha)", paper["soft"])] + columns("soft") +
            [("paper, hard (beta)", paper["hard"])] + columns("hard"))
    head = ("| parameter | " + " | ".join(c for c, _ in cols) + " |\n| --- |" + " ---: |" * len(cols) + "\n")
    lines = []
    for k in PARAM_NAMES:
        lines.append(f"| {k} | " + " | ".join(f"{rec[k]:.4f}" if rec else "-" for _, rec in cols) + " |")
    for k in ("f", "V", "P", "generation"):
        cells = ["" if c.startswith("paper") else (f"{rec[k]:.4g}" if rec else "-") for c, rec in cols]
        lines.append(f"| {k} (our best, search horizon) | " + " | ".join(cells) + " |")
    return head + "\n".join(lines)


def c_checks_md(results: Path) -> str:
    """Every plain-MuJoCo re-run of a parameter set (experiments/check_in_c.py's JSON files):
    f over its runs, how many moved, how many MuJoCo found unstable (no f)."""
    head = ("| parameters | file | T (s) | contacts | f per run | f (mean ± sd; median) | moved | diverged |\n"
            "| --- | --- | ---: | --- | --- | ---: | ---: | ---: |\n")
    lines = []
    for path in sorted(results.glob("check_in_c_*.json")):
        d = json.loads(path.read_text())
        c = d["contacts"]
        ok = [r for r in d["runs"] if r.get("f") is not None]
        f = np.array([r["f"] for r in ok])
        per_run = ", ".join(f"{r['f']:.4g}" if r.get("f") is not None else "diverged" for r in d["runs"])
        summary = f"{f.mean():.4g} ± {f.std():.3g}; {np.median(f):.4g}" if ok else "-"
        contacts = f"condim {c['condim']}" + (f", rolling {c['rolling_friction']:g} m" if c["condim"] == 6 else "")
        moved = sum(r["displacement"] > MOVED_M for r in ok)
        label = (d.get("label") or Path(d["params"]).stem) + ("" if d.get("feedback", True) else " (no feedback)")
        lines.append(f"| {label} | `{path.stem}` | {d['duration']:g} | {contacts} | {per_run} | {summary} | "
                     f"{moved}/{len(d['runs'])} | {len(d['runs']) - len(ok)} |")
    return head + "\n".join(lines) + f"\n\nmean ± standard deviation over the runs that did not diverge; moved: |d| > {MOVED_M} m in T."


def evaluations_md(results: Path) -> str:
    """Every `python -m snake_mjx.evaluate ... --out evaluate_*.json` kept in the results: f, V, P
    over its runs (its own seeded perturbations, not validate.py's keys), and the model changes
    it ran under (`evaluate --set`; '-' for the floor's default model)."""
    head = ("| file | floor | model changes | feedback | T (s) | f per run | f (mean ± sd; median) | V (m/s) | P (W) | moved | diverged |\n"
            "| --- | --- | --- | --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |\n")
    lines = []
    for path in sorted(results.glob("evaluate_*.json")):
        d = json.loads(path.read_text())
        ok = [r for r in d["runs"] if not r["diverged"]]
        f, V, P = (np.array([r[k] for r in ok]) for k in ("f", "V", "P"))
        stats = (f"{f.mean():.4g} ± {f.std():.3g}; {np.median(f):.4g} | {V.mean():.4f} ± {V.std():.4f} | "
                 f"{P.mean():.1f} ± {P.std():.1f}") if ok else "- | - | -"
        moved = sum(r["displacement"] > MOVED_M for r in ok)
        per_run = ", ".join("diverged" if r["diverged"] else f"{r['f']:.4g}" for r in d["runs"])
        changes = ", ".join(f"{sec}.{k} = {v}" for sec, kv in d.get("model_overrides", {}).items()
                            for k, v in kv.items()) or "-"
        lines.append(f"| `{path.stem}` | {d['floor']} | {changes} | {'on' if d['feedback'] else 'off'} | "
                     f"{d['duration']:g} | {per_run} | {stats} | "
                     f"{moved}/{len(d['runs'])} | {len(d['runs']) - len(ok)} |")
    return head + "\n".join(lines) + ("\n\nmean ± standard deviation over the runs that did not "
                                      f"diverge; moved: |d| > {MOVED_M} m in T.")


# The Figure 14 matrix on the soft floor at T = 30 s, run condition by condition with the
# evaluate CLI (docs/results.md): condition -> evaluate_*.json stem.
EVAL_MATRIX_SOFT_T30 = {name: f"evaluate_{stem}_soft_T30_cpu" for name, stem in (
    ("alpha", "alpha"), ("beta", "beta"), ("alpha'", "alpha_nofb"), ("beta'", "beta_nofb"),
    ("paper alpha", "paper_alpha"), ("paper beta", "paper_beta"), ("paper alpha'", "paper_alpha_nofb"),
    ("paper beta'", "paper_beta_nofb"), ("before search", "before_search"),
    ("alpha T30", "alpha_T30"), ("alpha T30'", "alpha_T30_nofb"),
    ("beta T30 (rolling)", "beta_rolling_T30"), ("beta T30 (rolling)'", "beta_rolling_T30_nofb"))}


def evaluation_stats(results: Path, stems: dict[str, str]) -> dict:
    """`validation_table`'s stats from evaluate CLI results: (condition, floor) -> stats, for each
    condition whose file exists."""
    rows = []
    for name, stem in stems.items():
        path = results / f"{stem}.json"
        if path.exists():
            d = json.loads(path.read_text())
            rows += [{"params": name, "floor": d["floor"], **{k: r[k] for k in ("f", "V", "P", "displacement")},
                      "diverged": str(r["diverged"])} for r in d["runs"]]
    return validation_table(rows)


def validation_md(stats: dict, names: list[str], floors=("soft", "hard")) -> str:
    head = ("| parameters | " + " | ".join(f"f on {fl} | median f | moved | V on {fl} (m/s) | P on {fl} (W)"
                                          for fl in floors) + " |\n| --- |" + " ---: |" * (5 * len(floors)) + "\n")
    lines = []
    for n in names:
        cells = []
        for floor in floors:
            s = stats.get((n, floor))
            if not s:
                cells += ["-"] * 5
                continue
            cells += ["{:.1f} ± {:.1f}".format(*s["f"]), f"{s['median_f']:.1f}", f"{s['moved']}/{s['n']}",
                      "{:.4f} ± {:.4f}".format(*s["V"]), "{:.2f} ± {:.2f}".format(*s["P"])]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return (head + "\n".join(lines) + f"\n\nmean ± standard deviation over the runs; moved: runs "
            f"with |d| > {MOVED_M} m in T.")


# The paper's claims 2 and 3 as comparisons of f (section 5.3): (claim, floor, the condition the
# paper says scores the smaller f, the one it is compared with).
CLAIMS = [(2, floor, mine, other) for floor, mine, other in (
    ("soft", "alpha", "beta"), ("hard", "beta", "alpha"),
    ("soft", "paper alpha", "paper beta"), ("hard", "paper beta", "paper alpha"))] + [
    (3, floor, name, name + "'") for name in ("alpha", "beta", "paper alpha", "paper beta") for floor in ("soft", "hard")]


# Claim 1 (the search improves on its start) on each floor, for the T = 30 s matrices.
CLAIM1 = [(1, "soft", "alpha", "before search"), (1, "hard", "beta", "before search")]

# The soft T = 30 s matrix's claims: claim 1, the paper's claims 2 and 3 for every set, and again
# for "alpha T30", the best of the soft search at the paper's horizon.
CLAIMS_SOFT_T30 = CLAIM1 + CLAIMS + [(1, "soft", "alpha T30", "before search"), (2, "soft", "alpha T30", "beta"),
                                     (2, "soft", "alpha T30", "paper beta"), (2, "soft", "alpha T30", "beta T30 (rolling)"),
                                     (3, "soft", "alpha T30", "alpha T30'"),
                                     (3, "soft", "beta T30 (rolling)", "beta T30 (rolling)'")]


def claims_md(stats: dict, claims=CLAIMS) -> str:
    """Each comparison of the claims: the medians with 95% bootstrap intervals, Cliff's delta
    (negative: the first tends to be smaller), Welch's t on f (what a bar chart with error bars
    suggests), Mann-Whitney U (ranks: not swayed by one run standing still with f = A/V in the
    millions), and the runs per condition a rank test would need to decide an effect of the
    observed size (80% power at 5%, `snake_mjx.analysis.stats.runs_needed`). Two-sided p, n
    runs against n; comparisons without both conditions in `stats` are left out."""
    from scipy import stats as st

    from snake_mjx.analysis.stats import compare

    head = ("| claim | floor | should be smaller | f (mean; median [95% CI]) | compared with "
            "| f (mean; median [95% CI]) | Cliff's delta | Welch p | Mann-Whitney p | runs needed |\n"
            "| ---: | --- | --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |\n")
    lines = []
    for claim, floor, mine, other in claims:
        a, b = stats.get((mine, floor)), stats.get((other, floor))
        if not a or not b:
            continue
        fa, fb = a["runs"]["f"], b["runs"]["f"]
        welch = st.ttest_ind(fa, fb, equal_var=False).pvalue
        c = compare(fa, fb)
        cell = lambda s, m: "{:.4g}; {:.4g} [{:.4g}, {:.4g}]".format(s["f"][0], *m)  # noqa: E731
        need = "-" if c.runs_needed == float("inf") else f"{c.runs_needed:.0f}"
        lines.append(f"| {claim} | {floor} | {mine} | {cell(a, c.median_a)} | {other} | {cell(b, c.median_b)} "
                     f"| {c.delta:+.2f} | {welch:.2g} | {c.p:.2g} | {need} |")
    return head + "\n".join(lines)


OURS = ["alpha", "beta", "alpha'", "beta'"]  # the paper's four conditions, our parameter sets
PAPER = [f"paper {n}" for n in OURS]  # the same with the paper's Table 1 sets


def runs_each(stats: dict) -> int:
    """The most runs of any condition in `validation_table` stats (for a figure's title)."""
    return max(st["n"] for st in stats.values())


def figure14_matrix(stats: dict, stem: Path, ours_title: str, paper_title: str, claims=CLAIMS):
    """One validation matrix on both floors as the paper's Figure 14: the bar charts of our sets
    and of the paper's (STEM_ours.png, STEM_paper.png), its table and its claims table."""
    paths = [fig14(stats, OURS, stem.with_name(stem.name + "_ours.png"), ours_title),
             fig14(stats, PAPER, stem.with_name(stem.name + "_paper.png"), paper_title)]
    return paths, validation_md(stats, OURS + PAPER + ["before search"]), claims_md(stats, claims)


# The floor-stiffness comparison (docs/results.md, "Floor stiffness"): each series is one
# sweep.csv under experiments/results/; the first folder present serves (a GPU run, else the
# CPU run).
SWEEP_SERIES = (
    ("GA per floor, re-evaluated", ("sweep_eval_optima", "sweep_cpu_eval_optima")),
    ("robust GA (mean f over the 8 soft floors)", ("sweep_eval_robust",)),
    ("alpha (soft-found)", ("sweep_eval_alpha", "sweep_cpu_eval_alpha")),
    ("beta (hard-found)", ("sweep_eval_beta", "sweep_cpu_eval_beta")),
)
HARD_X = 3e5  # where the hard floor sits on the E axis of the sweep figure


def _floor_key(r: dict) -> str:
    """A floor by E alone: the sweeps of docs/results.md have one friction (a friction sweep's
    rows would collide here)."""
    return "hard" if r["kind"] == "hard" else f"{float(r['E']):.6g}"


def sweep_rows(results: Path, name: str) -> dict | None:
    """{floor key: row} of results/<name>/sweep.csv, or None where there is none."""
    f = results / name / "sweep.csv"
    return {_floor_key(r): r for r in read_csv(f)} if f.exists() else None


def sweep_series(results: Path) -> dict[str, tuple[str, dict]]:
    """label -> (folder, {floor key: row}) for each series of SWEEP_SERIES that has a sweep.csv."""
    out = {}
    for label, folders in SWEEP_SERIES:
        found = next(((name, rows) for name in folders if (rows := sweep_rows(results, name))), None)
        if found:
            out[label] = found
    return out


def fig_sweep(results: Path, figures: Path) -> Path | None:
    """f and V against E (log) for the per-floor optima, the robust gait, alpha and beta; the
    hard floor at the right end."""
    series = sweep_series(results)
    if not series:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=120)
    for i, (label, (_, rows)) in enumerate(series.items()):
        soft = sorted((float(k), r) for k, r in rows.items() if k != "hard")
        for ax, key in zip(axes, ("f_mean", "V_mean")):
            x = [e for e, _ in soft]
            y = [float(r[key]) for _, r in soft]
            err = [float(r.get(key.replace("_mean", "_std")) or 0) for _, r in soft]
            ax.errorbar(x, y, yerr=err, color=f"C{i}", marker="o", ms=3, capsize=2, label=label)
            if "hard" in rows:
                h = rows["hard"]
                ax.errorbar([HARD_X], [float(h[key])], yerr=[float(h.get(key.replace("_mean", "_std")) or 0)],
                            color=f"C{i}", marker="s", ms=5, capsize=2)
    rows = sweep_rows(results, "sweep_search")
    if rows:  # the search's own best: its luckiest draw, so biased low
        for ax, key in zip(axes, ("f_mean", "V_mean")):
            xy = sorted((HARD_X if k == "hard" else float(k), float(r[key])) for k, r in rows.items())
            ax.plot(*zip(*xy), "x", color="0.4", label="GA per floor: the search's own best (its luckiest draw)")
    for ax, label in zip(axes, ("f = A/V + B P", "V (m/s)")):
        ax.set_xscale("log")
        ax.axvline(2e5, color="k", lw=0.5)
        ax.set_xticks([1e3, 1e4, 1e5, HARD_X], ["1e3", "1e4", "1e5", "hard"])
        ax.set_xlabel("Young's modulus E of the soft floor (Pa)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_yscale("log")
    axes[0].set_ylim(400, 4000)  # where the moving gaits are; a gait that stands still is far above
    above = [label.split(" (")[0] for label, (_, rows) in series.items()
             if any(float(r["f_mean"]) > 4000 for r in rows.values())]
    if above:
        axes[0].text(0.02, 0.03, f"off the top (f > 4000, standing still): {', '.join(above)}",
                     fontsize=7, transform=axes[0].transAxes, va="bottom")
    axes[0].legend(fontsize=7, loc="upper right")
    fig.suptitle("Floor stiffness: one gait per floor, one robust gait, and the two single-floor gaits")
    return save(fig, figures / "sweep_compare.png")


def fig_sweep_params(results: Path, figures: Path) -> Path | None:
    """Each best parameter of the GA per floor against E (snake_mjx.viz.plots.sweep, as the sweep
    CLI draws it), from sweep_search/sweep.csv."""
    f = results / "sweep_search" / "sweep.csv"
    if not f.exists():
        return None
    from snake_mjx.viz import plots

    def number(k, v):
        return v if k == "kind" or v == "" else float(v)

    # every row, one line per friction (sweep_rows keys by E alone)
    rows = [{k: number(k, v) for k, v in r.items()} for r in read_csv(f)]
    out = figures / "sweep_search"
    out.mkdir(exist_ok=True)
    plots.sweep(rows, out, params=True)
    return out / "sweep_params.png"


def sweep_md(results: Path) -> str:
    """One row per floor: the per-floor search's own best (biased low: its luckiest draw) and
    generations, then each series of SWEEP_SERIES as f (V)."""
    series = sweep_series(results)
    search = sweep_rows(results, "sweep_search") or {}
    if not series and not search:
        return "(no sweep results yet)\n"
    keys = sorted({k for _, rows in series.values() for k in rows} | set(search),
                  key=lambda k: float("inf") if k == "hard" else float(k))

    def runs(rows: dict) -> str:
        r = next(iter(rows.values()))
        return "1 run" if float(r.get("f_std") or 0) == 0 else "mean ± sd of runs"

    head = ("| E (Pa) | GA per floor: search's best f (generations) | "
            + " | ".join(f"{label}: f ({runs(rows)}), V (m/s)" for label, (_, rows) in series.items())
            + " |\n| ---: | ---: |" + " ---: |" * len(series) + "\n")
    lines = []
    for k in keys:
        cells = [k if k == "hard" else f"{float(k):,.0f}"]
        r = search.get(k)
        cells.append(f"{float(r['f_mean']):.0f} ({r.get('generations', '?')})" if r else "")
        for _, rows in series.values():
            r = rows.get(k)
            if r is None:
                cells.append("")
                continue
            sd = float(r.get("f_std") or 0)
            cells.append(f"{float(r['f_mean']):.0f}" + (f" ± {sd:.0f}" if sd else "") + f", {float(r['V_mean']):.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    soft = [k for k in keys if k != "hard"]

    def soft_mean(rows: dict) -> str:  # the robust objective's own measure, where all floors ran
        if not soft or any(k not in rows for k in soft):
            return ""
        return f"{np.mean([float(rows[k]['f_mean']) for k in soft]):.0f}"

    lines.append(f"| mean f over the {len(soft)} soft floors | {soft_mean(search)} | "
                 + " | ".join(soft_mean(rows) for _, rows in series.values()) + " |")
    src = ", ".join(f"`{folder}`" for folder, _ in series.values())
    return head + "\n".join(lines) + f"\n\nFiles: `sweep_search`{', ' + src if src else ''} under experiments/results/.\n"


# ---- optimisers (experiments/compare_optimizers.py) -------------------------------------------
OPTIMIZER_LABELS = {"ga": "the paper's GA", "cma_es": "CMA-ES", "sep_cma_es": "separable CMA-ES",
                    "snes": "SNES"}


def optimizer_runs(results: Path) -> dict:
    """{optimizer: {"histories": {run: (G, k)}, "timing": rows, "config": population}} of
    results/optimizers_soft, in OPTIMIZER_LABELS' order; {} when it has not run."""
    folder = results / "optimizers_soft"
    out = {}
    for name in OPTIMIZER_LABELS:
        d = folder / name
        if not (d / "config.toml").exists():
            continue
        timing = read_csv(d / "timing.csv") if (d / "timing.csv").exists() else []
        cfg = tomllib.loads((d / "config.toml").read_text())
        out[name] = {"histories": histories(d), "timing": timing, "population": cfg["ga"]["population"]}
    return out


def gpu_seconds(timing: list[dict]) -> float:
    """Device wall time of the generations, their first-of-a-process compiles left out (the
    median of the others stands in for each compiled generation's own run)."""
    plain = [float(t["seconds"]) for t in timing if t["includes_compile"] == "0"]
    compiled = sum(1 for t in timing if t["includes_compile"] == "1")
    return sum(plain) + compiled * (float(np.median(plain)) if plain else 0.0)


def fig_optimizers(results: Path, figures: Path) -> Path | None:
    """Best-so-far f (the search's own draws) against rollouts and against GPU minutes, each
    optimiser's median over seeds with its seeds' range; and the re-scored bests."""
    runs = optimizer_runs(results)
    if not runs:
        return None
    rescored = results / "optimizers_soft" / "rescored.json"
    rescored = json.loads(rescored.read_text()) if rescored.exists() else None
    plt = _plt()
    fig, axes = plt.subplots(1, 3 if rescored else 2, figsize=(13 if rescored else 9, 3.8), dpi=110)
    for i, (name, r) in enumerate(runs.items()):
        h = np.stack([np.minimum.accumulate(v[:, 1]) for v in r["histories"].values()])  # (seeds, G)
        g = np.arange(1, h.shape[1] + 1)
        seeds = h.shape[0]
        per_gen = gpu_seconds(r["timing"]) / max(1, len(r["timing"])) / 60.0
        for ax, x in zip(axes[:2], (g * r["population"], g * per_gen)):
            ax.plot(x, np.median(h, 0), color=f"C{i}", label=f"{OPTIMIZER_LABELS[name]} ({seeds} seeds)")
            ax.fill_between(x, h.min(0), h.max(0), color=f"C{i}", alpha=0.2)
    axes[0].set_xlabel("rollouts per seed")
    device = next((t["device"] for r in runs.values() for t in r["timing"]), "device")
    axes[1].set_xlabel(f"minutes on the {device} (the seeds share a batch)")
    for ax in axes[:2]:
        ax.set_ylabel("best f so far (search's draws)")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    if rescored:
        names = [n for n in runs]
        data = [[np.median(b["f"]) for b in rescored["bests"] if b["optimizer"] == n] for n in names]
        axes[2].boxplot(data, tick_labels=[OPTIMIZER_LABELS[n] for n in names])
        axes[2].set_ylabel(f"re-scored median f of each seed's best ({rescored['runs']} runs)")
        axes[2].set_yscale("log")
    fig.suptitle("Optimisers on the soft floor, T = 30 s, the same rollouts each")
    return save(fig, figures / "optimizers_soft.png")


def optimizers_md(results: Path) -> str:
    runs = optimizer_runs(results)
    if not runs:
        return ("Not run yet: `experiments/compare_optimizers.py` needs a GPU (experiments/README.md, "
                "\"Optimisers\").\n")
    rescored = results / "optimizers_soft" / "rescored.json"
    rescored = json.loads(rescored.read_text()) if rescored.exists() else {"bests": [], "runs": 0}
    lines = [f"| optimiser | seeds | generations | rollouts per seed | device minutes | search's best f (median of seeds) "
             f"| re-scored f of each seed's best, median of {rescored['runs']} runs [95% CI] |",
             "| --- | ---: | ---: | ---: | ---: | ---: | --- |"]
    from snake_mjx.analysis.stats import median_ci

    for name, r in runs.items():
        hs = list(r["histories"].values())
        gens = min(len(h) for h in hs)
        best = np.median([np.min(h[:gens, 1]) for h in hs])
        scored = [b for b in rescored["bests"] if b["optimizer"] == name]
        cells = "; ".join("{}: {:.4g} [{:.4g}, {:.4g}]".format(b["run"], *median_ci(b["f"])) for b in scored) or "-"
        device = next((t["device"] for t in r["timing"]), "?")
        lines.append(f"| {OPTIMIZER_LABELS[name]} | {len(hs)} | {gens} | {gens * r['population']} | "
                     f"{gpu_seconds(r['timing']) / 60:.1f} ({device}) | {best:.4g} | {cells} |")
    return "\n".join(lines) + "\n"


def fill(doc: Path, blocks: dict[str, str]) -> None:
    """Replace each generated block of `doc` (markers must exist; a missing one is an error)."""
    text = doc.read_text()
    for name, body in blocks.items():
        pattern = re.compile(rf"(<!-- BEGIN generated:{re.escape(name)} -->\n).*?(<!-- END generated:{re.escape(name)} -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"error: {doc} has no generated:{name} block")
        text = pattern.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), text)
    doc.write_text(text)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--results", type=Path, default=ROOT / "experiments" / "results")
    p.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    p.add_argument("--doc", type=Path, default=ROOT / "docs" / "results.md")
    a = p.parse_args(argv)
    a.figures.mkdir(parents=True, exist_ok=True)
    written = [fig11(a.results, a.figures)]
    blocks = {"table1": table1(a.results), "c_checks": c_checks_md(a.results),
              "evaluations": evaluations_md(a.results)}
    val = a.results / "validation.csv"
    if val.exists():
        stats = validation_table(read_csv(val))
        src = a.results / "validation_sources.json"
        src = json.loads(src.read_text()) if src.exists() else {}
        how = f"{runs_each(stats)} runs each" + (f", T = {src['duration']:g} s" if "duration" in src else "")
        paths, blocks["validation"], blocks["claims"] = figure14_matrix(
            stats, a.figures / "fig14_validation", f"Figure 14 with our parameters ({how})",
            f"Figure 14 with the paper's Table 1 parameters in our simulator ({how})")
        written += paths
    rows = t30_matrix_rows(a.results)
    if rows:
        stats = validation_table(rows)
        how = f"{runs_each(stats)} runs each"
        paths, blocks["validation_T30"], blocks["claims_T30"] = figure14_matrix(
            stats, a.figures / "fig14_T30", f"Figure 14 at T = 30 s with our T = 30 s searches' parameters ({how})",
            f"Figure 14 at T = 30 s with the paper's Table 1 parameters ({how})", CLAIM1 + CLAIMS)
        written += paths
    soft_t30 = evaluation_stats(a.results, EVAL_MATRIX_SOFT_T30)
    if soft_t30:
        names = [n for n in EVAL_MATRIX_SOFT_T30 if (n, "soft") in soft_t30]
        written.append(fig14(soft_t30, names, a.figures / "fig14_soft_T30.png",
                             f"Figure 14 on the soft floor at T = 30 s (evaluate CLI, {runs_each(soft_t30)} runs each)",
                             ("soft",)))
        blocks["validation_soft_T30"] = validation_md(soft_t30, names, ("soft",))
        blocks["claims_soft_T30"] = claims_md(soft_t30, CLAIMS_SOFT_T30)
    # the matrix again on one floor of another search (validate.py --floors hard --hard ...)
    for folder, what, with_claims in EXTRA_VALIDATIONS:
        val = a.results / folder / "validation.csv"
        t = fig12_13(a.results / folder / "top_view_traces.npz", a.figures / f"fig12_13_{folder}.png",
                     what=f", {what}")
        if t:
            written.append(t)
        if val.exists():
            rows = read_csv(val)
            stats = validation_table(rows)
            names = list(dict.fromkeys(r["params"] for r in rows))  # the conditions in the order they ran
            blocks[folder] = validation_md(stats, names, sorted({fl for _, fl in stats}))
            if with_claims:  # the comparisons whose conditions ran (claims_md drops the others)
                blocks[f"claims_{folder}"] = claims_md(stats, CLAIM1 + CLAIMS)
    t = fig12_13(a.results / "top_view_traces.npz", a.figures / "fig12_13_top_views.png")
    if t:
        written.append(t)
    for t in (fig_sweep(a.results, a.figures), fig_sweep_params(a.results, a.figures)):
        if t:
            written.append(t)
    blocks["sweeps"] = sweep_md(a.results)
    t = fig_optimizers(a.results, a.figures)
    if t:
        written.append(t)
    blocks["optimizers"] = optimizers_md(a.results)
    fill(a.doc, blocks)
    for w in written:
        print(f"wrote {w}")
    print(f"updated {a.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
