# One device call for issues 2, 3 and 5 (the session's device time allowed one): soft-floor lever
# benchmark, then GA searches on both floors (3 seeds each, stopped by SIGTERM at their time
# limit, checkpointed), then the validation matrix. Every stage writes into $OUT as it goes.
source experiments/device/setup.sh
timeout 120 python3 -m snake_mjx.bench --floors soft --steps 100 --solvers Newton --batches 256 \
  --max-contact-points 160 --rollouts 256 --duration 2 --c-duration 1 \
  --c-steps 500 --out $OUT/bench_soft_newton_cap160.json 2>&1 | q
echo "== bench done at $SECONDS s"
bash experiments/search_floor.sh hard 65 2>&1 | q | tail -8
tar czf $OUT/hard.tgz experiments/runs/hard experiments/results/search_hard
echo "== hard done at $SECONDS s"
bash experiments/search_floor.sh soft 75 2>&1 | q | tail -8
tar czf $OUT/soft.tgz experiments/runs/soft experiments/results/search_soft
echo "== soft done at $SECONDS s"
timeout $(( 375 - SECONDS )) python3 experiments/validate.py --duration 5 --out $OUT/validation 2>&1 | q
echo "== all done at $SECONDS s"
