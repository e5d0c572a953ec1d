# The one device call when only one may come (session 3): the soft-floor benchmark rows still
# missing, both GA searches (3 seeds each, one batch; SIGTERM checkpoints them at their limits,
# a re-run continues), then the Figure 14 validation matrix at VALIDATE_S s.
source experiments/device/setup.sh
soft_rows ${BENCH_S:-150}
search hard ${HARD_UNTIL:-270}
search soft ${SOFT_UNTIL:-470}
validation ${LIMIT:-575} ${VALIDATE_S:-5}
