"""The trainer core (no command line here): :func:`train` with AdamW, warmup + cosine, gradient clipping, bf16
autocast on GPU, atomic safetensors checkpoints and exact resume, JSON-lines metrics."""

from model.trainer.checkpoint import Checkpoint, latest_checkpoint, list_checkpoints
from model.trainer.loop import TrainResult, step_generator, train

__all__ = ["Checkpoint", "TrainResult", "latest_checkpoint", "list_checkpoints", "step_generator", "train"]
