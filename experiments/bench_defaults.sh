#!/usr/bin/env bash
# docs/performance.md's current GPU and CPU-pool rows in one call on one GPU host (GPU):
#
#   bash experiments/bench_defaults.sh OUT_DIR [GATE_WAIT_S]
#
# First the fair CPU pools on every core (soft CG 5, hard CG 10: each floor's fastest setting
# that passes the 2 s check; add the others with C_POOL_SOFT / C_POOL_HARD), alone on the host,
# the soft pool also with 48 block slots a link (the slots lever beside the default 36).
# Then the MJX rows at the package's defaults as bench processes side by side under --gate: they
# compile at once (GATE_WAIT_S, default 170 s, is how long the first waits for the others), then
# time one at a time under a file lock. Last, SEARCH_GENERATIONS (default 2; 0 skips it)
# generations of the default soft search. On two H100 machines the pools and the bench rows took
# 6.4 and 7.3 minutes; the two generations add about 2.5 (SEARCH_GENERATIONS=0 skips them). Every
# JSON and log goes to OUT_DIR, and OUT_DIR.tgz packs them (one file to copy off a machine).
set -uo pipefail
out=${1:?usage: bench_defaults.sh OUT_DIR [GATE_WAIT_S]}; wait_s=${2:-170}
mkdir -p "$out"
export XLA_PYTHON_CLIENT_PREALLOCATE=false  # several processes share the card
bench() { python3 -m snake_mjx.bench "$@"; }
t0=$(date +%s)
bench --floors soft --no-mjx --batches '' --rollouts 1 --duration 30 --c-pool "${C_POOL_SOFT:-CG:5}" \
  --out "$out/pool_soft.json" > "$out/pool_soft.log" 2>&1
bench --floors soft --no-mjx --batches '' --rollouts 1 --duration 30 --c-pool "${C_POOL_SOFT:-CG:5}" \
  --slots-per-link 48 --out "$out/pool_soft_slots48.json" > "$out/pool_soft_slots48.log" 2>&1
bench --floors hard --no-mjx --batches '' --rollouts 1 --duration 30 --c-pool "${C_POOL_HARD:-CG:10}" \
  --out "$out/pool_hard.json" > "$out/pool_hard.log" 2>&1
echo "# pools done at $(( $(date +%s) - t0 )) s"
gate="$out/gate:6:$(( $(date +%s) + wait_s ))"
bench --floors soft --solvers Newton --batches 256,1024,4096 --steps 200 --no-c --gate "$gate" \
  --out "$out/soft_steps.json" > "$out/soft_steps.log" 2>&1 &
bench --floors soft --solvers Newton --batches 256 --steps 200 --no-c --slots-per-link 48 --gate "$gate" \
  --out "$out/soft_steps_slots48.json" > "$out/soft_steps_slots48.log" 2>&1 &
bench --floors soft --batches '' --rollouts 256 --duration 30 --no-c --gate "$gate" \
  --out "$out/soft_rollouts.json" > "$out/soft_rollouts.log" 2>&1 &
bench --floors soft --batches '' --rollouts 256 --duration 30 --no-c --slots-per-link 48 --gate "$gate" \
  --out "$out/soft_rollouts_slots48.json" > "$out/soft_rollouts_slots48.log" 2>&1 &
bench --floors hard --batches 256,1024 --rollouts 256 --duration 30 --no-c --gate "$gate" \
  --out "$out/hard.json" > "$out/hard.log" 2>&1 &
bench --floors soft --trace 256 --steps 20 --batches '' --no-c --gate "$gate" --trace-dir "$out/trace" \
  --out "$out/soft_trace.json" > "$out/soft_trace.log" 2>&1 &
wait
echo "# bench rows done at $(( $(date +%s) - t0 )) s"
generations=${SEARCH_GENERATIONS:-2}
if [ "$generations" -gt 0 ]; then
  python3 -m snake_mjx.search --floor soft --population 64 --duration 30 --generations "$generations" \
    --out "$out/search_soft" > "$out/search_soft.log" 2>&1
  echo "# search done at $(( $(date +%s) - t0 )) s"
fi
for f in "$out"/*.log; do echo "== $f"; grep -v "^#" "$f" | tail -n 25; done
tar czf "$out.tgz" --exclude=trace --exclude=checkpoints -C "$(dirname "$out")" "$(basename "$out")"
echo "wrote $out.tgz"
