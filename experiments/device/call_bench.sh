# The short device call for issues 2 and 3 when too little device time is left for searches:
# the missing soft-floor rows (batches 64 and 1024 with the contact cap, rollouts of the search's
# batch, the 16-core C pool), where a soft step's time goes (--profile), and hard-floor rollouts.
source experiments/device/setup.sh
soft_rows ${SOFT_S:-110}
timeout $(( ${PROFILE_UNTIL:-240} - SECONDS )) python3 -m snake_mjx.bench --floors soft --solvers Newton \
  --max-contact-points 160 --batches '' --no-c --profile 96 --steps 10 --out $OUT/profile_soft.json 2>&1 | q
echo "== profile done at $SECONDS s"
timeout $(( ${LIMIT:-380} - SECONDS )) python3 -m snake_mjx.bench --floors hard --solvers Newton \
  --rollouts 64,4096 --duration 10 --c-duration 2 --batches '' --out $OUT/bench_hard_rollouts.json 2>&1 | q
echo "== hard rollouts done at $SECONDS s"
