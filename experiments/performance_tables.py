"""The tables of docs/performance.md from the committed measurements (`make figures`).

Reads the benchmark JSON of docs/bench/ that the tables below name (each written by
`python -m snake_mjx.bench`), experiments/results/lever_fidelity.json, cap_static.json and the
`evaluate_*.json` files named in GAIT_ROWS, and writes the tables between the
`<!-- BEGIN generated:NAME -->` / `<!-- END generated:NAME -->` markers of docs/performance.md.
Each benchmark row gives its device and date (the JSON's `info`) and the command that reproduces
it, rebuilt from the row's recorded levers against the package's current defaults. Needs no GPU
and no simulation.

    python experiments/performance_tables.py           # rewrite the tables
    python experiments/performance_tables.py --check   # exit 1 if the page is not what it would write
"""

from __future__ import annotations

import argparse
import difflib
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "docs" / "bench"
RESULTS = ROOT / "experiments" / "results"
DOC = ROOT / "docs" / "performance.md"

CMDBUF = "--xla_gpu_enable_command_buffer=+WHILE,+CONDITIONAL"

# bench's levers (its `--name-with-dashes` flags and the JSON's row keys), with the section of
# ModelConfig that holds each one's default. Floor levers exist on the soft floor only; the last
# three apply to the arrow Newton solve only.
LEVERS = (("max_contact_points", "sim"), ("iterations", "sim"), ("ls_iterations", "sim"),
          ("cone", "sim"), ("timestep", "sim"), ("newton_hessian", "sim"), ("solver_loop", "sim"),
          ("line_search", "sim"), ("schur_solve", "sim"), ("slots_per_link", "floor"))
ARROW_ONLY = ("solver_loop", "line_search", "schur_solve")
# What a row ran where its JSON has no key for a lever: the program that the lever's first
# value names (the JSON was written before bench recorded that lever).
BEFORE_LEVER = {"solver_loop": "while", "line_search": "zoom", "schur_solve": "cholesky",
                "newton_hessian": "dense", "cone": "pyramidal", "slots_per_link": 36}


def defaults(platform: str) -> dict:
    """The package's current lever defaults on a JAX platform ("gpu", "cpu"), "auto" resolved."""
    from snake_mjx.config import FloorConfig, SimConfig

    sim = SimConfig().resolved(platform)
    out = {name: getattr(sim if section == "sim" else FloorConfig(), name) for name, section in LEVERS}
    return out


def load(name: str) -> dict:
    return json.loads((BENCH / name).read_text())


# The flag `import snake_mjx` puts in XLA_FLAGS itself on older jaxlib (a bench JSON records it,
# a command need not say it).
PACKAGE_XLA_FLAG = "--xla_cpu_use_fusion_emitters=false"


class Run:
    """One measured row of a bench JSON, with what the JSON cannot say given explicitly.

    `engine` picks the row (the first of that engine and floor, and of `batch` and `solver` where
    given); `xla_flags` is required where
    the JSON's info has no XLA_FLAGS (the value is the row's definition in the call that ran
    it); `ran` overrides recorded levers that the program of that date ignored."""

    def __init__(self, file: str, engine: str, floor: str, xla_flags: str | None = None, ran: dict | None = None,
                 batch: int | None = None, solver: str | None = None):
        self.file, data = file, load(file)
        self.info = data["info"]
        self.row = next(r for r in data["results"] if r["engine"] == engine and r["floor"] == floor
                        and batch in (None, r.get("batch")) and solver in (None, r.get("solver")))
        self.row = {**self.row, **(ran or {})}
        if "xla_flags" in self.info:
            if xla_flags is not None and xla_flags != self.info["xla_flags"]:
                raise SystemExit(f"error: {file} records XLA_FLAGS={self.info['xla_flags']!r}, not {xla_flags!r}")
            self.xla_flags = self.info["xla_flags"]
        elif xla_flags is None:
            raise SystemExit(f"error: {file} does not record XLA_FLAGS: say which it ran under")
        else:
            self.xla_flags = xla_flags

    @staticmethod
    def card(info: dict) -> str:
        """The GPU of a JSON's `info` by its short name ("H100"), or the device as recorded."""
        return next((n for n in ("H100", "H200") if n in info["device"]), info["device"])

    @property
    def device(self) -> str:
        name = self.card(self.info)
        if self.row["engine"].startswith("mujoco-c"):
            return f"CPU, {self.row['processes']} processes ({name} host)"
        if self.info["platform"] == "cpu":
            return f"CPU, {self.info['cpus']} cores"
        return name

    def lever_flags(self) -> list[str]:
        """bench flags for every lever whose value differs from today's default on the platform."""
        r, floor = self.row, self.row["floor"]
        now = defaults(self.info["platform"])
        value = lambda k: r.get(k, BEFORE_LEVER.get(k))  # noqa: E731
        arrow = value("newton_hessian") == "arrow" and r.get("solver", "Newton") == "Newton" \
            and value("cone") == "pyramidal"
        flags = []
        for name, section in LEVERS:
            if section == "floor" and floor != "soft" or name in ARROW_ONLY and not arrow:
                continue
            if name == "max_contact_points" and floor != "soft":  # the hard floor's 30 fit any cap
                continue
            v = value(name)
            if v is None:
                raise SystemExit(f"error: {self.file} has no {name}")
            if v != now[name]:
                flags.append(f"--{name.replace('_', '-')} {v:g}" if isinstance(v, float)
                             else f"--{name.replace('_', '-')} {v}")
        return flags

    def command(self) -> str:
        r = self.row
        flags = self.xla_flags.replace(PACKAGE_XLA_FLAG, "").strip()  # the package sets its own
        env = f"XLA_FLAGS={flags} " if flags else ""
        base = f"{env}python -m snake_mjx.bench --floors {r['floor']} --solvers {r['solver']}"
        if r["engine"] == "mjx":
            what = f"--batches {r['batch']} --steps {r['steps']} --no-c"
        elif r["engine"] == "mjx-rollout":
            what = f"--rollouts {r['population']} --duration {r['duration']:g} --batches '' --no-c"
        elif r["engine"] == "mjx-trace":
            what = f"--trace {r['batch']} --steps {r['steps']} --batches '' --no-c"
        else:
            raise SystemExit(f"error: no command for engine {r['engine']}")
        return " ".join([base, what, *self.lever_flags()])


