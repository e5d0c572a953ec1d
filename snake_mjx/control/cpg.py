"""The Matsuoka CPG network of Sec. 3 (Figure 6) and Appendix A (Eq. 9).

CPG 0 is CPG_top; CPG k+1 drives joint k (even joints pitch, odd joints yaw). Each CPG is a
flexor/extensor pair with membrane states u, adaptation states v and outputs y = max(0, u); its
output y^e - y^f is the joint target (Sec. 3: theta_i = y_i). Excitatory connections go up to two
CPGs ahead, flexor to flexor and extensor to extensor:

    top -> joint 0 (pitch): W_t-p        top -> joint 1 (yaw): W_t-y
    pitch k -> yaw k+1: W_p-y            pitch k -> pitch k+2: W_p-p
    yaw k -> pitch k+1: W_y-p            yaw k -> yaw k+2: W_y-y

Tactile feedback (Eq. 2) enters both neurons of joint k's CPG equally:
Feed_k = F_front * s_k + F_back * s_(k+1), with (F_p-f, F_p-b) for pitch and (F_y-f, F_y-b) for yaw.

The internal parameters of Eq. 9 (beta, w_fe, tau, tau', u0) come from `CPGConfig`, or, when the
GA searches them too (`GAConfig.internal_genes`, the paper's future work), from five more entries
of the parameter vector (`INTERNAL_NAMES`); either way they travel inside the `Network`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from snake_mjx.config import CPGConfig

# Eq. 3: the searched parameter vector a, in this order.
PARAM_NAMES = ("W_t-p", "W_t-y", "W_p-y", "W_p-p", "W_y-p", "W_y-y", "F_p-f", "F_p-b", "F_y-f", "F_y-b")
N_PARAMS = len(PARAM_NAMES)
# Optional genes after them: the oscillator's internal parameters (CPGConfig's names).
INTERNAL_NAMES = ("beta", "w_fe", "tau", "tau_prime", "u0")


class CPGState(NamedTuple):
    u: jax.Array  # (n_cpg, 2) membrane potential, [:, 0] flexor, [:, 1] extensor
    v: jax.Array  # (n_cpg, 2) adaptation


class Internal(NamedTuple):
    """Eq. 9's internal parameters, shared by every oscillator of one individual."""

    beta: jax.Array  # adaptation gain
    w_fe: jax.Array  # flexor/extensor mutual inhibition
    tau: jax.Array  # s, membrane time constant
    tau_prime: jax.Array  # s, adaptation time constant
    u0: jax.Array  # tonic drive


class Network(NamedTuple):
    """One individual's CPG network (pure data, vmappable)."""

    w: jax.Array  # (n_cpg, n_cpg): w[j, i] is the weight from CPG j to CPG i
    feedback: jax.Array  # (n_cpg, n_links): Feed_i = feedback[i] @ s
    internal: Internal


def _xp(x):
    """numpy for numpy inputs, jax.numpy otherwise: the same equations serve the float64 host
    reference (plain-MuJoCo baseline) and the device rollout."""
    return np if isinstance(x, (np.ndarray, np.generic, float, int)) else jnp


def wiring(n_joints: int = 14) -> tuple[np.ndarray, np.ndarray]:
    """0/1 selection tensors (10, n_cpg, n_cpg) and (10, n_cpg, n_links) of Figure 6 and Eq. 2:
    parameter p goes wherever its tensor slice is 1."""
    n_cpg = n_links = n_joints + 1
    conn = np.zeros((N_PARAMS, n_cpg, n_cpg))
    conn[0, 0, 1] = conn[1, 0, 2] = 1  # top -> pitch 0 (W_t-p), top -> yaw 1 (W_t-y)
    for k in range(n_joints):
        pitch = k % 2 == 0
        if k + 1 < n_joints:
            conn[2 if pitch else 4, k + 1, k + 2] = 1  # p-y | y-p
        if k + 2 < n_joints:
            conn[3 if pitch else 5, k + 1, k + 3] = 1  # p-p | y-y
    fb = np.zeros((N_PARAMS, n_cpg, n_links))
    for k in range(n_joints):
        front, back = (6, 7) if k % 2 == 0 else (8, 9)
        fb[front, k + 1, k] = 1  # Eq. 2: F_front * s_k
        fb[back, k + 1, k + 1] = 1  # F_back * s_(k+1)
    return conn, fb


