"""The exact line search's breakpoints and minimiser (snake_mjx/solver/linesearch.py), and the
same search as one kernel (snake_mjx/solver/linesearch_kernel.py, Pallas's interpreter here; its
GPU lowering traced on the CPU too), against a float64 bisection of the same piecewise-linear
derivative, on random rows of every kind the soft floor's solve has: equalities, friction-loss
(Huber) rows, contacts and limits. The search on a real solver state against MJX's zoom is in
tests/test_newton.py."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.solver import linesearch, linesearch_kernel


def _rows(seed: int, ne: int = 3, nf: int = 14, nc: int = 200):
    """Random rows in MJX's order (equalities, friction, contacts): Jaref, J p, D, frictionloss,
    and the Gauss term's (slope, curvature) at a = 0, as float32 (what the solver holds)."""
    rng = np.random.default_rng(seed)
    n = ne + nf + nc
    jaref = rng.normal(0.0, 1.0, n)
    jv = rng.normal(0.0, 1.0, n)
    jv[rng.random(n) < 0.05] = 0.0  # rows the direction does not move
    efc_D = rng.uniform(0.01, 0.1, n)  # the soft floor's range (0.010-0.104 at rest)
    frictionloss = np.zeros(n)
    frictionloss[ne:ne + nf] = rng.uniform(0.0, 0.2, nf)  # |x| < r f on some rows, beyond on others
    frictionloss[ne] = 0.0  # a friction row without loss: always quadratic
    gauss = (-rng.uniform(1.0, 5.0), rng.uniform(0.1, 1.0))
    return [np.float32(a) for a in (jaref, jv, efc_D, frictionloss)], [np.float32(g) for g in gauss]


def _derivative(a, rows, gauss, ne, nf, huber):
    """f'(a) in float64, row by row as MJX's `_LSPoint` defines the cost pieces."""
    jaref, jv, efc_D, f = (np.asarray(r, np.float64) for r in rows)
    x = jaref + a * jv
    row = efc_D * jv * x
    side = np.arange(x.size) >= ne + nf
    row[side & (x >= 0)] = 0.0
    fr = (np.arange(x.size) >= ne) & ~side & (f > 0) & huber
    rf = f / efc_D
    row = np.where(fr & (x <= -rf), -f * jv, np.where(fr & (x >= rf), f * jv, row))
    return float(gauss[0]) + 2.0 * float(gauss[1]) * a + row.sum()  # float64 (float32 gauss: NEP 50)


def _bisect(rows, gauss, ne, nf, huber):
    lo, hi = 0.0, 1.0
    while _derivative(hi, rows, gauss, ne, nf, huber) < 0:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _derivative(mid, rows, gauss, ne, nf, huber) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.fixture(scope="module")
def exact_alpha():
    def fn(jaref, jv, efc_D, frictionloss, gauss, ne, nf, huber):
        slope0, curve0, at, d1, d2 = linesearch.breakpoints(jaref, jv, efc_D, frictionloss, ne, nf, huber)
        return linesearch.minimiser(slope0 + gauss[0], curve0 + gauss[1], at, d1, d2)
    return jax.jit(fn, static_argnums=(5, 6, 7))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("huber", [True, False])
def test_minimiser_is_the_zero_of_the_piecewise_derivative(exact_alpha, seed, huber):
    ne, nf = 3, 14
    rows, gauss = _rows(seed, ne, nf)
    want = _bisect(rows, gauss, ne, nf, huber)
    got = float(exact_alpha(*rows, jnp.array(gauss), ne, nf, huber))
    jaref, jv = rows[0].astype(np.float64), rows[1].astype(np.float64)
    crossings = np.sum((-jaref / np.where(jv == 0, 1, jv) > 0) & (-jaref / np.where(jv == 0, 1, jv) < want))
    assert crossings > 10  # rows change piece before the minimum: the sort and the sums matter
    assert got == pytest.approx(want, rel=1e-4)


def test_minimiser_beyond_every_breakpoint_and_at_zero(exact_alpha):
    ne, nf = 0, 0
    jaref = np.float32([-1.0, -2.0, 0.5])  # two contacts pressing, one apart
    jv = np.float32([1.0, 4.0, 1.0])  # p releases all three
    efc_D = np.float32([1.0, 1.0, 1.0])
    rows = [jaref, jv, efc_D, np.zeros(3, np.float32)]
    # the Gauss term alone pulls far past the rows' breakpoints (1 and 0.5)
    gauss = (np.float32(-10.0), np.float32(1.0))
    want = _bisect(rows, gauss, ne, nf, False)
    assert want > 1.0
    assert float(exact_alpha(*rows, jnp.array(gauss), ne, nf, False)) == pytest.approx(want, rel=1e-5)
    # not a descent direction (f'(0) > 0): no step
    gauss = (np.float32(10.0), np.float32(1.0))
    assert float(exact_alpha(*rows, jnp.array(gauss), ne, nf, False)) == 0.0


