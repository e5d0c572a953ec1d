#!/usr/bin/env bash
# One bench row at several commits of the package, side by side on one GPU in one call: an A/B
# of code changes that leave the physics alone (the GPU machine has the working tree, not git).
#
#   bash experiments/bench_revisions.sh prepare REV...          # here: each REV's package into revisions/REV
#   bash experiments/bench_revisions.sh run OUT_DIR -- BENCH_ARGS  # there: every prepared REV and
#                                                                  # the working tree, twice each
#
# `run` starts one bench process per revision and repeat under one --gate (they compile at once,
# then time one at a time), so that every row ran on the same card within minutes. Example, the
# soft step at batch 256 and the hard steps at 256 and 1024:
#
#   bash experiments/bench_revisions.sh prepare 0994c08 bc2395d
#   bash experiments/bench_revisions.sh run /tmp/ab -- --floors soft --solvers Newton --batches 256 --steps 200 --no-c
#
# Run it where the package is on PYTHONPATH (experiments/device/run.sh puts the tree there).
# Each row's JSON is OUT_DIR/<rev>_<k>.json (rev "tree" for the working tree). Delete revisions/
# afterwards: it is not part of the project (git status shows it).
set -uo pipefail
mode=${1:?usage: bench_revisions.sh prepare REV... | run OUT_DIR -- BENCH_ARGS}; shift
if [ "$mode" = prepare ]; then
  for rev in "$@"; do
    rm -rf "revisions/$rev" && mkdir -p "revisions/$rev"
    git archive "$rev" snake_mjx | tar -x -C "revisions/$rev" || exit
  done
  exit
fi
[ "$mode" = run ] || { echo "unknown mode $mode" >&2; exit 2; }
out=${1:?usage: bench_revisions.sh run OUT_DIR -- BENCH_ARGS}; shift
[ "${1:-}" = -- ] && shift
mkdir -p "$out"
export XLA_PYTHON_CLIENT_PREALLOCATE=false
revs=(tree); for d in revisions/*/; do [ -d "$d" ] && revs+=("$(basename "$d")"); done
repeats=${REPEATS:-2}
gate="$out/gate:$(( ${#revs[@]} * repeats )):$(( $(date +%s) + ${GATE_WAIT_S:-120} ))"
for rev in "${revs[@]}"; do
  root=$PWD; [ "$rev" != tree ] && root=$PWD/revisions/$rev
  for k in $(seq "$repeats"); do
    # -P: `python -m` would put the current directory (the working tree) first on sys.path, and
    # every revision would import the working tree's package
    PYTHONPATH="$root${PYTHONPATH:+:$PYTHONPATH}" python3 -P -m snake_mjx.bench "$@" --gate "$gate" --out "$out/${rev}_$k.json" > "$out/${rev}_$k.log" 2>&1 &
  done
done
wait
for f in "$out"/*.log; do echo "== $f"; grep -v "^#" "$f" | tail -n 6; done
