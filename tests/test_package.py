"""What importing snake_mjx sets up before jax runs anything (snake_mjx/__init__.py)."""

from __future__ import annotations

import os
import subprocess
import sys

import jax

import snake_mjx  # noqa: F401

PRINT_PRECISION = "import snake_mjx, jax; print(jax.config.jax_default_matmul_precision)"


def precision_in_fresh_process(**env) -> str:
    full = {k: v for k, v in os.environ.items() if k != "JAX_DEFAULT_MATMUL_PRECISION"}
    r = subprocess.run([sys.executable, "-c", PRINT_PRECISION], capture_output=True, text=True,
                       env={**full, **env}, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip()


def test_matmul_precision_is_full_float32_unless_the_user_sets_it():
    """TensorFloat-32 products (JAX's GPU default) made the hard-floor search diverge on an
    H100 (docs/design.md); CPU is float32 anyway, so this checks the setting, not its effect."""
    if "JAX_DEFAULT_MATMUL_PRECISION" not in os.environ:
        assert jax.config.jax_default_matmul_precision == "highest"
    assert precision_in_fresh_process() == "highest"
    assert precision_in_fresh_process(JAX_DEFAULT_MATMUL_PRECISION="default") == "default"