def c_pool_command(runs: list[Run]) -> str:
    """The command of a JSON's C-pool rows (bench --no-mjx times them alone)."""
    first = runs[0].row
    parts = [f"python -m snake_mjx.bench --floors {first['floor']} --no-mjx --processes {first['processes']}"]
    rollout = next((r.row for r in runs if r.row["engine"] == "mujoco-c-rollout"), None)
    steps = next((r.row for r in runs if r.row["engine"] == "mujoco-c"), None)
    if rollout:
        parts.append(f"--rollouts 1 --duration 30 --c-duration {rollout['measured_duration']:g}")
    parts.append(f"--c-steps {steps['steps']}" if steps else "--batches ''")
    return " ".join(parts)


def one(values, what: str) -> str:
    """The values of the same quantity in several runs of one command, as one cell."""
    return ", ".join(what.format(v) for v in values)


def same(runs: list[Run], key) -> str:
    vals = list(dict.fromkeys(key(r) for r in runs))
    return ", ".join(vals)


def gb(b) -> str:
    return f"{b / 1e9:.2f}" if b else "-"


def check_one_command(runs: list[Run]) -> str:
    cmds = {r.command() for r in runs}
    if len(cmds) != 1:
        raise SystemExit(f"error: one table row, several commands: {sorted(cmds)}")
    return cmds.pop()


# The runs of 256 soft rollouts of T = 30 s at dt 8 ms, cap 256, that several rows share:
# without and with XLA's while-loop command buffers (the second JSON of these records no flags).
DT8 = [Run(f"h100_2026-12-21_soft_rollouts256_T30_dt8ms_cap256_{i}.json", "mjx-rollout", "soft", xla_flags="")
       for i in (1, 2)]
DT8_CMDBUF = [Run("h100_2026-12-21_soft_rollouts256_T30_dt8ms_cap256_cmdbuf_1.json", "mjx-rollout", "soft",
                  xla_flags=CMDBUF),
              Run("h100_2026-12-21_soft_rollouts256_T30_dt8ms_cap256_cmdbuf_2.json", "mjx-rollout", "soft")]

# The GPU table: what the package does today on each workload measured (files of docs/bench/).
# Runs of one command in one row; every row's settings are in its command. All of one call
# (experiments/bench_defaults.sh, under --gate) beside the fair pools of SAME_CALL, but the 1024
# rollouts: a call of their own, alone after their host's pool.
STEPS = "h100_2026-12-22_soft_step_b256_1024_4096_edge_rows.json"
STEPS_SLOTS48 = "h100_2026-12-22_soft_step_b256_edge_rows_slots48.json"
SOFT_ROLLOUTS = Run("h100_2026-12-22_soft_rollouts256_T30_edge_rows.json", "mjx-rollout", "soft")
SOFT_ROLLOUTS_SLOTS48 = Run("h100_2026-12-22_soft_rollouts256_T30_edge_rows_slots48.json", "mjx-rollout", "soft")
# the best batch's rollouts, in a call of their own on another machine after its pool (SAME_CALL)
SOFT_ROLLOUTS_1024 = Run("h100_2026-12-22_soft_rollouts1024_T30_edge_rows.json", "mjx-rollout", "soft")
HARD = "h100_2026-12-22_hard_rollouts256_T30_steps_edge_rows.json"
HARD_ROLLOUTS = Run(HARD, "mjx-rollout", "hard")
GPU_ROWS = (
    ("soft floor, one batched step, batch 256", [Run(STEPS, "mjx", "soft", batch=256)]),
    ("soft floor, one batched step, batch 1024", [Run(STEPS, "mjx", "soft", batch=1024)]),
    ("soft floor, one batched step, batch 4096", [Run(STEPS, "mjx", "soft", batch=4096)]),
    ("soft floor, 256 rollouts of T = 30 s", [SOFT_ROLLOUTS]),
    ("soft floor, 256 rollouts of T = 30 s, 48 block slots a link", [SOFT_ROLLOUTS_SLOTS48]),
    ("soft floor, 1024 rollouts of T = 30 s (a call of their own)", [SOFT_ROLLOUTS_1024]),
    ("hard floor, one batched step, batch 256", [Run(HARD, "mjx", "hard", batch=256, solver="Newton")]),
    ("hard floor, one batched step, batch 1024", [Run(HARD, "mjx", "hard", batch=1024, solver="Newton")]),
    ("hard floor, 256 rollouts of T = 30 s", [HARD_ROLLOUTS]),
)

