# Session 4's second call, after the first H100 run found the hard-floor search diverging under
# TensorFloat-32 products (63-64 of 64 per seed): the first generation under both precisions,
# the hard search again under "highest" (the package default now), then the Figure 14 matrix
# (hard floor first) with the soft search of the first call (experiments/results/search_soft).
source experiments/device/setup.sh
precision default highest
search hard ${HARD_UNTIL:-280}
validation ${LIMIT:-530} ${VALIDATE_S:-5}
