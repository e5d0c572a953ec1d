#!/usr/bin/env bash
# GA searches of issue 5 on one floor: 3 seeds side by side (one batch), with the paper's
# objective (A = 100, B = 1, feedback on). Usage:
#   bash experiments/search_floor.sh soft|hard [TIME_LIMIT_S] [extra snake_mjx.search options]
# The budget config (experiments/configs/repro_<floor>.toml) says what differs from the paper.
# With a time limit the search gets SIGTERM (itself only: a ptxas compiling under it must not
# die of it), checkpoints, and a re-run continues it. The small
# result files are copied to experiments/results/search_<floor>/.
set -uo pipefail
floor=$1; limit=${2:-0}; shift $(( $# >= 2 ? 2 : 1 ))
out=experiments/runs/$floor
cmd=(python3 -m snake_mjx.search --config experiments/configs/repro_$floor.toml --runs 3 --out "$out" --no-top-view "$@")
if [ "$limit" -gt 0 ]; then timeout --foreground -k 60 -s TERM "$limit" "${cmd[@]}"; else "${cmd[@]}"; fi
code=$?
dest=experiments/results/search_$floor
mkdir -p "$dest"
cp "$out"/config.toml "$dest"/ 2>/dev/null
[ -f "$out"/convergence.png ] && cp "$out"/convergence.png "$dest"/
for d in "$out"/run_*; do mkdir -p "$dest/$(basename "$d")"; cp "$d"/history.csv "$d"/best.json "$dest/$(basename "$d")"/; done
echo "search_floor $floor: exit $code, results in $dest"
