set -u
SEARCH_GENERATIONS=0 timeout -s TERM 535 bash experiments/bench_defaults.sh /tmp/b 170
tar czf $OUT/b.tgz --exclude=checkpoints --exclude=trace -C /tmp b
ls -la $OUT
