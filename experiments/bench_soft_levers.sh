#!/usr/bin/env bash
# Soft-floor speed levers of issue 3 (docs/benchmarks.md): one configuration per bench call, all
# on the same device in one session. Usage: bash experiments/bench_soft_levers.sh OUTDIR
# (The baseline, Newton with 36 slots and no contact cap, is in docs/bench/*_step_soft_newton.json.)
set -uo pipefail
out=${1:-bench_out}
mkdir -p "$out"
B="python3 -m snake_mjx.bench --floors soft --steps 100 --newton-hessian dense"  # as measured (session 1)
# the contact cap and 24 slots per link, Newton, with the full 2 s rollout (CPG + physics +
# fitness), and the 16-core C pool on the full static field (500 steps, and 1 s controller rollouts)
$B --solvers Newton --batches 256 --max-contact-points 160 --slots-per-link 24 \
   --rollouts 256 --duration 2 --c-duration 1 --c-steps 500 --out "$out/soft_newton_cap160_s24.json"
# the same with CG, over batch sizes
$B --no-c --solvers CG --batches 256,1024 --max-contact-points 160 --slots-per-link 24 \
   --out "$out/soft_cg_cap160_s24.json"
# the cap alone (36 slots)
$B --no-c --solvers Newton --batches 256 --max-contact-points 160 --out "$out/soft_newton_cap160.json"
