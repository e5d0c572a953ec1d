#!/usr/bin/env bash
# The floor sweeps of docs/results.md ("Floor stiffness") over E = 1e3 .. 1e5 Pa (8 log-spaced
# values) and the hard floor, with experiments/configs/sweep.toml. Usage:
#   bash experiments/sweep_floors.sh STAGE [TIME_LIMIT_S [snake_mjx options, e.g. --duration 2]]
#   evaluate  the soft-found (alpha) and hard-found (beta) best parameters of the searches
#             (experiments/results/search_{soft,hard}, the run with the smallest f) on every floor
#   search    an independent GA per floor, all floors in one batch (resumes when re-run)
#   robust    one GA scored on all 8 soft floors at once (mean f), then its best evaluated on
#             every floor like alpha and beta, to compare with the per-floor optima of `search`
# Runs go to experiments/runs/sweep_*; sweep.csv and the plots are copied to experiments/results/.
# A time limit SIGTERMs the GA (itself only: a ptxas compiling under it must not die of it): it
# checkpoints, writes what it has, and the same command continues it; robust's evaluation of its
# best runs after the limit.
set -uo pipefail
stage=$1; limit=${2:-0}; shift $(( $# >= 2 ? 2 : 1 ))
E=1e3:1e5:8
floors=$(python3 -c "from snake_mjx.optim.sweep import parse_moduli; print(','.join(repr(float(e)) for e in parse_moduli('$E')))")
cfg=experiments/configs/sweep.toml
best() {  # the best.json with the smallest f of a search folder (snake_mjx.search.best_file)
  python3 -c "import sys; from snake_mjx.optim.search import best_file; print(best_file(sys.argv[1]))" "$1"
}
limited() { if [ "$limit" -gt 0 ]; then timeout --foreground -k 60 -s TERM "$limit" "$@"; else "$@"; fi; }
keep() {  # small result files of a run folder -> experiments/results/<name>
  local dest=experiments/results/$(basename "$1"); mkdir -p "$dest"
  cp "$1"/sweep.csv "$1"/sweep.json "$1"/*.png "$dest"/ 2>/dev/null
  for c in "$1"/*/config.toml "$1"/config.toml; do [ -f "$c" ] && mkdir -p "$dest/$(dirname "${c#$1/}")" && cp "$c" "$dest/${c#$1/}"; done
  true
}
case $stage in
  evaluate)
    for who in soft hard; do
      p=$(best experiments/results/search_$who) || exit
      name=sweep_eval_$( [ $who = soft ] && echo alpha || echo beta )
      python3 -m snake_mjx.sweep --E $E,hard --mode evaluate --params "$p" --config $cfg \
        --out experiments/runs/$name "$@" && keep experiments/runs/$name
    done ;;
  search)
    limited python3 -m snake_mjx.sweep --E $E,hard --mode search --config $cfg --out experiments/runs/sweep_search "$@"
    keep experiments/runs/sweep_search ;;
  robust)
    limited python3 -m snake_mjx.search --floors "$floors" --aggregate mean --config $cfg --runs 1 \
      --out experiments/runs/sweep_robust --no-top-view "$@"
    mkdir -p experiments/results/sweep_robust
    cp experiments/runs/sweep_robust/{history.csv,best.json,config.toml} experiments/results/sweep_robust/ 2>/dev/null
    [ -f experiments/runs/sweep_robust/best.json ] && python3 -m snake_mjx.sweep --E $E,hard --mode evaluate \
      --params experiments/runs/sweep_robust/best.json --config $cfg --out experiments/runs/sweep_eval_robust "$@" \
      && keep experiments/runs/sweep_eval_robust ;;
  *) echo "usage: $0 evaluate|search|robust [TIME_LIMIT_S [snake_mjx options]]" >&2; exit 2 ;;
esac