def has_internal(n_entries: int) -> bool:
    """Whether a parameter vector of `n_entries` carries the 5 internal parameters (15) or not
    (10, Eq. 3 alone); any other length is an error. The one place that knows the layout."""
    if n_entries not in (N_PARAMS, N_PARAMS + len(INTERNAL_NAMES)):
        raise ValueError(f"a parameter vector has {N_PARAMS} or {N_PARAMS + len(INTERNAL_NAMES)} "
                         f"entries, got {n_entries}")
    return n_entries > N_PARAMS


def network(params, n_joints: int = 14, cfg: CPGConfig = CPGConfig()) -> Network:
    """The connection and feedback matrices of Figure 6 from the 10 parameters of Eq. 3, and the
    internal parameters: from `cfg`, or from 5 more entries (INTERNAL_NAMES order) if given."""
    xp = _xp(params)
    params = xp.asarray(params)
    if has_internal(params.shape[-1]):
        internal = Internal(*(params[N_PARAMS + i] for i in range(len(INTERNAL_NAMES))))
        params = params[:N_PARAMS]
    else:
        internal = Internal(*(xp.asarray(getattr(cfg, k), params.dtype) for k in INTERNAL_NAMES))
    conn, fb = wiring(n_joints)
    return Network(xp.tensordot(params, conn.astype(params.dtype), 1),
                   xp.tensordot(params, fb.astype(params.dtype), 1), internal)


def init_state(key: jax.Array, n_cpg: int, cfg: CPGConfig) -> CPGState:
    """All states at zero except a kick on CPG_top's extensor, plus a seeded perturbation."""
    u = jnp.zeros((n_cpg, 2)).at[0, 1].set(0.1)
    u = u + cfg.init_noise * jax.random.normal(key, u.shape)
    return CPGState(u=u, v=jnp.zeros((n_cpg, 2)))


def derivative(state: CPGState, net: Network, feed) -> CPGState:
    """Right-hand side of Eq. 9 for all CPGs at once; `feed` is (n_cpg,)."""
    xp, c = _xp(state.u), net.internal
    y = xp.maximum(state.u, 0.0)
    coupling = net.w.T @ y  # (n_cpg, 2): sum_j w_ji y_j, flexor to flexor, extensor to extensor
    du = (-state.u + coupling - c.w_fe * y[:, ::-1] - c.beta * state.v + c.u0 + feed[:, None]) / c.tau
    dv = (-state.v + y) / c.tau_prime
    return CPGState(du, dv)


def rk4_step(state: CPGState, net: Network, feed, dt: float) -> CPGState:
    """One classical Runge-Kutta step of Eq. 9 with the feedback held over the step."""
    f = lambda s: derivative(s, net, feed)  # noqa: E731
    add = lambda s, k, h: CPGState(s.u + h * k.u, s.v + h * k.v)  # noqa: E731
    k1 = f(state)
    k2 = f(add(state, k1, dt / 2))
    k3 = f(add(state, k2, dt / 2))
    k4 = f(add(state, k3, dt))
    return CPGState(*(s + dt / 6 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4)))


def output(state: CPGState):
    """(n_cpg,) CPG outputs y_i = y_i^e - y_i^f."""
    y = _xp(state.u).maximum(state.u, 0.0)
    return y[:, 1] - y[:, 0]


def joint_targets(state: CPGState):
    """(n_joints,) joint target angles theta_i = y_i of the joint CPGs (Sec. 3), radians."""
    return output(state)[1:]


def feedback_input(net: Network, tactile, enabled=True):
    """(n_cpg,) Feed_i of Eq. 2 from the link sensor outputs; zero when feedback is cut."""
    xp = _xp(net.feedback)
    return xp.where(enabled, net.feedback @ tactile, 0.0)
