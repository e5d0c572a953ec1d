# The benchmark calls for issues 2 and 3 (all under the package's full float32), one device call
# each (`bash experiments/device/call_bench.sh steps|rollouts|profile|caps`, carry .whl):
#   steps:    issue 2's soft-floor step with the contact cap at batches 1024 and 8192 beside the
#             16-core plain-MuJoCo pool on the full static field (until SOFT_UNTIL s), then
#             issue 3's full T = 30 s hard-floor rollouts of 1024 and 4096 individuals beside the
#             C pool running the same controller (until LIMIT s);
#   rollouts: issue 3's 1 s soft-floor rollouts of 256 individuals (the target's generation)
#             beside the C pool (until SOFT_UNTIL s), then the hard rollouts of 4096 alone;
#   profile:  where a step's time goes on the GPU (`--profile 64`), hard floor, then soft floor
#             (session 8 on an H100: the hard profile needs ~170 s for its 7 compiles and lost its
#             last stage at 150 s; the soft one measured 3 of 7 stages in 240 s);
#   caps:     the soft step at batch 64 with the contact caps 160, 256 and 384 (what the caps that
#             keep the floor's support at rest cost, docs/results.md; 75 s a cap was too short in
#             session 8: import, model and compile take longer);
#   levers:   issue 3's levers on the soft step, one process per row side by side (bench.py's
#             --gate: they compile at once on the 16 cores, then time one at a time), with the
#             soft and hard profiles beside them (session 9); session 10 adds the arrow Newton
#             solve (--newton-hessian arrow, snake_mjx/newton.py) and drops the rows that failed
#             the fidelity check or are model changes (Newton 1, elliptic, 24 slots, cap 384).
#   target:   issue 3's two targets with the arrow solve on one host (session 14 measured the
#             arrow step on an H200 but only against session 7's pool on another host): the C
#             pools, then 256 soft rollouts of the full T = 30 s, then the step at 256 and 1024
#             (until SOFT_UNTIL s); then the same 256 rollouts at dt = 8 ms (until LIMIT s; LEVERS
#             names other levers for that stage; session 15 ran it at dt = 4 ms).
#   latency:  what bounds the soft step's latency (session 15): the step at 256 beside itself
#             under XLA's command buffers for while loops, Newton 2 / line search 3, and the device
#             traces of the soft and hard steps (bench.py --trace), gated side by side.
#   loops:    the solver's loops traced as straight-line code (session 16, SimConfig.solver_loop):
#             the soft step at 256 with MJX's loops, with each line search unrolled, with the
#             Newton iterations unrolled too, and the unrolled step's device trace, gated.
#   open:     goal (since session 23; target on an H100 and now elsewhere before it), so that
#             one call asked for without a kind answers what that card can answer.
#   exact:    the exact line search (session 20) on any card: the step at 256 under MJX's zoom
#             and under it, its device trace, and 256 soft rollouts of T = 30 s with it at dt 2
#             and 8 ms beside the zoom's at dt 2 ms, gated (session 22 ran four of its rows).
#   now:      the package's defaults on any card (session 22): the step at 256, its trace with
#             each stage's costliest operations, 256 soft rollouts of T = 30 s at dt 8 and 2 ms.
#   goal:     issue 3's two targets with the package's defaults on any card, one host (session
#             23): the 16-core C pools alone first (bench --no-mjx: seconds, before the compiles
#             take the cores), then gated: 256 soft rollouts of T = 30 s at dt 8 and 2 ms, the
#             step at 256 and 1024, the step's device trace
#             with its costliest operations, and the step and the dt 8 ms rollouts with the
#             Schur complement's fused Cholesky kernel (schur_solve "fused").
#   ab:       the package's defaults beside baseline/'s, an earlier commit's package (session
#             42: the servo references moved to the arrow split's diagonal): the soft step at 256
#             and 1024, its trace, 256 soft rollouts of T = 30 s at dt 8 and 2 ms (at 8 ms also
#             with jax.scipy's Cholesky, and under XLA's command buffers for while loops), and
#             1024 hard rollouts of 5 s with and without those command buffers and beside
#             baseline's (MJX's own step there before session 42), gated.
# Since session 10 the package's default soft step is the arrow solve, so every row and stage
# that means MJX's own dense Newton says --newton-hessian dense (the stages above ran so).
# steps and rollouts ran in session 7 (docs/benchmarks.md; rollouts as the same commands inline).
# The C pools run first in each stage (seconds); bench.py keeps every row it has measured. Stage
# ends are absolute times (s since the call started).
# Since session 22 sim.solver_loop and sim.line_search default to "auto" (on the GPU: the
# unrolled Newton loop and the exact line search, config.AUTO_SOLVE), so the rows written before
# then that meant MJX's own loops name them ($mjx); `target` runs the defaults.
mjx="--solver-loop while --line-search zoom"
# shared by the stages that measure the package's soft step and its generation: the cap-256 arrow
# step, 256 rollouts of T = 30 s, and XLA's command buffers for while loops and conditionals
# (CUDA graphs with conditional nodes: a while loop's or scan's iterations stay on the device)
a="--max-contact-points 256 --newton-hessian arrow"
r="--rollouts 256 --duration 30 --batches ''"
cb="XLA_FLAGS=--xla_gpu_enable_command_buffer=+WHILE,+CONDITIONAL"
source experiments/device/setup.sh
bench() { local until=$1; shift
  timeout $(( until - SECONDS )) python3 -m snake_mjx.bench "$@" 2>&1 | q
  echo "== bench $* done at $SECONDS s"; }
