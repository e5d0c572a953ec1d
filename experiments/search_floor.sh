#!/usr/bin/env bash
# The GA searches of docs/results.md on one floor: 3 seeds side by side (one batch), with the paper's
# objective (A = 100, B = 1, feedback on). Usage:
#   bash experiments/search_floor.sh soft|hard|...|scale_soft|scale_hard|scale_hard_rolling [TIME_LIMIT_S] [options]
# The budget config (experiments/configs/repro_<floor>.toml) says what differs from the paper.
# With a time limit the search gets SIGTERM (itself only: a ptxas compiling under it must not
# die of it), checkpoints, and a re-run continues it. The small
# result files are copied to experiments/results/search_<floor>/, with the latest checkpoint
# (tens of kB): a fresh clone with no experiments/runs/<floor> continues the committed search
# from it (experiments/runs/ is not committed, and a device machine's files do not outlast it).
set -uo pipefail
floor=$1; limit=${2:-0}; shift $(( $# >= 2 ? 2 : 1 ))
out=experiments/runs/$floor
dest=experiments/results/search_$floor
if [ ! -d "$out/checkpoints" ] && [ -d "$dest/checkpoints" ]; then
  mkdir -p "$out" && cp -r "$dest/config.toml" "$dest/checkpoints" "$out"/ &&
    echo "search_floor $floor: continuing the committed search from $dest/checkpoints"
fi
config=experiments/configs/repro_$floor.toml  # or the named config (scale_soft, ...)
[ -f "experiments/configs/$floor.toml" ] && config=experiments/configs/$floor.toml
cmd=(python3 -m snake_mjx.search --config "$config" --runs 3 --out "$out" --no-top-view "$@")
if [ "$limit" -gt 0 ]; then timeout --foreground -k 60 -s TERM "$limit" "${cmd[@]}"; else "${cmd[@]}"; fi
code=$?
mkdir -p "$dest"
cp "$out"/config.toml "$dest"/ 2>/dev/null
latest=$(ls "$out"/checkpoints 2>/dev/null | grep -x '[0-9]*' | sort -n | tail -1)
if [ -n "$latest" ]; then rm -rf "$dest/checkpoints" && mkdir -p "$dest/checkpoints" &&
  cp -r "$out/checkpoints/$latest" "$dest/checkpoints/"; fi
[ -f "$out"/convergence.png ] && cp "$out"/convergence.png "$dest"/
for d in "$out"/run_*; do mkdir -p "$dest/$(basename "$d")"; cp "$d"/history.csv "$d"/best.json "$dest/$(basename "$d")"/; done
echo "search_floor $floor: exit $code, results in $dest"