# The plain-MuJoCo pool (bench's C rows): one process per core of the GPU machine's host.
CPU_ROWS = (
    ("soft floor as a full static field of blocks", "h100_2026-12-22_soft_cpu_pool_near_robot_edge_rows.json", "soft"),
    ("hard floor, the same MJCF", "h100_2026-12-22_hard_cpu_pool_same_mjcf_edge_rows.json", "hard"),
)

# What one lever buys, each side measured in one call on one card: (lever, without, with).
LEVER_ROWS = (
    ("arrow Newton solve (`newton_hessian`) instead of MJX's dense one; soft step, batch 64",
     [Run("h200_2026-12-16_soft_step_b64_cap160_dense.json", "mjx", "soft", xla_flags="")],
     [Run("h200_2026-12-16_soft_step_b64_cap256.json", "mjx", "soft", xla_flags="")]),
    ("exact line search (`line_search`) instead of MJX's zoom; soft step, batch 256",
     [Run("h200_2026-12-17_soft_step_b256_cap256_zoom_while.json", "mjx", "soft", xla_flags="")],
     [Run("h200_2026-12-17_soft_step_b256_cap256_exact_while.json", "mjx", "soft", xla_flags="")]),
    ("Newton loop unrolled (`solver_loop`), exact line search; soft step, batch 256",
     [Run("h200_2026-12-17_soft_step_b256_cap256_exact_while.json", "mjx", "soft", xla_flags="")],
     [Run("h200_2026-12-17_soft_step_b256_cap256_exact_unrolled.json", "mjx", "soft", xla_flags="")]),
    ("fused Schur solve (`schur_solve`) instead of the library Cholesky; soft step, batch 256",
     [Run(f"h100_2026-12-21_soft_step_b256_cap256_cholesky_{i}.json", "mjx", "soft", xla_flags="") for i in (1, 2, 3)],
     [Run(f"h100_2026-12-21_soft_step_b256_cap256_{i}.json", "mjx", "soft", xla_flags="") for i in (1, 2)]),
    ("fused Schur solve; 256 soft rollouts of T = 30 s, dt 8 ms",
     [Run(f"h100_2026-12-21_soft_rollouts256_T30_dt8ms_cap256_cholesky_{i}.json", "mjx-rollout", "soft",
          xla_flags="") for i in (1, 2, 3)],
     DT8),
    ("fused Schur solve, under while-loop command buffers; 256 soft rollouts of T = 30 s, dt 8 ms",
     [Run("h100_2026-12-21_soft_rollouts256_T30_dt8ms_cap256_cholesky_cmdbuf.json", "mjx-rollout", "soft")],
     DT8_CMDBUF),
    ("while-loop command buffers (`XLA_FLAGS`); 256 soft rollouts of T = 30 s, dt 8 ms",
     DT8,
     DT8_CMDBUF),
    # These JSONs record the arrow levers they were given, but the hard floor then ran MJX's own
    # step whatever newton_hessian said: today's `--newton-hessian dense`.
    ("while-loop command buffers; 1024 hard rollouts of T = 5 s under MJX's own step "
     "(`+FUSION` is XLA's default set)",
     [Run(f"h100_2026-12-21_hard_rollouts1024_T5_mjxstep_{i}.json", "mjx-rollout", "hard",
          ran={"newton_hessian": "dense"}) for i in (1, 2)],
     [Run(f"h100_2026-12-21_hard_rollouts1024_T5_mjxstep_cmdbuf_{i}.json", "mjx-rollout", "hard",
          ran={"newton_hessian": "dense"}) for i in (1, 2)]),
    ("dt 8 ms instead of 2 ms; 256 soft rollouts of T = 30 s, under while-loop command buffers",
     [Run("h100_2026-12-21_soft_rollouts256_T30_cap256_cmdbuf.json", "mjx-rollout", "soft")],
     DT8_CMDBUF),
    ("Newton loop unrolled (`solver_loop`) on the CPU; soft step, batch 4",
     [Run("cpu_2026-12-16_soft_step_b4_cap256_while.json", "mjx", "soft", xla_flags="")],
     [Run("cpu_2026-12-16_soft_step_b4_cap256_unrolled.json", "mjx", "soft", xla_flags="")]),
    ("exact line search (`line_search`) on the CPU; soft step, batch 4",
     [Run("cpu_2026-12-17_soft_step_b4_cap256_zoom.json", "mjx", "soft", xla_flags="")],
     [Run("cpu_2026-12-17_soft_step_b4_cap256_exact.json", "mjx", "soft", xla_flags="")]),
    ("contact cap 384 (`max_contact_points`, the default) instead of every contact on the CPU; soft step, batch 4",
     [Run(f"cpu_2026-12-22_soft_step_b4_uncapped_{i}.json", "mjx", "soft") for i in (1, 2)],
     [Run(f"cpu_2026-12-22_soft_step_b4_cap384_{i}.json", "mjx", "soft") for i in (1, 2)]),
    ("48 block slots a link (`slots_per_link`) instead of 36; 256 soft rollouts of T = 30 s",
     [SOFT_ROLLOUTS], [SOFT_ROLLOUTS_SLOTS48]),
    ("48 block slots a link instead of 36; soft step, batch 256",
     [Run(STEPS, "mjx", "soft", batch=256)], [Run(STEPS_SLOTS48, "mjx", "soft", batch=256)]),
    ("Newton 2 iterations / line search 3 instead of 4 / 6; soft step, batch 256",
     [Run("h200_2026-12-16_soft_step_b256_cap256.json", "mjx", "soft", xla_flags="")],
     [Run("h200_2026-12-16_soft_step_b256_cap256_newton2_ls3.json", "mjx", "soft", xla_flags="")]),
)

