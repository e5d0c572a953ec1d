# The benchmark call for issues 2 and 3 (all under the package's full float32):
#   1. issue 2: the soft-floor step with the contact cap at batches 64, 1024, 8192 beside the
#      16-core plain-MuJoCo pool on the full static field (until SOFT_UNTIL s);
#   2. issue 3: full T = 30 s hard-floor rollouts of 64 and 4096 individuals beside the 16-core
#      C pool running the same controller (until HARD_UNTIL s);
#   3. issue 3: 1 s soft-floor rollouts of 256 individuals (the target's generation) beside the
#      C pool (until LIMIT s).
# Stage ends are absolute times (s since the call started); bench.py keeps what it measured.
source experiments/device/setup.sh
bench() { local until=$1; shift
  timeout $(( until - SECONDS )) python3 -m snake_mjx.bench "$@" 2>&1 | q
  echo "== bench $* done at $SECONDS s"; }
bench ${SOFT_UNTIL:-270} --floors soft --solvers Newton --max-contact-points 160 \
  --batches 64,1024,8192 --steps 10 --c-steps 300 --out $OUT/bench_soft_steps.json
bench ${HARD_UNTIL:-470} --floors hard --solvers Newton --rollouts 64,4096 --duration 30 \
  --c-duration 2 --batches '' --out $OUT/bench_hard_rollouts30.json
bench ${LIMIT:-585} --floors soft --solvers Newton --max-contact-points 160 --rollouts 256 \
  --duration 1 --c-duration 1 --batches '' --out $OUT/bench_soft_rollouts256.json
