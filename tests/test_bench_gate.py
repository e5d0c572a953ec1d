"""perf.gate.TimingGate: benchmark processes sharing one GPU compile side by side but never time at
once (docs/performance.md). No jax work: processes sleep inside their timed regions."""

import multiprocessing as mp
import time

from snake_mjx.perf.gate import TimingGate


def _worker(spec: str, compile_s: float, queue) -> None:
    gate = TimingGate(spec)
    time.sleep(compile_s)  # the "compile", outside the gate
    arrived = time.time()
    with gate.timing():
        start = time.time()
        time.sleep(0.3)
        end = time.time()
    assert gate.all_ready is True
    queue.put((arrived, start, end))


def test_processes_wait_for_each_other_then_time_one_at_a_time(tmp_path):
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    spec = f"{tmp_path}:3:{time.time() + 60}"
    procs = [ctx.Process(target=_worker, args=(spec, c, queue)) for c in (0.0, 0.5, 1.5)]
    for p in procs:
        p.start()
    rows = sorted(queue.get(timeout=60) for _ in procs)
    for p in procs:
        p.join(timeout=10)
    last_arrival = max(r[0] for r in rows)
    # the barrier: nobody starts timing before the slowest compile is done
    assert all(start >= last_arrival - 0.05 for _, start, _ in rows)
    # the lock: timed regions do not overlap
    spans = sorted((start, end) for _, start, end in rows)
    assert all(a_end <= b_start + 0.01 for (_, a_end), (b_start, _) in zip(spans, spans[1:]))


def test_a_missing_process_delays_the_others_only_until_the_deadline(tmp_path):
    gate = TimingGate(f"{tmp_path}:2:{time.time() + 1.0}")  # the second process never comes
    t0 = time.time()
    with gate.timing():
        waited = time.time() - t0
    assert 0.5 < waited < 5.0
    assert gate.all_ready is False


def test_without_a_spec_the_gate_does_nothing():
    gate = TimingGate(None)
    t0 = time.time()
    with gate.timing():
        pass
    assert time.time() - t0 < 0.1
    assert gate.all_ready is None
