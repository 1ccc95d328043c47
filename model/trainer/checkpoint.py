"""Atomic training checkpoints: one directory per step, written under a temporary name and renamed into place.

Layout of ``RUN/checkpoints/step-00000050/``:

- ``model.safetensors``: the trained weights (LoRA runs: the adapters and new heads only, see model/lora.py;
  full runs: every parameter), metadata ``format``, ``step``, ``lora``.
- ``optimizer.safetensors``: AdamW's state flattened (``state.<index>.<key>``), the torch RNG states
  (``rng.torch``, ``rng.cuda.<i>``); metadata ``param_groups`` (JSON: hyper-parameters and parameter names).
- ``extras.safetensors`` (when given): tensors the caller stores beside (e.g. the normaliser's statistics).
- ``trainer.json``: step, total steps, the data order's state, the config, the dataset content hash, losses.

Every file is fsynced before the directory is renamed (``os.replace``), and the parent directory after, so a
directory named ``step-*`` is always complete: a kill leaves at most a ``.tmp-*`` directory, removed by the next
run. Nothing here unpickles: checkpoints are safetensors and JSON only.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load as st_load
from safetensors.torch import save as st_save
from torch import Tensor

FORMAT = "wbdata.wam.checkpoint/1"
CHECKPOINTS = "checkpoints"
_STEP_DIR = re.compile(r"^step-(\d{8})$")


def step_dir_name(step: int) -> str:
    return f"step-{step:08d}"


def _write_bytes(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _contiguous(tensors: Mapping[str, Tensor]) -> dict[str, Tensor]:
    return {k: v.detach().to("cpu").contiguous().clone() for k, v in tensors.items()}


def save_safetensors(path: Path, tensors: Mapping[str, Tensor], metadata: Mapping[str, str] | None = None) -> None:
    _write_bytes(path, st_save(_contiguous(tensors), metadata=dict(metadata or {})))


def load_safetensors(path: Path) -> tuple[dict[str, Tensor], dict[str, str]]:
    """Tensors and metadata of a safetensors file (read once)."""
    data = path.read_bytes()
    n = int.from_bytes(data[:8], "little")
    header = json.loads(data[8 : 8 + n])
    return st_load(data), header.get("__metadata__", {}) or {}


def optimizer_tensors(optimizer: torch.optim.Optimizer) -> tuple[dict[str, Tensor], str]:
    """AdamW's state as flat tensors and its param groups (without the tensors) as JSON."""
    sd = optimizer.state_dict()
    tensors: dict[str, Tensor] = {}
    for index, state in sd["state"].items():
        for key, value in state.items():
            tensors[f"state.{index}.{key}"] = value if isinstance(value, Tensor) else torch.tensor(value)
    groups = [{k: v for k, v in g.items()} for g in sd["param_groups"]]
    return tensors, json.dumps(groups)


def load_optimizer_tensors(optimizer: torch.optim.Optimizer, tensors: Mapping[str, Tensor], groups_json: str) -> None:
    """Restore :func:`optimizer_tensors` into ``optimizer``; parameter names must match the saved ones."""
    saved_groups = json.loads(groups_json)
    current = optimizer.state_dict()
    if [g.get("names") for g in saved_groups] != [g.get("names") for g in current["param_groups"]]:
        raise ValueError("checkpoint optimizer: the trainable parameters differ from the model's (another model?)")
    state: dict[int, dict[str, Tensor]] = {}
    for key, value in tensors.items():
        _, index, name = key.split(".", 2)
        state.setdefault(int(index), {})[name] = value
    optimizer.load_state_dict({"state": state, "param_groups": saved_groups})


def rng_tensors() -> dict[str, Tensor]:
    out = {"rng.torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        for i, s in enumerate(torch.cuda.get_rng_state_all()):
            out[f"rng.cuda.{i}"] = s
    return out


def restore_rng(tensors: Mapping[str, Tensor]) -> None:
    if "rng.torch" in tensors:
        torch.set_rng_state(tensors["rng.torch"])
    cuda = [tensors[k] for k in sorted(k for k in tensors if k.startswith("rng.cuda."))]
    if cuda and torch.cuda.is_available() and len(cuda) == torch.cuda.device_count():
        torch.cuda.set_rng_state_all(cuda)


@dataclass(frozen=True)
class Checkpoint:
    """A complete checkpoint directory and its trainer record."""

    path: Path
    step: int
    record: dict[str, Any]

    def model_state(self) -> dict[str, Tensor]:
        return load_safetensors(self.path / "model.safetensors")[0]

    def extras(self) -> dict[str, Tensor]:
        path = self.path / "extras.safetensors"
        return load_safetensors(path)[0] if path.exists() else {}


def save_checkpoint(
    run_dir: Path,
    step: int,
    *,
    model_state: Mapping[str, Tensor],
    optimizer: torch.optim.Optimizer,
    record: Mapping[str, Any],
    lora: bool,
    extras: Mapping[str, Tensor] | None = None,
) -> Path:
    """Write checkpoint ``step`` atomically under ``run_dir/checkpoints``; returns its directory."""
    root = Path(run_dir) / CHECKPOINTS
    root.mkdir(parents=True, exist_ok=True)
    final = root / step_dir_name(step)
    tmp = root / f".tmp-{step_dir_name(step)}-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    save_safetensors(
        tmp / "model.safetensors", model_state, {"format": FORMAT, "step": str(step), "lora": str(bool(lora))}
    )
    opt_tensors, groups = optimizer_tensors(optimizer)
    save_safetensors(
        tmp / "optimizer.safetensors", {**opt_tensors, **rng_tensors()}, {"format": FORMAT, "param_groups": groups}
    )
    if extras:
        save_safetensors(tmp / "extras.safetensors", extras, {"format": FORMAT})
    _write_bytes(tmp / "trainer.json", json.dumps({"format": FORMAT, "step": step, **record}, indent=1).encode())
    _fsync_dir(tmp)
    if final.exists():  # a checkpoint of this step from a run that was resumed from an earlier one
        shutil.rmtree(final)
    os.replace(tmp, final)
    _fsync_dir(root)
    return final


def list_checkpoints(run_dir: Path) -> list[Checkpoint]:
    """The complete checkpoints of a run, oldest first."""
    root = Path(run_dir) / CHECKPOINTS
    if not root.is_dir():
        return []
    found = []
    for entry in root.iterdir():
        m = _STEP_DIR.match(entry.name)
        if m and entry.is_dir():
            record = json.loads((entry / "trainer.json").read_text())
            if record.get("format") != FORMAT:
                raise ValueError(f"{entry / 'trainer.json'}: format {record.get('format')!r}, expected {FORMAT!r}")
            found.append(Checkpoint(entry, int(m.group(1)), record))
    return sorted(found, key=lambda c: c.step)


def latest_checkpoint(run_dir: Path) -> Checkpoint | None:
    found = list_checkpoints(run_dir)
    return found[-1] if found else None


def remove_partial(run_dir: Path) -> None:
    """Remove ``.tmp-*`` directories a killed run left behind."""
    root = Path(run_dir) / CHECKPOINTS
    if root.is_dir():
        for entry in root.iterdir():
            if entry.name.startswith(".tmp-") and entry.is_dir():
                shutil.rmtree(entry)


def restore_optimizer_and_rng(checkpoint: Checkpoint, optimizer: torch.optim.Optimizer) -> None:
    tensors, meta = load_safetensors(checkpoint.path / "optimizer.safetensors")
    load_optimizer_tensors(
        optimizer, {k: v for k, v in tensors.items() if k.startswith("state.")}, meta["param_groups"]
    )
    restore_rng(tensors)