TRACE = Run("h100_2026-12-22_soft_trace_b256_edge_rows.json", "mjx-trace", "soft")


def measure(run: Run) -> tuple[float, str]:
    """A run's headline figure (a step's ms, or a generation's s) and its unit."""
    r = run.row
    return (r["step_latency_ms"], "ms a step") if r["engine"] == "mjx" else (r["generation_s"], "s")


def gpu_md() -> str:
    lines = ["| workload | device | date | time | rate | peak GB | non-finite | lost a contact | command |",
             "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | --- |"]
    for what, runs in GPU_ROWS:
        cmd = check_one_command(runs)
        rows = [r.row for r in runs]
        if rows[0]["engine"] == "mjx":
            time = one([r["step_latency_ms"] for r in rows], "{:.2f}") + " ms a step"
            rate = one([r["env_steps_per_s"] / 1e3 for r in rows], "{:.1f}k") + " env-steps/s"
            diverged = "-"
            lost = one([r["contact_overflow"] for r in rows], "{}") + f" of {rows[0]['batch']}"
        else:
            n = round(rows[0]["generation_s"] / rows[0]["step_latency_ms"] * 1e3)
            time = (one([r["generation_s"] for r in rows], "{:.2f}") + f" s ({n:,} steps of "
                    + one([r["step_latency_ms"] for r in rows], "{:.2f}") + " ms)")
            rate = one([r["rollouts_per_s"] for r in rows], "{:.2f}") + " rollouts/s"
            diverged = one([r["diverged"] for r in rows], "{}") + f" of {rows[0]['population']}"
            lost = one([r.get("contact_overflow", 0) for r in rows], "{}") + f" of {rows[0]['population']}"
        peak = ", ".join(gb(r["peak_bytes"]) for r in rows)
        lines.append(f"| {what} | {same(runs, lambda r: r.device)} | {same(runs, lambda r: r.info['date'])} | "
                     f"{time} | {rate} | {peak} | {diverged} | {lost} | `{cmd}` |")
    files = sorted({r.file for _, runs in GPU_ROWS for r in runs})
    return "\n".join(lines) + "\n\nFiles (docs/bench/): " + ", ".join(f"`{f}`" for f in files) + ".\n"


def cpu_md() -> str:
    lines = ["| workload | device | date | env-steps/s | T = 30 s rollouts/s | s per rollout a process | command |",
             "| --- | --- | --- | ---: | ---: | ---: | --- |"]
    for what, file, floor in CPU_ROWS:
        data = load(file)
        runs = [Run(file, r["engine"], floor, xla_flags="") for r in data["results"]
                if r["engine"].startswith("mujoco-c") and r["floor"] == floor]
        steps = next((r.row for r in runs if r.row["engine"] == "mujoco-c"), None)
        roll = next((r.row for r in runs if r.row["engine"] == "mujoco-c-rollout"), None)
        rate = f"{steps['env_steps_per_s']:,.0f} ({steps['steps_per_s_per_process']:,.0f} a process)" if steps else "-"
        rps = f"{roll['rollouts_per_s']:.3f}" if roll else "-"
        spr = f"{roll['s_per_30s_rollout']:.1f} (scaled from {roll['measured_duration']:g} s)" if roll else "-"
        lines.append(f"| {what} | {runs[0].device} | {runs[0].info['date']} | {rate} | {rps} | {spr} | "
                     f"`{c_pool_command(runs)}` |")
    files = [file for _, file, _ in CPU_ROWS]
    return "\n".join(lines) + "\n\nFiles (docs/bench/): " + ", ".join(f"`{f}`" for f in files) + ".\n"


