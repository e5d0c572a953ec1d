"""Orbax checkpoints of a search: the full GA state and the history so far, every N generations.

A checkpoint is a plain dict of arrays (no device layout), so a run with another device count
can read it. `latest()` restores the newest checkpoint that reads back whole; an unreadable one
(a truncated or corrupt file) is reported and the previous one is used.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import orbax.checkpoint as ocp


class Checkpoints:
    """Checkpoints of one search output folder (`DIR/checkpoints/<generation>`)."""

    def __init__(self, directory: str | Path, keep: int):
        self.directory = Path(directory).absolute()
        options = ocp.CheckpointManagerOptions(max_to_keep=keep, enable_async_checkpointing=False,
                                               create=True)
        self._manager = ocp.CheckpointManager(self.directory, options=options)

    def steps(self) -> list[int]:
        return sorted(self._manager.all_steps())

    def save(self, step: int, tree: dict) -> None:
        """Write `tree` (a dict of arrays) as checkpoint `step`, synchronously."""
        if step in self._manager.all_steps():
            return
        host = {k: np.asarray(v) for k, v in tree.items()}
        self._manager.save(step, args=ocp.args.StandardSave(host), force=True)
        self._manager.wait_until_finished()

    def restore(self, step: int) -> dict:
        """The tree (a dict of numpy arrays) of checkpoint `step`; raises if it does not read back."""
        tree = self._manager.restore(step, args=ocp.args.StandardRestore())
        return {k: np.asarray(v) for k, v in tree.items()}

    def latest(self, log=None) -> tuple[int, dict] | None:
        """(step, tree) of the newest checkpoint that restores, or None when there is none."""
        log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        for step in reversed(self.steps()):
            try:
                tree = self.restore(step)
            except Exception as e:  # noqa: BLE001 - orbax/tensorstore raise many kinds
                log(f"warning: checkpoint {self.directory / str(step)} is unreadable "
                    f"({type(e).__name__}: {str(e).splitlines()[0][:160]}); trying the previous one")
                continue
            return step, tree
        return None

    def close(self) -> None:
        self._manager.close()
