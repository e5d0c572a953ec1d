"""Several benchmark processes on one GPU, none timing another's kernels or compiles."""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from pathlib import Path


class TimingGate:
    """Lets several benchmark processes share one GPU without timing each other.

    Each process compiles on its own (compiles are CPU-bound and take most of a soft-floor row's
    time, so running rows side by side fits more of them into a device call); `ready()` then waits
    until all `n` processes have compiled, or until the deadline (a Unix time), and `timing()`
    holds an exclusive file lock, so that no other process's kernels, nor its compiles (the host
    launches a scan's kernels step by step and shares the CPU), fall inside a measurement.
    `TimingGate(None)` does nothing: one process alone.
    """

    def __init__(self, spec: str | None):
        self.dir = None
        self.all_ready = None  # after ready(): whether every process had compiled (None: no gate)
        if spec:  # "DIR:N:DEADLINE"
            d, n, deadline = spec.rsplit(":", 2)
            self.dir, self.n, self.deadline = Path(d), int(n), float(deadline)
            self.dir.mkdir(parents=True, exist_ok=True)

    def ready(self) -> None:
        if self.dir is None or self.all_ready is not None:
            return
        (self.dir / f"ready.{os.getpid()}").touch()
        while len(list(self.dir.glob("ready.*"))) < self.n and time.time() < self.deadline:
            time.sleep(0.5)
        self.all_ready = len(list(self.dir.glob("ready.*"))) >= self.n

    @contextlib.contextmanager
    def timing(self):
        self.ready()
        if self.dir is None:
            yield
            return
        with open(self.dir / "lock", "w") as f:
            fcntl.flock(f, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(f, fcntl.LOCK_UN)


NO_GATE = TimingGate(None)
