"""The Matsuoka oscillator and network (Eq. 9) behave as the theory says."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from snake_mjx.control import cpg, params
from snake_mjx.config import CPGConfig, RobotConfig

CFG = CPGConfig()
DT = 0.002


def load_params(name):
    """The paper's Table 1 parameter set for `name` ("soft" or "hard"), Eq. 3 order."""
    return params.load_params(f"table1_{name}")


def period_and_amplitude(t, y):
    """Mean period from upward zero crossings (interpolated) and the half peak-to-peak."""
    i = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return np.diff(tc).mean(), 0.5 * (y.max() - y.min())


def numpy_single_oscillator(T, c=CFG):
    """float64 reference: one flexor/extensor pair of Eq. 9, no inputs, tight tolerances."""

    def rhs(_, x):
        u, v = x[:2], x[2:]
        y = np.maximum(u, 0)
        du = (-u - c.w_fe * y[::-1] - c.beta * v + c.u0) / c.tau
        dv = (-v + y) / c.tau_prime
        return np.concatenate([du, dv])

    t = np.arange(0, T, DT)
    sol = solve_ivp(rhs, (0, T), [0.0, 0.1, 0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12, method="LSODA")
    y = np.maximum(sol.y[:2], 0)
    return t, y[1] - y[0]


def jax_network_outputs(params, T, key=jax.random.PRNGKey(0), cfg=CFG):
    net = cpg.network(jnp.asarray(params), cfg=cfg)
    state = cpg.init_state(key, 15, cfg)

    def body(s, _):
        s = cpg.rk4_step(s, net, jnp.zeros(15), DT)
        return s, cpg.output(s)

    _, ys = jax.jit(lambda s: jax.lax.scan(body, s, None, length=int(round(T / DT))))(state)
    return np.arange(1, ys.shape[0] + 1) * DT, np.asarray(ys)


def test_single_oscillator_matches_float64_integration():
    T = 20.0
    t_ref, y_ref = numpy_single_oscillator(T)
    cfg = CPGConfig(init_noise=0.0)
    t, ys = jax_network_outputs(np.zeros(10, np.float32), T, cfg=cfg)  # no connections: CPG_top alone
    keep, keep_ref = t > 8.0, t_ref > 8.0
    per, amp = period_and_amplitude(t[keep], ys[keep, 0])
    per_ref, amp_ref = period_and_amplitude(t_ref[keep_ref], y_ref[keep_ref])
    assert per == pytest.approx(per_ref, rel=0.01)
    assert amp == pytest.approx(amp_ref, rel=0.01)
    assert 0.8 < per_ref < 1.2  # the chosen internal parameters give about 1 Hz
    # Matsuoka's oscillation condition holds for the defaults
    assert 1 + CFG.tau / CFG.tau_prime < CFG.w_fe < 1 + CFG.beta


def test_internal_genes_set_the_oscillator_like_the_config():
    """Searched internal parameters (5 entries after Eq. 3's 10) act exactly as CPGConfig's: the
    default values give the network of a 10-vector, and other values (a slower, stronger
    oscillator) give the cycle of a float64 integration with those values."""
    base = load_params("soft")
    padded = params.with_internal(base, CFG)  # how a 10-value set joins a batch of 15-value ones
    np.testing.assert_array_equal(padded[10:], np.float32([getattr(CFG, k) for k in cpg.INTERNAL_NAMES]))
    np.testing.assert_array_equal(params.with_internal(padded, CPGConfig(beta=9.0)), padded)
    a, b = cpg.network(jnp.asarray(base)), cpg.network(jnp.asarray(padded))
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-6)
    other = CPGConfig(beta=4.0, w_fe=2.5, tau=0.3, tau_prime=0.5, u0=1.5, init_noise=0.0)
    genes = np.r_[np.zeros(10), [getattr(other, k) for k in cpg.INTERNAL_NAMES]].astype(np.float32)
    T = 25.0
    t, ys = jax_network_outputs(genes, T, cfg=CPGConfig(init_noise=0.0))  # cfg's own values unused
    t_ref, y_ref = numpy_single_oscillator(T, other)
    per, amp = period_and_amplitude(t[t > 10], ys[t > 10, 0])
    per_ref, amp_ref = period_and_amplitude(t_ref[t_ref > 10], y_ref[t_ref > 10])
    assert per == pytest.approx(per_ref, rel=0.01) and amp == pytest.approx(amp_ref, rel=0.01)
    assert per > 1.3 * period_and_amplitude(*numpy_single_oscillator(T))[0]  # not the default cycle
    with pytest.raises(ValueError, match="10 or 15"):
        cpg.network(jnp.zeros(12))


@pytest.mark.parametrize("floor", ["soft", "hard"])
def test_table1_network_settles_periodic_inside_joint_range(floor):
    t, ys = jax_network_outputs(load_params(floor), 30.0)
    joints = ys[:, 1:]
    per, _ = period_and_amplitude(t[t > 10], joints[t > 10, 1])
    lag = int(round(per / DT))
    late = joints[t > 20]
    # periodic: one period later (rounded to whole 2 ms steps) it repeats to 3% of its amplitude
    amp = np.abs(late).max()
    assert np.abs(late[lag:] - late[:-lag]).max() < 0.03 * amp
    assert amp < RobotConfig().joint_range
    assert np.abs(late).max(axis=0).min() > 0.1  # every joint really moves


def test_network_wiring_matches_figure_6():
    params = np.arange(1, 11, dtype=np.float32)  # distinct values to see which goes where
    net = cpg.network(jnp.asarray(params))
    w = np.asarray(net.w)
    assert w[0, 1] == 1 and w[0, 2] == 2  # W_t-p, W_t-y
    for k in range(14):
        src = k + 1
        if k + 1 < 14:
            assert w[src, src + 1] == (3 if k % 2 == 0 else 5)  # p-y | y-p
        if k + 2 < 14:
            assert w[src, src + 2] == (4 if k % 2 == 0 else 6)  # p-p | y-y
    assert (w != 0).sum() == 2 + 13 + 12
    fb = np.asarray(net.feedback)
    for k in range(14):
        front, back = (7, 8) if k % 2 == 0 else (9, 10)
        assert fb[k + 1, k] == front and fb[k + 1, k + 1] == back  # Eq. 2
    assert (fb[0] == 0).all() and (fb != 0).sum() == 28
