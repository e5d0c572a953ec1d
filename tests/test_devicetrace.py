"""`snake_mjx.perf.devicetrace`: a profiler trace's device time attributed to named stages (what
`bench --trace` reports for the GPU step), checked on the CPU backend with a program whose stages'
costs are known apart."""

import snake_mjx  # noqa: F401  (XLA flags before jax)

import jax
import jax.numpy as jnp
import pytest

from snake_mjx.perf import devicetrace
from snake_mjx.perf.devicetrace import OTHER, DeviceOp


def _op(name, start, duration):
    return DeviceOp(name, "", "line", float(start), float(duration))


def test_leaves_drop_an_event_that_contains_others_and_busy_is_the_union():
    loop, inner1, inner2, after = _op("while.1", 0, 100), _op("f.1", 10, 20), _op("f.2", 40, 30), _op("g", 150, 10)
    leaves = devicetrace._leaves([inner2, loop, after, inner1])
    assert [op.hlo_op for op in leaves] == ["f.1", "f.2", "g"]
    # two overlapping operations (another stream) count once: [0, 50) and [30, 80) are 80, c 10 more
    assert devicetrace.busy_ns([_op("a", 0, 50), _op("b", 30, 50), _op("c", 100, 10)]) == 90.0


def test_hlo_op_names_read_instruction_metadata():
    text = ('  %fusion.3 = f32[4]{0} fusion(f32[4]{0} %p), kind=kLoop, calls=%fused, '
            'metadata={op_name="jit(run)/while/body/snake_stage_1/mul" source_file="x.py"}\n'
            '  ROOT %copy.7 = f32[4]{0} copy(f32[4]{0} %fusion.3)\n'
            '  ROOT %dot.2 = f32[4,4]{1,0} dot(%a, %b), metadata={op_name="jit(run)/snake_stage_0/dot_general"}\n')
    assert devicetrace.hlo_op_names(text) == {"fusion.3": "jit(run)/while/body/snake_stage_1/mul",
                                              "dot.2": "jit(run)/snake_stage_0/dot_general"}


def test_a_kernel_of_nested_scopes_goes_to_the_innermost():
    """The arrow solve's parts (newton.SOLVER_PARTS) sit inside the solver stage's scope: a kernel
    under both counts once, for the part; one under the stage alone, for the stage."""
    names = {"fusion.1": "jit(run)/while/body/snake_stage_5/while/body/newton_line_search/mul",
             "fusion.2": "jit(run)/while/body/snake_stage_5/select_n",
             "copy.3": "jit(run)/while/body/copy"}
    scopes = {"snake_stage_5": "solver", "newton_line_search": "line search"}
    ops = [_op("fusion.1", 0, 10), _op("fusion.2", 10, 20), _op("copy.3", 30, 40)]
    stages = {s["stage"]: s for s in devicetrace.attribute(ops, names, scopes, 1, 1e-6)["stages"]}
    assert [stages[k]["kernels"] for k in ("solver", "line search", OTHER)] == [1, 1, 1]
    assert stages["line search"]["kernel_ms"] == pytest.approx(1e-5)
    assert "ops" not in stages["solver"]  # only asked for


