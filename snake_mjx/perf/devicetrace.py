"""Where a compiled program's device time goes, from one `jax.profiler` trace.

Why: `bench --profile` times each prefix of the step's stages as its own program, which costs one
compile per stage (on the GPU a minute or more each for the soft floor's solver stages) and
cannot say how much of a step is kernels and how much is the time between them (launches, and
the host round trip of every `while_loop` iteration's predicate). Here the step is compiled once
with each stage under its own `jax.named_scope`, run under the profiler, and every device
operation in the trace is attributed to the stage whose scope its HLO metadata names. The result per step: each stage's kernel time and kernel count, the
kernels' busy time in all, and the wall time of the traced run and of an untraced one. The
profiler slows a run, so the busy time is to be read against the untraced wall: the gap is the
device's idle time between kernels, at most (docs/design.md, "Tree passes without a step per
level", quotes a soft step's busy share).

The trace is read with `jax.profiler.ProfileData` (no TensorFlow or TensorBoard needed). On the
GPU the operations are the device plane's kernel and copy events; on the CPU (the tests) the XLA
thunks on the host's XLA threads. Only leaf events count: an event that contains another on the
same line (a `while` thunk around its body's kernels) is not added again. XLA may fuse operations
of neighbouring stages into one kernel; it is then attributed to the stage of its root operation.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

# an HLO instruction and its metadata's op_name (the JAX name stack, named scopes included)
_INSTRUCTION = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=.*?metadata=\{[^}]*?op_name=\"([^\"]*)\"",
                          re.MULTILINE)
OTHER = "unattributed (no stage scope: e.g. carry copies)"


def hlo_op_names(hlo_text: str) -> dict[str, str]:
    """{HLO instruction name: its op_name} for every instruction with metadata in a compiled
    module's text (`compiled.as_text()`)."""
    return dict(_INSTRUCTION.findall(hlo_text))