# The fair pool: the MJX model's own MJCF in plain MuJoCo (bench --c-pool; on the soft floor the
# near-robot floor), per solver setting: its 2 s check (soft: against the full field; hard:
# against the package's Newton 4) and its whole T = 30 s rollouts.
# (file, which call): the pools of the GPU rows' call first, then a pool of every setting that
# ran in another call on another machine of the same kind.
FAIR_POOL_FILES = (("h100_2026-12-22_soft_cpu_pool_near_robot_edge_rows.json", "the GPU rows' call"),
                   ("h100_2026-12-22_hard_cpu_pool_same_mjcf_edge_rows.json", "the GPU rows' call"),
                   ("h100_2026-12-22_soft_cpu_pool_near_robot_edge_rows_slots48.json", "the GPU rows' call"),
                   ("h100_2026-12-22_soft_cpu_pool_near_robot_edge_rows_b1024call.json", "the 1024 rollouts' call"),
                   ("h100_2026-12-22_soft_cpu_pool_near_robot_exact_fused.json", "the fdee5a4 call"),
                   ("h100_2026-12-22_hard_cpu_pool_same_mjcf_exact_fused.json", "the fdee5a4 call"),
                   ("h100_2026-12-22_soft_cpu_pool_near_robot.json", "another call"),
                   ("h100_2026-12-22_hard_cpu_pool_same_mjcf.json", "another call"))


def fair_pool_md() -> str:
    lines = ["| floor | solver | device | date | call | 2 s check: COM / path, tactile corr | T = 30 s rollouts/s | "
             "s per rollout a process | env-steps/s | MuJoCo's share | command |",
             "| --- | --- | --- | --- | --- | --- | ---: | ---: | ---: | ---: | --- |"]
    for file, call in FAIR_POOL_FILES:
        data = load(file)
        info, rows = data["info"], data["results"]
        checks = {(r["solver"], r["iterations"]): r for r in rows if r["engine"] == "mujoco-c-pool-fidelity"}
        settings = ",".join(f"{s}:{i}" for s, i in checks)
        for r in (r for r in rows if r["engine"] == "mujoco-c-pool-rollout"):
            c = checks[(r["solver"], r["iterations"])]
            verdict = "passes" if c["passes"] else "**fails**"
            fair = " (the fair baseline)" if r.get("fair_baseline") else ""
            slots = r.get("slots_per_link") or 0  # 0: the hard floor, which has no block slots
            if slots and slots != 36:
                fair += f", {slots} block slots a link"
            slots_flag = f" --slots-per-link {slots}" if slots and slots != 36 else ""
            host = f"CPU, {r['processes']} processes ({info['cpus']}-core {Run.card(info)} host)"
            lines.append(f"| {r['floor']} | {r['solver']} {r['iterations']}{fair} | {host} | {info['date']} | {call} | "
                         f"{c['com_deviation_over_path']:.3f}, {c['min_tactile_corr']:.3f}: {verdict} | "
                         f"{r['rollouts_per_s']:.3f} | {r['s_per_rollout']:.1f} | {r['env_steps_per_s']:,.0f} | "
                         f"{100 * r['mujoco_share']:.0f}% | `python -m snake_mjx.bench --floors {r['floor']} --no-mjx "
                         f"--processes {r['processes']} --rollouts 1 --duration {r['duration']:g} --batches '' "
                         f"--c-pool {settings}{slots_flag}` |")
    return "\n".join(lines) + "\n\nFiles (docs/bench/): " + ", ".join(f"`{f}`" for f, _ in FAIR_POOL_FILES) + ".\n"


# The GPU against the fair pool of its own call, on one host: (floor, the call, the GPU's rollouts,
# the pool): the tables' call, the 1024 rollouts' call, and the fdee5a4 call on another machine
# (the code one commit pair before the tables': docs/performance.md's A/B table, call 6).
SAME_CALL = (("soft", "the tables' call", SOFT_ROLLOUTS, FAIR_POOL_FILES[0][0]),
             ("hard", "the tables' call", HARD_ROLLOUTS, FAIR_POOL_FILES[1][0]),
             ("soft", "the 1024 rollouts' call (the best batch)", SOFT_ROLLOUTS_1024, FAIR_POOL_FILES[3][0]),
             ("soft", "the fdee5a4 call",
              Run("h100_2026-12-22_soft_rollouts256_T30_exact_fused.json", "mjx-rollout", "soft"), FAIR_POOL_FILES[4][0]),
             ("hard", "the fdee5a4 call",
              Run("h100_2026-12-22_hard_rollouts256_T30_steps_exact_fused.json", "mjx-rollout", "hard"),
              FAIR_POOL_FILES[5][0]))
TARGET_RATIO = 15  # issue 50: the GPU's T = 30 s rollouts/s at least 15x the fair pool's


