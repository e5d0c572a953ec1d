# Device call 1 of session 3 (about 10 minutes): the soft-floor benchmark rows still missing
# (issue 2: batches 64 and 1024 with the contact cap; issue 3: 2 s rollouts of the search's batch,
# with the 16-core C pool beside them), then the soft-floor GA search (3 seeds, one batch), which
# SIGTERM stops and checkpoints at the time limit; a re-run continues it.
source experiments/device/setup.sh
timeout 210 python3 -m snake_mjx.bench --floors soft --solvers Newton --max-contact-points 160 \
  --rollouts 96 --duration 2 --c-duration 1 --batches 64,1024 --steps 50 --c-steps 500 \
  --out $OUT/bench_soft_cap160.json 2>&1 | q
echo "== bench done at $SECONDS s"
bash experiments/search_floor.sh soft $(( ${LIMIT:-575} - SECONDS )) 2>&1 | q
tar czf $OUT/soft.tgz experiments/runs/soft experiments/results/search_soft
echo "== soft done at $SECONDS s"