# an HLO instruction's name, result shape and opcode: `%copy.3 = f32[256,574]{1,0} copy(...`
_SHAPE_OPCODE = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=\s*(.+?)\s+([\w\-]+)\(", re.MULTILINE)


def hlo_kinds(hlo_text: str) -> dict[str, str]:
    """{HLO instruction name: "opcode shape"} for every instruction of a compiled module's text:
    what an operation is where its metadata names no JAX op (XLA's own copies, say)."""
    return {name: f"{opcode} {shape}" for name, shape, opcode in _SHAPE_OPCODE.findall(hlo_text)}


@dataclass(frozen=True)
class DeviceOp:
    """One device operation in a trace: the HLO instruction its annotation names, the HLO
    instruction its kernel's name reads as (XLA names a fusion's kernel after it, '.' as '_'; the
    two differ inside a command buffer, whose kernels carry the buffer's annotation), the line it
    ran on, start and length."""

    hlo_op: str
    kernel_op: str
    line: str
    start_ns: float
    duration_ns: float


def _is_device_plane(name: str) -> bool:
    return name.startswith("/device:") and "CPU" not in name


def _stat(event, key: str):
    for k, v in event.stats:
        if k == key:
            return v
    return None


def device_ops(xplane_path: str | Path) -> tuple[list[DeviceOp], dict]:
    """The leaf device operations of a trace file (`*.xplane.pb`) and what the trace held ({line:
    events}, the stat keys of one event: so that a trace this cannot read says why). Accelerator
    planes if the trace has any (their stream lines; the derived 'XLA Ops' line if the streams
    hold no event), else the host's XLA threads (CPU backend). An event's HLO op is its
    `hlo_op` stat, else its name read as a kernel name (XLA names a fusion's kernel after it,
    '.' as '_'), or both (`DeviceOp`)."""
    import jax

    data = jax.profiler.ProfileData.from_file(str(xplane_path))
    planes = [p for p in data.planes if _is_device_plane(p.name)]
    on_accelerator = bool(planes)
    if not on_accelerator:
        planes = [p for p in data.planes if p.name == "/host:CPU"]
    held, lines = {}, {}
    for plane in planes:
        for line in plane.lines:
            events = []
            for ev in line.events:
                if not held.get("stat_keys") and on_accelerator:
                    held["stat_keys"] = sorted(k for k, _ in ev.stats)
                hlo_op = _stat(ev, "hlo_op")
                kernel_op = re.sub(r"_(\d+)$", r".\1", ev.name) if on_accelerator else ""
                if hlo_op is not None or kernel_op:
                    events.append(DeviceOp(str(hlo_op or ""), kernel_op, line.name,
                                           float(ev.start_ns), float(ev.duration_ns)))
            held[f"{plane.name} {line.name}"] = len(events)
            lines[(plane.name, line.name)] = _leaves(events)
    if on_accelerator:
        streams = [op for (_, name), ops in lines.items() if name.startswith("Stream") for op in ops]
        derived = [op for (_, name), ops in lines.items() if name == "XLA Ops" for op in ops]
        return (streams or derived), held
    return [op for ops in lines.values() for op in ops], held


def _leaves(events: list[DeviceOp]) -> list[DeviceOp]:
    """The events of one line that contain no other event of that line."""
    events = sorted(events, key=lambda e: (e.start_ns, -e.duration_ns))
    parent = [False] * len(events)
    for i, e in enumerate(events):
        end = e.start_ns + e.duration_ns
        j = i + 1
        if j < len(events) and events[j].start_ns < end and events[j].start_ns + events[j].duration_ns <= end:
            parent[i] = True
    return [e for e, p in zip(events, parent) if not p]


def busy_ns(ops: list[DeviceOp]) -> float:
    """Length of the union of the operations' intervals (time with at least one running)."""
    total, cur_start, cur_end = 0.0, None, None
    for op in sorted(ops, key=lambda o: o.start_ns):
        s, e = op.start_ns, op.start_ns + op.duration_ns
        if cur_end is None or s > cur_end:
            if cur_end is not None:
                total += cur_end - cur_start
            cur_start, cur_end = s, e
        else:
            cur_end = max(cur_end, e)
    if cur_end is not None:
        total += cur_end - cur_start
    return total


def attribute(ops: list[DeviceOp], op_names: dict[str, str], scopes: dict[str, str],
              steps: int, wall_s: float, kinds: dict[str, str] | None = None, top: int = 0) -> dict:
    """Per step: each stage's kernel time (ms) and kernel count, from `scopes` {scope name found
    in an op_name: stage label} (of nested scopes the innermost, the one named last in the
    op_name; the rest is `OTHER`), the busy time of all operations, the wall time, and the idle
    time between them. With `top`, also each stage's `top` costliest HLO operations (`"ops"`:
    name, what it is from `kinds` (`hlo_kinds`), its op_name's last 120 characters, time and
    count per step), so that a trace's heavy kernels can be named after the trace is gone."""
    per_op: dict[str, dict[str, list]] = {label: {} for label in [*scopes.values(), OTHER]}
    for op in ops:  # stage -> {HLO op: [ms, count] per step}
        hlo_op = op.hlo_op if op.hlo_op in op_names or not op.kernel_op else op.kernel_op
        op_name = op_names.get(op.hlo_op) or op_names.get(op.kernel_op, "")
        found = [(op_name.rfind(scope), lab) for scope, lab in scopes.items() if scope in op_name]
        cost = per_op[max(found)[1] if found else OTHER].setdefault(hlo_op, [0.0, 0.0])
        cost[0] += op.duration_ns / 1e6 / steps
        cost[1] += 1 / steps
    stages = []
    for label, costs in per_op.items():  # per-step sums of many events: round off the float dust
        st = {"stage": label, "kernel_ms": round(sum(ms for ms, _ in costs.values()), 6),
              "kernels": round(sum(n for _, n in costs.values()), 3)}
        if top:
            heavy = sorted(costs.items(), key=lambda item: -item[1][0])[:top]
            st["ops"] = [{"op": name, "kind": (kinds or {}).get(name, ""),
                          "op_name": op_names.get(name, "")[-120:], "kernel_ms": round(ms, 6),
                          "kernels": round(n, 3)} for name, (ms, n) in heavy]
        stages.append(st)
    busy_ms = busy_ns(ops) / 1e6 / steps
    wall_ms = wall_s * 1e3 / steps
    return {"stages": stages, "kernels_per_step": len(ops) / steps,
            "busy_ms": busy_ms, "wall_ms": wall_ms, "idle_ms": wall_ms - busy_ms}


def trace_program(compiled, args: tuple, steps: int, trace_dir: str | Path, scopes: dict[str, str],
                  top: int = 8) -> dict:
    """Run a compiled program (`jax.jit(f).lower(*args).compile()`, `steps` repetitions of what is
    measured) once to warm it, once timed alone (`untraced_wall_ms`: the profiler's own cost per
    event is not in it), then once under the profiler, and attribute that run's device time
    (`attribute`; its wall, busy and idle times are the traced run's). The trace stays in
    `trace_dir` (TensorBoard / Perfetto can open it); each stage keeps its `top` costliest
    operations."""
    import time

    import jax

    jax.block_until_ready(compiled(*args))
    t0 = time.perf_counter()
    jax.block_until_ready(compiled(*args))
    untraced_ms = (time.perf_counter() - t0) * 1e3 / steps
    trace_dir = Path(trace_dir)
    jax.profiler.start_trace(str(trace_dir))
    t0 = time.perf_counter()
    jax.block_until_ready(compiled(*args))
    wall_s = time.perf_counter() - t0
    jax.profiler.stop_trace()
    path = max(trace_dir.glob("**/*.xplane.pb"), key=lambda p: p.stat().st_mtime)
    ops, held = device_ops(path)
    text = compiled.as_text()
    result = attribute(ops, hlo_op_names(text), scopes, steps, wall_s, hlo_kinds(text), top)
    return {**result, "untraced_wall_ms": untraced_ms, "trace": str(path), "trace_held": held}