def versus_md() -> str:
    lines = ["| floor | call | device | date | GPU: T = 30 s rollouts/s (population) | fair pool: T = 30 s rollouts/s "
             "(setting, processes) | GPU / pool |", "| --- | --- | --- | --- | ---: | ---: | ---: |"]
    for floor, call, gpu, file in SAME_CALL:
        pool = next(r for r in load(file)["results"] if r.get("fair_baseline"))
        if load(file)["info"]["date"] != gpu.info["date"] or gpu.row["duration"] != pool["duration"]:
            raise SystemExit(f"error: {file} and {gpu.file} are not one call's rows")
        lines.append(f"| {floor} | {call} | {gpu.device} and its host | {gpu.info['date']} | "
                     f"{gpu.row['rollouts_per_s']:.2f} ({gpu.row['population']}) | "
                     f"{pool['rollouts_per_s']:.3f} ({pool['solver']} {pool['iterations']}, {pool['processes']}) | "
                     f"{gpu.row['rollouts_per_s'] / pool['rollouts_per_s']:.1f}x |")
    return "\n".join(lines) + "\n"


# Revisions of the package side by side on one card (experiments/bench_revisions.sh): per call,
# docs/bench/ab/<call>/<row>_<revision>_<k>.json. (revision, what its code is), in the table's
# order, each a commit (its changes to the step since the row above) or a commit with one group
# of static-rows sites put back to `.at[].set` (experiments/static_rows_variants.py); a revision
# a call did not run shows "-".
AB_CALLS = ("h100_2026-12-22_call1", "h100_2026-12-22_call2", "h100_2026-12-22_call3",
            "h100_2026-12-22_call4", "h100_2026-12-22_call5", "h100_2026-12-22_call6")
# (file prefix, what the row is, the calls that ran it)
AB_ROWS = (("hard_step_b1024", "hard step, Newton, batch 1024", AB_CALLS[:2] + AB_CALLS[4:]),
           ("soft_step_b256", "soft step, Newton, batch 256", AB_CALLS))
AB_REVISIONS = (
    ("0994c08", "the robot's Jacobian columns dof-major"),
    ("b6af8f4", "+ a contact's rows summed before their scatter into the block coupling"),
    ("bc2395d", "+ one walk over the contacts' spans (5445705); the Schur complement in the row groups' space"),
    ("f329a1e", "+ rows at static indices as one gather"),
    ("bcf21c8", "+ those rows as slices of the parts"),
    ("bcf21c8_treepass_scatter", "bcf21c8, the tree passes' rows scattered"),
    ("bcf21c8_floor_scatter", "bcf21c8, the block slots' qpos, qvel and body_pos scattered"),
    ("bcf21c8_servo_scatter", "bcf21c8, the servo references' qvel scattered"),
    ("bcf21c8_mass_scatter", "bcf21c8, M's robot part scattered into its lower triangle"),
    ("bcf21c8_assemble_scatter", "bcf21c8, the solve's robot-and-block vectors scattered (97c588d's step)"),
    ("4b8f9b6", "97c588d's step"),
    ("4b8f9b6_gram_splitk8", "4b8f9b6, the direction's two 20 x 20 products split in 8 parts"),
    ("4b8f9b6_gram_splitk16", "4b8f9b6, the same in 16 parts"),
    ("4b8f9b6_gram_mulreduce", "4b8f9b6, those products as a multiply and a sum"),
    ("4b8f9b6_xla_triton_gemm_any", "4b8f9b6 under `--xla_gpu_triton_gemm_any=true`"),
    ("d315b08", "the Schur complement's two products by cuBLAS, then the fused solve (schur_solve \"fused\")"),
    ("d315b08_fused_complement", "d315b08, the complement formed in the fused solve's kernel (\"fused_complement\", since removed)"),
    ("bd450ce", "the exact line search by a sort of the breakpoints (line_search \"exact\")"),
    ("bd450ce_exact_fused", "bd450ce, that search in one kernel, a bisection in place of the sort (\"exact_fused\")"),
    ("fdee5a4", "\"exact_fused\" the GPU's default (84d9598): bd450ce_exact_fused's step"),
    ("eca208b", "+ a pyramidal contact's rows from its edges' 6-vectors against cdof, no Jacobian pair per body"),
    ("f5d4c3b", "+ J^T f's block part summed a contact at a time before its scatter (the tables' code)"),
)


def ab_md() -> str:
    columns = [(row, what, call) for row, what, calls in AB_ROWS for call in calls]
    head = " | ".join(f"{what}, call {call.split('call')[-1]}" for _, what, call in columns)
    lines = [f"| revision | code | {head} |", "| --- | --- |" + " ---: |" * len(columns)]
    files = set()
    for rev, what in AB_REVISIONS:
        cells = []
        for row, _, call in columns:
            found = sorted(f for f in (BENCH / "ab" / call).glob(f"{row}_{rev}_*.json")
                           if re.fullmatch(rf"{re.escape(row)}_{re.escape(rev)}_\d+\.json", f.name))
            floor, batch = row.split("_step_b")
            runs = []
            for f in found:  # the file's row at this floor and batch; a file without one is an error
                rows = [r for r in json.loads(f.read_text())["results"]
                        if (r["engine"], r["floor"], r["batch"]) == ("mjx", floor, int(batch))]
                if len(rows) != 1:
                    raise SystemExit(f"error: {f} holds {len(rows)} mjx {floor} batch {batch} rows, not one")
                runs.append(rows[0])
            files.update(f"ab/{call}/{f.name}" for f in found)
            cells.append(", ".join(f"{r['step_latency_ms']:.2f}" for r in runs) + " ms" if runs else "-")
        lines.append(f"| {rev} | {what} | " + " | ".join(cells) + " |")
    devices = {json.loads((BENCH / f).read_text())["info"]["device"] for f in files}
    if len(devices) != 1:
        raise SystemExit(f"error: the A/B files ran on {sorted(devices)}, not one kind of card")
    return "\n".join(lines) + f"\n\n{len(files)} JSON files under docs/bench/ab/ ({', '.join(AB_CALLS)}).\n"


