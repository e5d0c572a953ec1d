# The one device call when only one may come (session 3): the soft-floor benchmark rows still
# missing, both GA searches (3 seeds each, one batch; SIGTERM checkpoints them at their limits,
# a re-run continues), then the Figure 14 validation matrix at VALIDATE_S s. Stage ends are
# absolute times (s since the start) so that the call ends inside the device's 10 minutes.
source experiments/device/setup.sh
timeout ${BENCH_S:-150} python3 -m snake_mjx.bench --floors soft --solvers Newton --max-contact-points 160 \
  --rollouts 96 --duration 1 --c-duration 1 --batches 64,1024 --steps 30 --c-steps 300 \
  --out $OUT/bench_soft_cap160.json 2>&1 | q
echo "== bench done at $SECONDS s"
bash experiments/search_floor.sh hard $(( ${HARD_UNTIL:-270} - SECONDS )) 2>&1 | q
tar czf $OUT/hard.tgz experiments/runs/hard experiments/results/search_hard
echo "== hard done at $SECONDS s"
bash experiments/search_floor.sh soft $(( ${SOFT_UNTIL:-470} - SECONDS )) 2>&1 | q
tar czf $OUT/soft.tgz experiments/runs/soft experiments/results/search_soft
echo "== soft done at $SECONDS s"
timeout $(( ${LIMIT:-575} - SECONDS )) python3 experiments/validate.py --duration ${VALIDATE_S:-5} \
  --out $OUT/validation 2>&1 | q
echo "== validation done at $SECONDS s"
