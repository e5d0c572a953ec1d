#!/usr/bin/env bash
# Soft-floor speed levers of issue 3 (docs/benchmarks.md): one configuration per bench call, all
# on the same device in one session. Usage: bash experiments/bench_soft_levers.sh OUTDIR
set -uo pipefail
out=${1:-bench_out}
mkdir -p "$out"
B="python3 -m snake_mjx.bench --floors soft --steps 100"
# the contact cap and 24 slots per link with CG, over batch sizes, with the 16-core C pool
$B --solvers CG --batches 64,256,1024,4096 --max-contact-points 160 --slots-per-link 24 \
   --c-steps 500 --out "$out/soft_cg_cap160_s24.json"
$B --no-c --solvers Newton --batches 256 --max-contact-points 160 --slots-per-link 24 \
   --out "$out/soft_newton_cap160_s24.json"
$B --no-c --solvers Newton --batches 256 --max-contact-points 160 --out "$out/soft_newton_cap160.json"
$B --no-c --solvers CG --batches 256 --out "$out/soft_cg.json"
# full rollouts (CPG + physics + fitness), 2 s, with the fastest step configuration
$B --solvers CG --batches "" --max-contact-points 160 --slots-per-link 24 --c-duration 1 \
   --rollouts 256 --duration 2 --out "$out/soft_rollout_cg_cap160_s24.json"
