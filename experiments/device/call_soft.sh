# Device call 1 of session 3 (about 10 minutes): the soft-floor benchmark rows still missing
# (issue 2: batches 64 and 1024 with the contact cap; issue 3: 2 s rollouts of the search's batch,
# with the 16-core C pool beside them), then the soft-floor GA search (3 seeds, one batch), which
# SIGTERM stops and checkpoints at the time limit; a re-run continues it.
source experiments/device/setup.sh
soft_rows 210 2 50 500
search soft ${LIMIT:-575}