def _batched(members):
    """`_rows` of several members as the kernel's grid takes them: each row quantity (batch, nefc)."""
    return [np.stack([rows[i] for rows, _ in members]) for i in range(4)]


@pytest.fixture(scope="module")
def fused_step():
    """linesearch_kernel.exact_step under vmap (the kernel's grid), rows batched, jitted once."""
    def fn(jaref, jv, efc_D, frictionloss, gauss, ne, nf, huber):
        return jax.vmap(lambda *r: linesearch_kernel.exact_step(*r, ne, nf, huber))(jaref, jv, efc_D, frictionloss, gauss)
    return jax.jit(fn, static_argnums=(5, 6, 7))


@pytest.mark.parametrize("huber", [True, False])
def test_fused_step_is_the_zero_of_the_piecewise_derivative(fused_step, huber):
    """A batch of 4 random members in one call (the grid): each member's step is its own line's
    minimum, to float32 round-off (the Newton step after the bisection takes out its last ulp),
    closer than the sorted search's closed form needs to be (rel 1e-4 above)."""
    ne, nf = 3, 14
    members = [_rows(seed, ne, nf) for seed in range(4)]
    rows = _batched(members)
    # the Gauss term as MJX's line search forms it: (constant, linear, quadratic) coefficients in a
    gauss = np.float32([[1.0, g[0], g[1]] for _, g in members])
    got = np.asarray(fused_step(*rows, gauss, ne, nf, huber))
    want = [_bisect(r, g, ne, nf, huber) for r, g in members]
    np.testing.assert_allclose(got, want, rtol=2e-6)


def test_fused_step_past_every_breakpoint_at_zero_and_in_float64(fused_step):
    """The Gauss term alone pulling past every breakpoint; no descent direction (no step, as
    `exact_linesearch` gives); and the kernel in float64 (its 63-halving bisection)."""
    jaref = np.float32([[-1.0, -2.0, 0.5]] * 2)  # two contacts pressing, one apart
    jv = np.float32([[1.0, 4.0, 1.0]] * 2)  # p releases all three
    rows = [jaref, jv, np.ones_like(jaref), np.zeros_like(jaref)]
    gauss = np.float32([[0.0, -10.0, 1.0], [0.0, 10.0, 1.0]])  # f'(0) < 0; f'(0) > 0
    far, none = np.asarray(fused_step(*rows, gauss, 0, 0, False))
    want = _bisect([r[0] for r in rows], (gauss[0, 1], gauss[0, 2]), 0, 0, False)
    assert want > 1.0 and far == pytest.approx(want, rel=1e-6)
    assert none == 0.0
    with jax.enable_x64(True):
        members = [_rows(seed) for seed in range(2)]
        rows64 = [jnp.asarray(r, jnp.float64) for r in _batched(members)]
        gauss64 = jnp.asarray([[0.0, g[0], g[1]] for _, g in members], jnp.float64)
        got = jax.vmap(lambda *r: linesearch_kernel.exact_step(*r, 3, 14, True))(*rows64, gauss64)
        assert got.dtype == jnp.float64
        want = [_bisect(r, g, 3, 14, True) for r, g in members]
        np.testing.assert_allclose(np.asarray(got), want, rtol=1e-12)


def test_fused_step_refuses_bad_rows():
    rows = [jnp.zeros(5)] * 4
    with pytest.raises(ValueError, match="exact_step takes"):
        linesearch_kernel.exact_step(*rows[:3], jnp.zeros(4), jnp.zeros(3), 0, 0, True)
    with pytest.raises(ValueError, match="do not fit"):
        linesearch_kernel.exact_step(*rows, jnp.zeros(3), 2, 4, True)


def test_fused_step_gpu_lowering_is_one_triton_kernel():
    """The batched step at the soft floor's rows (1,564: 14 friction-loss rows, the rest
    contacts) lowered for CUDA: one Triton custom call, no sort."""
    rows = [jax.ShapeDtypeStruct((256, 1564), jnp.float32)] * 4
    gauss = jax.ShapeDtypeStruct((256, 3), jnp.float32)
    fn = jax.jit(jax.vmap(lambda *r: linesearch_kernel.exact_step(*r[:4], r[4], 0, 14, True, interpret=False)))
    text = fn.trace(*rows, gauss).lower(lowering_platforms=("cuda",)).as_text()
    assert re.findall(r"custom_call @([\w$.]+)", text) == ["__gpu$xla.gpu.triton"]
    assert "stablehlo.sort" not in text
