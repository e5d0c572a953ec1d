# One device call of GA search only (session 5): `bash experiments/device/call_search.sh FLOOR [UNTIL_S]`.
# Runs experiments/search_floor.sh FLOOR (3 seeds, one batch) until UNTIL_S s after the call
# started, then SIGTERM checkpoints it; carry experiments/runs/FLOOR to continue a previous call's.
source experiments/device/setup.sh
search "$1" "${2:-570}"