def levers_md() -> str:
    lines = ["| lever | device | date | without | with | without / with |",
             "| --- | --- | --- | ---: | ---: | ---: |"]
    commands = []
    for what, without, with_ in LEVER_ROWS:
        unit = measure(without[0])[1]
        va, vb = [measure(r)[0] for r in without], [measure(r)[0] for r in with_]
        mean = lambda v: sum(v) / len(v)  # noqa: E731
        runs = without + with_
        lines.append(f"| {what} | {same(runs, lambda r: r.device)} | {same(runs, lambda r: r.info['date'])} | "
                     f"{one(va, '{:.2f}')} {unit} | {one(vb, '{:.2f}')} {unit} | {mean(va) / mean(vb):.2f}x |")
        commands.append(f"- {what.split(';')[0]}: without `{check_one_command(without)}`; "
                        f"with `{check_one_command(with_)}`")
    files = sorted({r.file for _, a, b in LEVER_ROWS for r in a + b})
    return ("\n".join(lines) + "\n\nThe commands of each row, without the lever and with it:\n\n" + "\n".join(commands)
            + "\n\nFiles (docs/bench/): " + ", ".join(f"`{f}`" for f in files) + ".\n")


def trace_md() -> str:
    r = TRACE.row
    lines = [f"{TRACE.device}, {TRACE.info['date']}, `{TRACE.command()}` (file `{TRACE.file}`): "
             f"{r['wall_ms']:.2f} ms a step traced ({r['untraced_wall_ms']:.2f} untraced), of which kernels "
             f"busy {r['busy_ms']:.2f} ms and the device idle between them {r['idle_ms']:.2f} ms; "
             f"{r['kernels_per_step']:.0f} kernels a step.", "",
             "| stage of the step | kernel ms a step | kernels a step |", "| --- | ---: | ---: |"]
    for st in r["stages"]:
        lines.append(f"| {st['stage'].strip()} | {st['kernel_ms']:.3f} | {st['kernels']:.0f} |")
    return "\n".join(lines) + "\n"


# The 2 s check of experiments/lever_fidelity.py (its JSON's row names), in the page's order.
FIDELITY_ROWS = (
    ("arrow Newton 4 / line search 6, every contact, dt 2 ms (the package default but for its cap of 384)",
     "arrow Newton (no cap)"),
    ("contact cap 256", "arrow Newton + cap 256"),
    ("contact cap 256, exact line search", "arrow Newton + cap 256 + exact line search"),
    ("contact cap 160 (MJX's dense Newton)", "contact cap 160"),
    ("dt 4 ms, cap 160 (dense)", "dt 4 ms + cap 160"),
    ("dt 8 ms, cap 256", "arrow Newton + cap 256 + dt 8 ms"),
    ("dt 8 ms, cap 256, exact line search", "arrow Newton + cap 256 + exact line search + dt 8 ms"),
    ("dt 12 ms, cap 256", "arrow Newton + cap 256 + dt 12 ms"),
    ("dt 16 ms, cap 256", "arrow Newton + cap 256 + dt 16 ms"),
    ("Newton 3 iterations, dt 8 ms, cap 256, exact line search",
     "arrow Newton + cap 256 + exact line search + dt 8 ms + Newton 3"),
    ("Newton 2 iterations, cap 160 (dense)", "Newton 2 + cap 160"),
    ("Newton 1 iteration, cap 160 (dense)", "Newton 1 + cap 160"),
    ("line search 3 steps, cap 160 (dense)", "line search 3 + cap 160"),
    ("Newton 2 / line search 3, cap 256 (dense)", "cap 256 + Newton 2 + line search 3"),
    ("Newton 2 / line search 3, dt 4 ms, cap 256", "arrow Newton + cap 256 + Newton 2 + line search 3 + dt 4 ms"),
    ("CG 8 iterations, cap 160", "CG 8 + cap 160"),
    ("elliptic cones, cap 160, against the pyramidal reference",
     "elliptic cones + cap 160, against the pyramidal reference"),
    ("24 block slots per link (of 36), cap 160", "cap 160 + 24 slots"),
)


def passes(r: dict) -> bool:
    """tests/test_floor.py's thresholds: COM within 10% of the path, every link's tactile
    correlation above 0.9 and mean within 10%, no cell in reach without a block."""
    return (r["com_deviation_over_path"] < 0.10 and r["min_tactile_corr"] > 0.9
            and r["max_mean_tactile_error"] < 0.10 and r["pool_overflow"] == 0)


