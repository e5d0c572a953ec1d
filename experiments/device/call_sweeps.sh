# Issue 6's GA sweeps in one device call, side by side on the one GPU (their compiles overlap on
# the CPU cores; each process gets 45% of the GPU memory instead of JAX's default 75%):
#   bash experiments/device/call_sweeps.sh [DURATION_S]
# `sweep_floors.sh search` (a GA per floor, hard first, SIGTERM at SEARCH_UNTIL s) and
# `sweep_floors.sh robust` (one GA on the 8 soft floors, SIGTERM at ROBUST_UNTIL s, then its best
# evaluated on all 9 floors: ~250 s on an H200 beside nothing, more beside the search). At LIMIT s
# whatever still runs is stopped and everything is tarred into $OUT/sweeps.tgz; the logs are in
# $OUT/*.log as they grow, so they come back even if the call is cut. Carry
# experiments/runs/sweep_search and experiments/runs/sweep_robust to continue an earlier call's.
source experiments/device/setup.sh
export XLA_PYTHON_CLIENT_MEM_FRACTION=0.45
T=${1:-2}
bash experiments/sweep_floors.sh search $(( ${SEARCH_UNTIL:-560} - SECONDS )) --duration $T 2>&1 | q > $OUT/search.log &
bash experiments/sweep_floors.sh robust $(( ${ROBUST_UNTIL:-280} - SECONDS )) --duration $T 2>&1 | q > $OUT/robust.log &
while [ -n "$(jobs -r)" ] && [ $SECONDS -lt ${LIMIT:-575} ]; do sleep 2; done
[ -n "$(jobs -r)" ] && { echo "== stopping what still runs at $SECONDS s"; pkill -TERM -f "python3 -m [s]nake_mjx"; sleep 3; }
echo "== sweeps done at $SECONDS s"; tail -n 3 $OUT/search.log $OUT/robust.log
tar czf $OUT/sweeps.tgz experiments/runs/sweep_search experiments/runs/sweep_robust \
  experiments/runs/sweep_eval_robust experiments/results/sweep_search experiments/results/sweep_robust \
  experiments/results/sweep_eval_robust 2>/dev/null
true
