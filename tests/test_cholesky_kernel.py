"""cholesky_kernel.spd_solve (the Schur complement's fused Cholesky solve, SimConfig.schur_solve
"fused") against float64 numpy, on the CPU through Pallas's interpreter; and its GPU lowering
(Triton), which is traced on the CPU too: an operation Triton cannot take fails there."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.solver.cholesky_kernel import spd_solve


def _spd(n: int, batch: int, condition: float, seed: int = 0):
    """Random SPD matrices with eigenvalues log-spaced over `condition`, and right-hand sides."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((batch, n, n)))
    eig = np.logspace(0, np.log10(condition), n)
    s = (q * eig[None, None, :]) @ q.transpose(0, 2, 1)
    s = 0.5 * (s + s.transpose(0, 2, 1))
    return s.astype(np.float32), rng.standard_normal((batch, n)).astype(np.float32)


@pytest.mark.parametrize("n", [5, 34])
def test_fused_solve_is_as_exact_as_cho_solve(n):
    """Under vmap (the kernel's grid), a batch of float32 systems of condition 1e4: the fused
    solve's error against float64 is within the float32 bound (a few eps x condition) and of
    cho_solve's size (the same factorisation, another summation order: measured 0.9-2.3x)."""
    s, y = _spd(n, 6, 1e4)
    fused = jax.jit(jax.vmap(spd_solve))(s, y)
    lax = jax.vmap(lambda s, y: jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(s), y))(s, y)
    exact = np.linalg.solve(s.astype(np.float64), y.astype(np.float64)[..., None])[..., 0]
    err_fused, err_lax = (np.linalg.norm(np.asarray(x, np.float64) - exact, axis=1) for x in (fused, lax))
    scale = np.linalg.norm(exact, axis=1)
    bound = 10 * np.finfo(np.float32).eps * 1e4 * scale
    assert np.all(err_fused <= bound) and np.all(err_lax <= bound), (err_fused / scale, err_lax / scale)
    assert np.median(err_fused / err_lax) <= 3.0, (err_fused, err_lax)


def test_not_positive_definite_gives_nan_and_bad_shapes_raise():
    s, y = _spd(8, 1, 10.0)
    s[0, 3, 3] = -50.0  # a negative pivot
    assert np.all(np.isnan(np.asarray(spd_solve(jnp.asarray(s[0]), jnp.asarray(y[0])))))
    with pytest.raises(ValueError, match="one"):
        spd_solve(jnp.zeros((2, 8, 8)), jnp.zeros((2, 8)))


def test_gpu_lowering_is_one_triton_kernel():
    """The batched solve lowered for CUDA (no GPU needed to lower): one Triton custom call, no
    library solver calls."""
    shapes = (jax.ShapeDtypeStruct((256, 34, 34), jnp.float32), jax.ShapeDtypeStruct((256, 34), jnp.float32))
    fn = jax.jit(jax.vmap(lambda s, y: spd_solve(s, y, interpret=False)))
    text = fn.trace(*shapes).lower(lowering_platforms=("cuda",)).as_text()
    calls = re.findall(r"custom_call @([\w$.]+)", text)
    assert calls == ["__gpu$xla.gpu.triton"], calls
