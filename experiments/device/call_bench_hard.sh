# The shorter device call used when under 8 device minutes were left: the soft-floor lever
# benchmark, then the hard-floor search (3 seeds in one batch, stopped by SIGTERM, checkpointed).
source experiments/device/setup.sh
timeout 120 python3 -m snake_mjx.bench --floors soft --steps 100 --solvers Newton --batches 256 \
  --max-contact-points 160 --rollouts 256 --duration 2 --c-duration 1 \
  --c-steps 500 --out $OUT/bench_soft_newton_cap160.json 2>&1 | q
echo "== bench done at $SECONDS s"
bash experiments/search_floor.sh hard $(( 265 - SECONDS )) 2>&1 | q | tail -12
tar czf $OUT/hard.tgz experiments/runs/hard experiments/results/search_hard
echo "== hard done at $SECONDS s"
