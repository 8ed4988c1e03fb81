"""The zoo's side of checkpoints (:mod:`sb3_ad3.common.checkpoint`): the run's options and best model
saved with each checkpoint, the check of a resumed run's options, best models written whole, and Ctrl-C
turned into a checkpoint at the next iteration boundary."""

from __future__ import annotations

import contextlib
import io
import signal
import sys
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback

from sb3_ad3.common.checkpoint import Checkpoint, TrainingCheckpointCallback
from sb3_ad3.common.utils import write_atomically
from sb3_ad3.zoo.config import ZooError

#: the name of the :class:`RunRecord` among a checkpoint's tracked objects
RUN_RECORD = "zoo_run"
#: ``--checkpoint-every`` not given: no periodic checkpoint (only the one after a Ctrl-C)
NEVER = 2**62


class ResumeError(ZooError):
    """``--resume-checkpoint`` with options that do not continue the checkpoint's run."""


class RunInterrupted(Exception):
    """Ctrl-C stopped ``train``; ``checkpoint`` is the newest checkpoint of the run (None: there is none)."""

    def __init__(self, checkpoint: Path | None) -> None:
        super().__init__(f"interrupted; checkpoint: {checkpoint}")
        self.checkpoint = checkpoint


class RunRecord:
    """Tracked in the run's checkpoints: the options that decide the run's callbacks, and the best model
    of its evaluations so far (``best_model.zip``), which a resumed run puts into its own folder."""

    def __init__(self, options: Mapping[str, Any], best_model: Path | None) -> None:
        self.options = dict(options)
        self.best_model = best_model

    def state_dict(self) -> dict[str, Any]:
        best = self.best_model
        return {"options": dict(self.options), "best_model": best.read_bytes() if best and best.is_file() else None}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if state["best_model"] is not None and self.best_model is not None:
            write_atomically(self.best_model, state["best_model"])


def check_resume(checkpoint: Checkpoint, n_timesteps: int, options: Mapping[str, Any], tracked: list[str]) -> None:
    """Refuse to continue ``checkpoint`` with another total (``-n``) or other callback options than its run's,
    naming them (the tracked callbacks would not match)."""
    if n_timesteps != checkpoint.total_timesteps:
        raise ResumeError(
            f"{checkpoint.path} is of a run of {checkpoint.total_timesteps} timesteps; this one has -n {n_timesteps}: "
            f"resume with -n {checkpoint.total_timesteps}, the options the run was started with"
        )
    record = checkpoint.tracked.get(RUN_RECORD)
    if record is not None:
        saved = record["options"]
        names = [name for name in {**saved, **options} if saved.get(name) != options.get(name)]
        if names:

            def listed(values: Mapping[str, Any]) -> str:
                return ", ".join(f"{name} {values.get(name, 'unset')}" for name in names)

            raise ResumeError(
                f"{checkpoint.path} was written by a run with {listed(saved)}; this one has {listed(options)}: "
                f"resume with the options the run was started with ({', '.join(names)} must match)"
            )
    if sorted(checkpoint.tracked) != sorted(tracked):
        raise ResumeError(
            f"{checkpoint.path}: the run's callbacks differ from the checkpoint's (saved {sorted(checkpoint.tracked)}, "
            f"this run {sorted(tracked)}): resume with the options the run was started with; "
            f"{', '.join(options)} must match"
        )


class _SaveBestModel(BaseCallback):
    """``callback_on_new_best`` of an evaluation: the model into ``path``, written whole or not at all."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        buffer = io.BytesIO()
        self.model.save(buffer)
        write_atomically(self.path, buffer.getvalue())
        return True


def save_best_model_atomically(evaluation: EvalCallback) -> None:
    """Make ``evaluation`` write ``best_model.zip`` through a temporary file: a save that fails (or a kill
    while writing) leaves the previous best model, never a truncated or empty one."""
    if evaluation.best_model_save_path is None:
        return
    saver = _SaveBestModel(Path(evaluation.best_model_save_path) / "best_model.zip")
    previous = evaluation.callback_on_new_best
    evaluation.best_model_save_path = None  # SB3's own save, in place, is replaced by the saver
    evaluation.callback_on_new_best = saver if previous is None else CallbackList([saver, previous])
    evaluation.callback_on_new_best.parent = evaluation


class ZooCheckpoints(TrainingCheckpointCallback):
    """Checkpoints every ``every_updates`` (``NEVER``: none), and, once :attr:`stop_requested` is set (the
    first Ctrl-C), one at the next iteration boundary, where it stops the run (KeyboardInterrupt). Its folder
    is made with its first checkpoint."""

    stop_requested = False
    #: the updates of the last checkpoint written
    saved_at: int | None = None

    def _init_callback(self) -> None:
        existed = self.save_dir.exists()
        super()._init_callback()
        if not existed:
            self.save_dir.rmdir()

    def save(self, updates: int | None = None) -> Path:
        self.save_dir.mkdir(parents=True, exist_ok=True)
        self.saved_at = int(getattr(self.model, "_n_updates", 0)) if updates is None else updates
        return super().save(self.saved_at)

    def _on_rollout_start(self) -> None:
        super()._on_rollout_start()
        if self.stop_requested:
            updates = int(getattr(self.model, "_n_updates", 0))
            if self.saved_at != updates:
                self.save(updates)
            raise KeyboardInterrupt


@contextlib.contextmanager
def stop_at_next_iteration(keeper: ZooCheckpoints) -> Iterator[None]:
    """While open (main thread only), the first Ctrl-C asks ``keeper`` to checkpoint and stop at the next
    iteration boundary; a second one stops at once."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        yield
        return

    def request_stop(signum: int, frame: Any) -> None:
        keeper.stop_requested = True
        signal.signal(signal.SIGINT, signal.default_int_handler)
        print(
            "\nCtrl-C: stopping at the end of this iteration, with a checkpoint to resume from "
            "(Ctrl-C again to stop now, without one)",
            file=sys.stderr,
            flush=True,
        )

    previous = signal.signal(signal.SIGINT, request_stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