def fidelity_md() -> str:
    data = json.loads((RESULTS / "lever_fidelity.json").read_text())
    lines = ["| setting | COM deviation / path | min tactile corr | max error of a link's mean s_i | "
             "cells in reach without a block | passes |", "| --- | ---: | ---: | ---: | ---: | --- |"]
    for what, key in FIDELITY_ROWS:
        r = data[key]
        lines.append(f"| {what} | {r['com_deviation_over_path']:.3f} | {r['min_tactile_corr']:.3f} | "
                     f"{r['max_mean_tactile_error']:.3f} | {r['pool_overflow']} | {'yes' if passes(r) else '**no**'} |")
    return "\n".join(lines) + "\n\nFile: `experiments/results/lever_fidelity.json`.\n"


# A found gait scored under the levers (evaluate CLI, 5 runs of T = 30 s with feedback, seed 0,
# every contact): (gait, file under experiments/results/). The first row of a gait is its default.
GAIT_ROWS = (
    ("alpha T30", "evaluate_alpha_T30_soft_T30_treepass_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_newton8_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_exactls_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_newton2_ls3_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_dt4ms_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_dt4ms_newton2_ls3_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_dt8ms_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_dt8ms_exactls_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_dt8ms_exactls_newton3_cpu.json"),
    ("alpha T30", "evaluate_alpha_T30_soft_T30_dt8ms_exactls_newton8_cpu.json"),
    ("paper's alpha", "evaluate_paper_alpha_soft_T30_cpu.json"),
    ("paper's alpha", "evaluate_paper_alpha_soft_T30_dt4ms_cpu.json"),
    ("paper's alpha", "evaluate_paper_alpha_soft_T30_dt8ms_cpu.json"),
    ("paper's alpha", "evaluate_paper_alpha_soft_T30_dt4ms_newton2_ls3_cpu.json"),
)


def gait_md() -> str:
    lines = ["| gait | settings (`evaluate --set`) | f | V (m/s) | P (W) | P / default P | file |",
             "| --- | --- | ---: | ---: | ---: | ---: | --- |"]
    base = {}
    for gait, file in GAIT_ROWS:
        d = json.loads((RESULTS / file).read_text())
        if d["duration"] != 30 or not d["feedback"] or d["seed"] != 0 or d["floor"] != "soft":
            raise SystemExit(f"error: {file} is not a soft T = 30 s evaluation with feedback, seed 0")
        sets = " ".join(f"`sim.{k}={v:g}`" if isinstance(v, float) else f"`sim.{k}={v}`"
                        for k, v in ((d.get("model_overrides") or {}).get("sim") or {}).items()) or "defaults"
        m, s = d["mean"], d["std"]
        base.setdefault(gait, m["P"])
        lines.append(f"| {gait} | {sets} | {m['f']:.0f} ± {s['f']:.0f} | {m['V']:.4f} ± {s['V']:.4f} | "
                     f"{m['P']:.0f} ± {s['P']:.0f} | {m['P'] / base[gait]:.2f} | `{file}` |")
    return "\n".join(lines) + "\n"


def cap_md() -> str:
    rows = json.loads((RESULTS / "cap_static.json").read_text())
    lines = ["| contact cap | E (Pa) | contacts pressing | sinkage (mm) | full field (mm) | error |",
             "| ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        err = round(r["sinkage_error"] * 100)
        lines.append(f"| {r['cap'] or 'none'} | {r['E']:,.0f} | {r['contacts_pressing']} | {r['sinkage_m'] * 1e3:.1f} | "
                     f"{r['full_field_sinkage_m'] * 1e3:.1f} | {f'{err:+d}%' if err else '0%'} |")
    return "\n".join(lines) + "\n\nFile: `experiments/results/cap_static.json`.\n"


def blocks() -> dict[str, str]:
    return {"gpu": gpu_md(), "cpu": cpu_md(), "cpu_fair": fair_pool_md(), "versus": versus_md(), "trace": trace_md(), "ab": ab_md(), "levers": levers_md(),
            "fidelity": fidelity_md(), "gait": gait_md(), "cap": cap_md()}


def fill(text: str, blocks: dict[str, str], doc: Path) -> str:
    """`text` with each generated block replaced (markers must exist; a missing one is an error)."""
    for name, body in blocks.items():
        pattern = re.compile(rf"(<!-- BEGIN generated:{re.escape(name)} -->\n).*?(<!-- END generated:{re.escape(name)} -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"error: {doc} has no generated:{name} block")
        text = pattern.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), text)
    return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--doc", type=Path, default=DOC)
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 if the page differs")
    a = p.parse_args(argv)
    old = a.doc.read_text()
    new = fill(old, blocks(), a.doc)
    if a.check:
        if new != old:
            sys.stdout.writelines(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                                       str(a.doc), "generated"))
            print(f"error: {a.doc} differs from its generated tables: run python experiments/performance_tables.py",
                  file=sys.stderr)
            return 1
        print(f"{a.doc} is up to date")
        return 0
    a.doc.write_text(new)
    print(f"updated {a.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
