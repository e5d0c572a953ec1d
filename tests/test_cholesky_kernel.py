"""cholesky_kernel.spd_solve (the Schur complement's fused Cholesky solve, SimConfig.schur_solve
"fused") and complement_solve (the complement formed in that kernel too, "fused_complement")
against float64 numpy, on the CPU through Pallas's interpreter; and their GPU lowering (Triton),
which is traced on the CPU too: an operation Triton cannot take fails there."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.solver.cholesky_kernel import CHUNK, complement_solve, spd_solve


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


def _complement_parts(n: int, k: int, g: int, batch: int, seed: int = 1):
    """The complement's parts as the arrow solve has them: a0 SPD (M's robot part, condition
    1e3), jac_t (n, k) with weights D * active (a third inactive), coupling (n, g) with 1 / c
    small enough that S = a0 + J^T W J - U diag(1/c) U^T stays SPD (a Schur complement); and S
    itself in float64."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((batch, n, n)))
    a0 = (q * np.logspace(0, 3, n)[None, None, :]) @ q.transpose(0, 2, 1)
    a0 = 0.5 * (a0 + a0.transpose(0, 2, 1))
    jac = rng.standard_normal((batch, n, k))
    weight = rng.random((batch, k)) * (rng.random((batch, k)) > 0.3)
    coupling = rng.standard_normal((batch, n, g))
    a = a0 + np.einsum("bik,bk,bjk->bij", jac, weight, jac)
    c = 2 * max(g, 1) * (coupling**2).sum(1) / np.linalg.eigvalsh(a)[:, :1]
    s = a - np.einsum("bik,bk,bjk->bij", coupling, 1 / c, coupling)
    parts = (a0, jac, weight, coupling, 1 / c, rng.standard_normal((batch, n)))
    return tuple(x.astype(np.float32) for x in parts), s


@pytest.mark.parametrize("n, k, g", [(20, 3 * CHUNK + 7, CHUNK + 12), (5, 9, 0)])
def test_complement_solve_is_as_exact_as_forming_it(n, k, g):
    """Under vmap, the complement formed in the kernel (several chunks of J's columns and of the
    groups', the last one partial; or no groups at all) solves the system as exactly as forming S
    in XLA and solving it with spd_solve: within the float32 bound against float64, and of the
    same size (another summation order)."""
    parts, s = _complement_parts(n, k, g, 4)
    y = parts[-1]
    ours = np.asarray(jax.jit(jax.vmap(complement_solve))(*parts), np.float64)
    a0, jac, weight, coupling, inv_c, _ = (jnp.asarray(x) for x in parts)
    formed = (a0 + jnp.einsum("bik,bk,bjk->bij", jac, weight, jac)
              - jnp.einsum("bik,bk,bjk->bij", coupling, inv_c, coupling))
    formed = 0.5 * (formed + formed.transpose(0, 2, 1))
    theirs = np.asarray(jax.vmap(spd_solve)(formed, jnp.asarray(y)), np.float64)
    exact = np.linalg.solve(s, y.astype(np.float64)[..., None])[..., 0]
    scale = np.linalg.norm(exact, axis=1)
    err_ours, err_theirs = (np.linalg.norm(x - exact, axis=1) for x in (ours, theirs))
    bound = 10 * np.finfo(np.float32).eps * np.linalg.cond(s) * scale
    assert np.all(err_ours <= bound) and np.all(err_theirs <= bound), (err_ours / scale, err_theirs / scale)
    assert np.median(err_ours / err_theirs) <= 3.0, (err_ours, err_theirs)


def test_complement_solve_refuses_mismatched_parts():
    parts, _ = _complement_parts(6, 10, 4, 1)
    one = [jnp.asarray(x[0]) for x in parts]
    with pytest.raises(ValueError, match="complement_solve takes"):
        complement_solve(one[0], one[1][:, :9], *one[2:])  # 9 columns of J, 10 weights


def test_complement_gpu_lowering_is_one_triton_kernel():
    """The batched complement solve at the soft floor's sizes (20 robot dofs, 1,564 rows, 412
    groups) lowered for CUDA: one Triton custom call, no cuBLAS GEMM and no library solver."""
    sizes = [(20, 20), (20, 1564), (1564,), (20, 412), (412,), (20,)]
    shapes = [jax.ShapeDtypeStruct((256,) + size, jnp.float32) for size in sizes]
    fn = jax.jit(jax.vmap(lambda *parts: complement_solve(*parts, interpret=False)))
    text = fn.trace(*shapes).lower(lowering_platforms=("cuda",)).as_text()
    calls = re.findall(r"custom_call @([\w$.]+)", text)
    assert calls == ["__gpu$xla.gpu.triton"], calls
    assert "stablehlo.dot_general" not in text  # no product formed outside the kernel