def test_each_stage_names_its_costliest_operations():
    """`top`: a stage's heaviest HLO operations, summed over their events, with what they are
    (`hlo_kinds`, also for an operation without metadata) and their op_name."""
    text = ('  %fusion.1 = f32[256,34]{1,0} fusion(f32[4]{0} %p), kind=kLoop, calls=%f, '
            'metadata={op_name="jit(run)/snake_stage_5/mul"}\n'
            '  %copy.9 = (s32[], f32[256,574]{1,0}) copy(%t)\n'
            '  ROOT %dot.2 = f32[4,4]{1,0} dot(%a, %b), metadata={op_name="jit(run)/snake_stage_5/dot_general"}\n')
    kinds = devicetrace.hlo_kinds(text)
    assert kinds == {"fusion.1": "fusion f32[256,34]{1,0}", "copy.9": "copy (s32[], f32[256,574]{1,0})",
                     "dot.2": "dot f32[4,4]{1,0}"}
    ops = [_op("fusion.1", 0, 10), _op("dot.2", 10, 30), _op("fusion.1", 40, 10), _op("copy.9", 50, 5)]
    result = devicetrace.attribute(ops, devicetrace.hlo_op_names(text), {"snake_stage_5": "solver"},
                                   2, 1e-6, kinds, top=1)
    stages = {s["stage"]: s for s in result["stages"]}
    assert stages["solver"]["ops"] == [{"op": "dot.2", "kind": "dot f32[4,4]{1,0}",
                                        "op_name": "jit(run)/snake_stage_5/dot_general",
                                        "kernel_ms": 1.5e-5, "kernels": 0.5}]
    assert stages[OTHER]["ops"][0]["kind"] == "copy (s32[], f32[256,574]{1,0})"


@pytest.fixture(scope="module")
def traced(tmp_path_factory):
    """A scan of two scoped stages, one 4096x the other's multiply-adds, traced on the CPU (at
    512x, 32 against 256 wide, a loaded 2-core host timed the small stage at 0.41 ms a step and
    the big one at 0.99: the small kernels' fixed cost, not their work)."""

    def body(carry, _):
        small, big = carry
        with jax.named_scope("snake_stage_0"):
            small = jnp.tanh(small @ small)
        with jax.named_scope("snake_stage_1"):
            big = jnp.tanh(big @ big)
        return (small, big), None

    steps = 4
    program = jax.jit(lambda c: jax.lax.scan(body, c, None, length=steps)[0])
    args = ((jnp.eye(32) * 0.5, jnp.eye(512) * 0.5),)
    compiled = program.lower(*args).compile()
    scopes = {"snake_stage_0": "small", "snake_stage_1": "big"}
    return devicetrace.trace_program(compiled, args, steps, tmp_path_factory.mktemp("trace"), scopes), steps


def test_trace_attributes_each_stage_its_kernels(traced):
    result, steps = traced
    stages = {s["stage"]: s for s in result["stages"]}
    assert set(stages) == {"small", "big", OTHER}
    assert stages["small"]["kernels"] >= 1 and stages["big"]["kernels"] >= 1  # per step
    assert stages["big"]["kernel_ms"] > 4 * stages["small"]["kernel_ms"] > 0
    assert 0 < result["busy_ms"] <= result["wall_ms"]
    assert result["untraced_wall_ms"] > 0
    assert result["kernels_per_step"] == pytest.approx(sum(s["kernels"] for s in result["stages"]))
    assert any(op["kind"].startswith(("dot", "fusion", "custom-call")) for op in stages["big"]["ops"])
    assert stages["big"]["ops"][0]["kernel_ms"] <= stages["big"]["kernel_ms"] + 1e-9


def test_bench_trace_finds_every_stage_of_the_hard_step(tmp_path):
    """`bench --trace` on the hard floor's step (the arrow step, its diagonal the servo
    references): each of its stages (the block pool aside, which the hard floor lacks) and
    each part of the arrow solve runs kernels under its scope, and they are most of the step's."""
    from snake_mjx.perf import profile
    from snake_mjx.solver import newton

    result = profile.bench_trace("hard", 2, 3, str(tmp_path), "Newton", in_contact=False)  # one compile
    stages = {s["stage"]: s for s in result["stages"]}
    # the seven stages of `_profile_stages`, the arrow solve's parts, the unattributed rest
    assert len(stages) == 7 + len(newton.SOLVER_PARTS) + 1
    for label, st in stages.items():
        if label.startswith("block pool"):
            assert st["kernels"] == 0
        elif label != OTHER:
            assert st["kernels"] > 0 and st["kernel_ms"] > 0, label
    attributed = sum(st["kernel_ms"] for label, st in stages.items() if label != OTHER)
    assert attributed > stages[OTHER]["kernel_ms"]
    assert result["busy_ms"] <= result["wall_ms"]