# gated ROW...: one bench process per row ("name|bench arguments|environment"), side by side on
# the card under bench.py's --gate (they compile at once on the 16 cores, then time one at a time),
# each on the soft floor at batch 64 unless its arguments say otherwise; ROWS (a grep -E pattern
# of row names) runs a subset, e.g. ROWS='^cap160$|newton2_ls3$'
gated() {
  local keep=() row name args env
  for row in "$@"; do grep -qE "${ROWS:-.}" <<< "${row%%|*}" && keep+=("$row"); done
  mkdir -p $OUT/levers
  local gate="$(mktemp -d /tmp/bench_gate.XXXX):${#keep[@]}:$(( $(date +%s) + ${GATE_S:-360} ))"
  for row in "${keep[@]}"; do
    IFS='|' read -r name args env <<< "$row"
    eval "XLA_PYTHON_CLIENT_PREALLOCATE=false $env timeout $(( ${LIMIT:-560} - SECONDS )) \
      python3 -m snake_mjx.bench --floors soft --solvers Newton --batches 64 --steps 20 --no-c \
      $args --gate $gate --out $OUT/levers/$name.json" > $OUT/levers/$name.log 2>&1 &
  done
  wait
  echo "== gated rows done at $SECONDS s"
  for row in "${keep[@]}"; do name=${row%%|*}; echo "-- $name"; grep -v "^#\|warp" $OUT/levers/$name.log | tail -12; done
  # the tool returns at most eight files a call (session 15 lost four of twelve): one archive
  tar czf $OUT/levers.tgz -C $OUT levers && rm -rf $OUT/levers
}
# open: issue 3's open questions, one call: the goal stage, on whatever card came (the target
# names an H100; until session 23 open ran target there and now elsewhere)
stage=${1:-steps}
if [ "$stage" = open ]; then stage=goal; echo "== open: the goal stage"; fi
case "$stage" in
  steps)
    bench ${SOFT_UNTIL:-330} --floors soft --solvers Newton --newton-hessian dense --max-contact-points 160 \
      --batches 1024,8192 --steps 5 --c-steps 300 --out $OUT/bench_soft_steps.json
    bench ${LIMIT:-585} --floors hard --solvers Newton --rollouts 1024,4096 --duration 30 \
      --c-duration 2 --batches '' --out $OUT/bench_hard_rollouts30.json ;;
  rollouts)
    bench ${SOFT_UNTIL:-205} --floors soft --solvers Newton --newton-hessian dense --max-contact-points 160 \
      --rollouts 256 --duration 1 --c-duration 1 --batches '' --out $OUT/bench_soft_rollouts256.json
    bench ${LIMIT:-395} --floors hard --solvers Newton --rollouts 4096 --duration 30 --no-c \
      --batches '' --out $OUT/bench_hard_rollouts30_4096.json ;;
  profile)
    bench ${HARD_UNTIL:-200} --floors hard --solvers Newton --profile 64 --steps 200 --batches '' \
      --no-c --out $OUT/bench_hard_profile64.json
    bench ${LIMIT:-585} --floors soft --solvers Newton --newton-hessian dense --max-contact-points 160 --profile 64 \
      --steps 20 --batches '' --no-c --out $OUT/bench_soft_profile64.json ;;
  caps)
    until=0
    for cap in 160 256 384; do
      until=$(( until + ${CAP_S:-190} ))
      bench $until --floors soft --solvers Newton --newton-hessian dense --max-contact-points $cap --batches 64 --steps 10 \
        --no-c --out $OUT/bench_soft_cap${cap}_step64.json
    done ;;
  levers)
    rows=(
      "cap160|--max-contact-points 160 --newton-hessian dense"
      "cap256|--max-contact-points 256 --newton-hessian dense"
      "cap160_newton2|--max-contact-points 160 --newton-hessian dense --iterations 2"
      "cap160_ls3|--max-contact-points 160 --newton-hessian dense --ls-iterations 3"
      "cap160_cg8|--max-contact-points 160 --solvers CG --iterations 8"
      "cap160_dt4ms|--max-contact-points 160 --newton-hessian dense --timestep 0.004"
      "cap160_b256|--max-contact-points 160 --newton-hessian dense --batches 256"
      "cap160_arrow|$mjx --max-contact-points 160 --newton-hessian arrow"
      "cap256_arrow|$mjx --max-contact-points 256 --newton-hessian arrow"
      "nocap_arrow|$mjx --max-contact-points 0 --newton-hessian arrow"
      "cap256_arrow_b256|$mjx --max-contact-points 256 --newton-hessian arrow --batches 256"
      "nocap_arrow_b256|$mjx --max-contact-points 0 --newton-hessian arrow --batches 256"
      "cap256_arrow_newton2_ls3_b256|$mjx --max-contact-points 256 --newton-hessian arrow --iterations 2 --ls-iterations 3 --batches 256"
      "cap256_cg8_b256|--max-contact-points 256 --solvers CG --iterations 8 --batches 256"
      "cap256_arrow_rollouts256|$mjx --max-contact-points 256 --newton-hessian arrow --rollouts 256 --duration 5 --batches ''"
      "soft_profile_arrow|$mjx --max-contact-points 256 --newton-hessian arrow --profile 64 --batches ''"
    )
    gated "${rows[@]}" ;;
  latency)
    # what bounds the soft step's latency at batch 256 (cap 256, arrow): the step alone, under
    # XLA's command buffers for while loops and conditionals (CUDA graphs with conditional nodes:
    # no host round trip per solver / line-search iteration), with Newton 2 / line search 3, the
    # device trace of its stages (bench --trace: kernels, busy and idle time) on both floors; and
    # (ROWS=rollouts) 256 soft rollouts of T = 30 s with Newton 2 / line search 3, at dt 2 and 4 ms
    rows=(
      "soft_b256|$mjx --max-contact-points 256 --newton-hessian arrow --batches 256|"
      "soft_b256_cmdbuf|$mjx --max-contact-points 256 --newton-hessian arrow --batches 256|$cb"
      "soft_b64|$mjx --max-contact-points 256 --newton-hessian arrow --batches 64|"
      "soft_b64_cmdbuf|$mjx --max-contact-points 256 --newton-hessian arrow --batches 64|$cb"
      "soft_b256_newton2_ls3|$mjx --max-contact-points 256 --newton-hessian arrow --iterations 2 --ls-iterations 3 --batches 256|"
      "soft_trace_b256|$mjx --max-contact-points 256 --newton-hessian arrow --trace 256 --trace-dir $OUT/trace --batches ''|"
      "hard_trace_b64|--floors hard --trace 64 --trace-dir $OUT/trace --batches ''|"
      "soft_rollouts256_newton2_ls3|$mjx --max-contact-points 256 --newton-hessian arrow --iterations 2 --ls-iterations 3 --rollouts 256 --duration 30 --batches ''|"
      "soft_rollouts256_dt4ms_newton2_ls3|$mjx --max-contact-points 256 --newton-hessian arrow --timestep 0.004 --iterations 2 --ls-iterations 3 --rollouts 256 --duration 30 --batches ''|"
    )
    gated "${rows[@]}"
    rm -rf $OUT/trace ;;  # the raw traces are large; their tables are in the JSON
  loops)
    a="--max-contact-points 256 --newton-hessian arrow --line-search zoom"
    rows=(
      "soft_b256|$a --solver-loop while --batches 256|"
      "soft_b256_unrolled_ls|$a --solver-loop unrolled_linesearch --batches 256|"
      "soft_b256_unrolled|$a --solver-loop unrolled --batches 256|"
      "soft_trace_b256_unrolled|$a --solver-loop unrolled --trace 256 --trace-dir $OUT/trace --batches ''|"
    )
    gated "${rows[@]}"
    rm -rf $OUT/trace ;;
  exact)
    # the exact line search (session 20, snake_mjx/linesearch.py: one sort in place of MJX's zoom
    # loop; 891 -> 218 of the soft step's 2,802 thunks on the CPU) on any card: the step at 256
    # under each line search, the exact step's device trace (its kernel count against session
    # 15's 1,110), and the 256 soft rollouts of T = 30 s with it at dt 2 and 8 ms beside MJX's
    # zoom at dt 2 ms (session 15 on an H200: 64.5 s) and 8 ms, gated. Since session 21 every row
    # also has the tree passes of snake_mjx/treepass.py and M^-1 in the arrow split (2,019 ->
    # 1,300 CPU thunks with the exact search). Session 22 adds the exact search under
    # solver_loop "unrolled": with the line search loop-free, the Newton loop is the step's last
    # while loop (a host round trip per iteration on the GPU), and its 4-iteration cap binds in
    # every batch step on the CPU, so the masked copies cost no extra iterations.
    rows=(
      "soft_b256|$a $mjx --batches 256|"
      "soft_b256_exact|$a --line-search exact --solver-loop while --batches 256|"
      "soft_trace_b256_exact|$a --line-search exact --solver-loop while --trace 256 --trace-dir $OUT/trace --batches ''|"
      "soft_rollouts256_exact|$a --line-search exact --solver-loop while $r|"
      "soft_rollouts256_exact_dt8ms|$a --line-search exact --solver-loop while --timestep 0.008 $r|"
      "soft_rollouts256|$a $mjx $r|"
      "soft_rollouts256_dt8ms|$a $mjx --timestep 0.008 $r|"
      "soft_b256_exact_unrolled|$a --line-search exact --solver-loop unrolled --batches 256|"
      "soft_rollouts256_exact_unrolled_dt8ms|$a --line-search exact --solver-loop unrolled --timestep 0.008 $r|"
    )
    gated "${rows[@]}"
    rm -rf $OUT/trace ;;
  now)
    # the package's defaults as they stand (session 22: on the GPU the exact line search and the
    # unrolled Newton loop, "auto") on any card, gated: the step at 256, its device trace with
    # each stage's costliest operations (devicetrace's "ops": what the 0.79 ms of the direction
    # and the 0.89 ms of no stage were on session 22's H200), and 256 soft rollouts of T = 30 s
    # at dt 8 and 2 ms (session 22's H200: 13.1 s at dt 8 ms)
    rows=(
      "soft_b256_defaults|$a --batches 256|"
      "soft_trace_b256_defaults|$a --trace 256 --trace-dir $OUT/trace --batches ''|"
      "soft_rollouts256_defaults_dt8ms|$a --timestep 0.008 $r|"
      "soft_rollouts256_defaults|$a $r|"
    )
    gated "${rows[@]}"
    rm -rf $OUT/trace ;;
  goal)
    bench ${C_UNTIL:-90} --floors soft --solvers Newton $a --no-mjx --rollouts 256 --c-duration 1 \
      --batches 256 --c-steps 300 --out $OUT/bench_soft_c_pool.json
    rows=(
      "soft_rollouts256_defaults_dt8ms|$a --timestep 0.008 $r|"
      "soft_rollouts256_defaults|$a $r|"
      "soft_b256_defaults|$a --batches 256|"
      "soft_b1024_defaults|$a --batches 1024|"
      "soft_trace_b256_defaults|$a --trace 256 --trace-dir $OUT/trace --batches ''|"
      "soft_b256_fused|$a --schur-solve fused --batches 256|"
      "soft_rollouts256_fused_dt8ms|$a --schur-solve fused --timestep 0.008 $r|"
    )
    gated "${rows[@]}"
    rm -rf $OUT/trace ;;
  ab)
    # baseline/ is a copy of an earlier commit's package, e.g. session 42's
    #   mkdir baseline && git archive 81f3128 snake_mjx experiments/params | tar -x -C baseline
    # (the servo references still in the dense part); PYTHONSAFEPATH keeps `python -m` from
    # putting the working tree's package before it
    base="PYTHONSAFEPATH=1 PYTHONPATH=/tmp/site:$PWD/baseline"
    [ -d baseline/snake_mjx ] || { echo "ab: no baseline/snake_mjx" >&2; exit 2; }
    rows=(
      "base_b256|$a --batches 256|$base"
      "new_b256|$a --batches 256|"
      "base_rollouts256_dt8ms|$a --timestep 0.008 $r|$base"
      "new_rollouts256_dt8ms|$a --timestep 0.008 $r|"
      "new_rollouts256|$a $r|"
      "new_trace_b256|$a --trace 256 --trace-dir $OUT/trace --batches ''|"
      "new_b1024|$a --batches 1024|"
      "new_rollouts256_cholesky_dt8ms|$a --schur-solve cholesky --timestep 0.008 $r|"
      "new_rollouts256_dt8ms_cb|$a --timestep 0.008 $r|$cb"
      "new_rollouts256_cholesky_dt8ms_cb|$a --schur-solve cholesky --timestep 0.008 $r|$cb"
      "base_hard_rollouts1024_5s|--floors hard --rollouts 1024 --duration 5 --batches ''|$base"
      "hard_rollouts1024_5s|--floors hard --rollouts 1024 --duration 5 --batches ''|"
      "hard_rollouts1024_5s_cb|--floors hard --rollouts 1024 --duration 5 --batches ''|$cb"
    )
    gated "${rows[@]}"
    rm -rf $OUT/trace ;;
  target)
    bench ${SOFT_UNTIL:-420} --floors soft --solvers Newton --newton-hessian arrow --max-contact-points 256 \
      --rollouts 256 --duration 30 --c-duration 1 --batches 256,1024 --steps 20 --c-steps 300 \
      --out $OUT/bench_soft_arrow_target.json
    # LEVERS: the second stage's levers and the name of its JSON. Session 15 ran dt 4 ms (and
    # Newton 2 / line search 3 with it: "--timestep 0.004 --iterations 2 --ls-iterations 3|
    # dt4ms_newton2_ls3"); since session 19 the default is dt 8 ms, the largest step that passes
    # the fidelity check and keeps a found gait's power (docs/benchmarks.md), never run on a GPU
    IFS='|' read -r lever_args lever_name <<< "${LEVERS:---timestep 0.008|dt8ms}"
    bench ${LIMIT:-585} --floors soft --solvers Newton --newton-hessian arrow --max-contact-points 256 \
      $lever_args --rollouts 256 --duration 30 --no-c --batches '' --out $OUT/bench_soft_arrow_${lever_name}_rollouts256.json ;;
  *) echo "usage: call_bench.sh steps|rollouts|profile|caps|levers|latency|loops|exact|now|goal|target|open|ab" >&2; exit 2 ;;
esac
