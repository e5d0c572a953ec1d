# Device call 2 of session 3 (about 10 minutes): the hard-floor rollout benchmark of issue 3 (full
# T = 30 s rollouts of 64 and 4096 individuals, the 16-core C pool running the same controller
# beside them), the hard-floor GA search (3 seeds, one batch; SIGTERM checkpoints it at its
# limit), the validation matrix of Figure 14 on both floors (VALIDATE_S s of simulated time), and
# issue 6's sweep of the soft-found and hard-found parameters over E = 1e3..1e5 Pa and hard.
source experiments/device/setup.sh
timeout 170 python3 -m snake_mjx.bench --floors hard --solvers Newton --rollouts 64,4096 \
  --duration 30 --c-duration 2 --batches '' --out $OUT/bench_hard_rollouts.json 2>&1 | q
echo "== bench done at $SECONDS s"
search hard ${SEARCH_UNTIL:-330}
validation ${VALIDATE_UNTIL:-450} ${VALIDATE_S:-10}
timeout $(( ${LIMIT:-575} - SECONDS )) bash experiments/sweep_floors.sh evaluate 2>&1 | q
tar czf $OUT/sweep.tgz experiments/results/sweep_eval_*
echo "== sweep done at $SECONDS s"
