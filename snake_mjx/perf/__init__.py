"""Measuring speed: the batched MJX step and rollout against the plain-MuJoCo CPU pool, a
per-stage profile, and device traces (`devicetrace`). `python -m snake_mjx.bench` is their
command line."""
