# A device call of one floor's GA search, then optionally the Figure 14 validation matrix:
#   bash experiments/device/call_search.sh FLOOR [UNTIL_S [VALIDATE_UNTIL_S VALIDATE_S]]
# Runs experiments/search_floor.sh FLOOR (3 seeds, one batch) until UNTIL_S s after the call
# started, then SIGTERM checkpoints it (carry experiments/runs/FLOOR to continue a previous
# call's); with VALIDATE_UNTIL_S, validate.py on both floors at VALIDATE_S s until then.
# Give the device call a timeout_s of UNTIL_S + 50 or more: session 14's calls of 540 s under
# 590 returned at 544 and 568 s (imports, the checkpoint, the tar), one of 285 s under 315 was
# killed with nothing back (why is not known: its output was lost, see setup.sh).
source experiments/device/setup.sh
search "$1" "${2:-570}"
[ -n "${3:-}" ] && validation "$3" "${4:-5}"
true
