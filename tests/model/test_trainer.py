"""model/trainer: lr schedule, AdamW groups, atomic checkpoints, exact resume, JSON-lines metrics, LoRA runs; driven
with the real tiny-cpu WholeBodyWAM on synthetic batch-contract samples through model/data's BatchStream."""

from __future__ import annotations

import json
import math

import pytest
import torch

from model.lora import apply_lora
from model.trainer import latest_checkpoint, list_checkpoints, train
from model.trainer.checkpoint import load_safetensors
from model.trainer.optim import lr_factor, param_groups
from tests.model.batches import tiny_model
from tests.model.synthetic_dataset import SyntheticSamples

HASH = "c0ffee" * 10 + "abcd"


def _model(**train_overrides):
    return tiny_model(seed=0, train={"batch_size": 2, "checkpoint_every": 2, **train_overrides})


def _losses(path):
    return [json.loads(line)["loss"] for line in path.read_text().splitlines()]


def test_lr_factor_warmup_then_cosine():
    # 100 steps, 5 % warmup: 1/5 .. 5/5, then cosine from 1 to 0 over the remaining 95.
    assert [lr_factor(s, 100, 0.05, "cosine") for s in range(5)] == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0])
    assert lr_factor(5, 100, 0.05, "cosine") == pytest.approx(1.0)
    assert lr_factor(5 + 95 // 2, 100, 0.05, "cosine") == pytest.approx(0.5 * (1 + math.cos(math.pi * 47 / 95)))
    assert lr_factor(99, 100, 0.05, "cosine") == pytest.approx(0.5 * (1 + math.cos(math.pi * 94 / 95)))
    assert lr_factor(50, 100, 0.05, "constant") == 1.0
    assert lr_factor(0, 10, 0.0, "cosine") == 1.0
    with pytest.raises(ValueError):
        lr_factor(0, 0, 0.05, "cosine")


def test_weight_decay_only_on_weight_matrices():
    model = _model()
    groups = param_groups(model, 1e-5)
    decay, no_decay = groups[0]["names"], groups[1]["names"]
    assert groups[0]["weight_decay"] == 1e-5 and groups[1]["weight_decay"] == 0.0
    assert "blocks.0.self_attn.q.weight" in decay
    assert "blocks.0.self_attn.q.bias" in no_decay and "blocks.0.modulation" in decay  # (1, 6, dim) is a tensor
    assert all(not n.endswith(".bias") for n in decay)
    assert any("norm" in n for n in no_decay)
    assert len(decay) + len(no_decay) == sum(1 for p in model.parameters() if p.requires_grad)


def test_run_writes_metrics_and_atomic_checkpoints(tmp_path):
    model = _model()
    data = SyntheticSamples(model.config, size=6)
    result = train(model.config, data, model, tmp_path, 5, dataset_content_hash=HASH)
    records = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in records] == [1, 2, 3, 4, 5]
    assert all(math.isfinite(r["loss"]) and r["lr"] > 0 and r["grad_norm"] >= 0 for r in records)
    assert {"loss_manipulation", "loss_uwbc"} <= set(records[0])
    assert records[-1]["samples"] == 10
    assert [c.step for c in list_checkpoints(tmp_path)] == [2, 4, 5]  # every 2 steps and the last
    assert not [p for p in (tmp_path / "checkpoints").iterdir() if p.name.startswith(".tmp")]
    last = latest_checkpoint(tmp_path)
    assert result.checkpoint == last.path and result.steps == 5
    assert result.loss_first == records[0]["loss"] and result.loss_last == records[-1]["loss"]
    assert last.record["dataset_content_hash"] == HASH and last.record["data"]["position"] == 10 % 6
    assert last.record["config"]["train"]["lr"] == model.config.train.lr
    weights, meta = load_safetensors(last.path / "model.safetensors")
    assert meta["step"] == "5" and meta["lora"] == "False"
    params = dict(model.named_parameters())
    assert set(weights) == set(params)
    for name, value in weights.items():
        assert torch.equal(value, params[name].detach()), name
    opt, opt_meta = load_safetensors(last.path / "optimizer.safetensors")
    assert "rng.torch" in opt and any(k.endswith(".exp_avg_sq") for k in opt)
    assert json.loads(opt_meta["param_groups"])[0]["names"][0] in params
    # A fresh (not resuming) run refuses a directory with checkpoints; a kill's partial directory is removed.
    (tmp_path / "checkpoints" / ".tmp-step-00000006-999").mkdir()
    with pytest.raises(ValueError, match="resume it or use a new directory"):
        train(model.config, data, model, tmp_path, 6, resume=False)
    assert not (tmp_path / "checkpoints" / ".tmp-step-00000006-999").exists()


class Interrupt(Exception):
    pass


def test_resume_gives_the_uninterrupted_loss_curve(tmp_path):
    steps = 7
    full_model = _model(checkpoint_every=3)
    data = SyntheticSamples(full_model.config, size=5)  # the order wraps into a second epoch
    train(full_model.config, data, full_model, tmp_path / "full", steps, dataset_content_hash=HASH)
    full = _losses(tmp_path / "full" / "metrics.jsonl")

    def kill_after_5(record):
        if record["step"] == 5:
            raise Interrupt

    model = _model(checkpoint_every=3)
    with pytest.raises(Interrupt):
        train(model.config, data, model, tmp_path / "run", steps, dataset_content_hash=HASH, on_step=kill_after_5)
    assert [c.step for c in list_checkpoints(tmp_path / "run")] == [3]
    assert len(_losses(tmp_path / "run" / "metrics.jsonl")) == 5  # steps 4 and 5 are redone after the resume

    fresh = _model(checkpoint_every=3)  # a new process would build the model from scratch
    torch.manual_seed(1234)  # and have another global RNG state: the checkpoint restores it
    result = train(fresh.config, data, fresh, tmp_path / "run", steps, dataset_content_hash=HASH)
    resumed = _losses(tmp_path / "run" / "metrics.jsonl")
    assert resumed == full  # bit for bit
    assert result.loss_first == full[0] and result.loss_last == full[-1]
    for (name, a), (_, b) in zip(full_model.named_parameters(), fresh.named_parameters()):
        assert torch.equal(a, b), name
    # A finished run resumed again does nothing; another dataset content is refused.
    again = train(fresh.config, data, fresh, tmp_path / "run", steps, dataset_content_hash=HASH)
    assert again.steps == steps and _losses(tmp_path / "run" / "metrics.jsonl") == full
    with pytest.raises(ValueError, match="dataset content"):
        train(
            fresh.config, data, _model(checkpoint_every=3), tmp_path / "run", steps + 1, dataset_content_hash="f" * 64
        )


def test_lora_run_saves_only_adapters_and_heads_and_resumes(tmp_path):
    model = _model(lora=True, checkpoint_every=2)
    data = SyntheticSamples(model.config, size=4)
    base = {n: p.detach().clone() for n, p in model.named_parameters()}
    train(model.config, data, model, tmp_path, 2)
    weights, meta = load_safetensors(latest_checkpoint(tmp_path).path / "model.safetensors")
    assert meta["lora"] == "True"
    assert weights and all(".lora_" in n or n.startswith(("action_", "state_encoder", "uwbc_")) for n in weights)
    assert any(".lora_B." in n for n in weights)
    # The base stayed frozen.
    params = dict(model.named_parameters())
    torch.testing.assert_close(
        params["blocks.0.ffn.0.base_layer.weight"], base["blocks.0.ffn.0.weight"], atol=0, rtol=0
    )
    # Resuming onto a fresh base (the user's base weights + the LoRA checkpoint) continues the run.
    fresh = _model(lora=True, checkpoint_every=2)
    result = train(fresh.config, data, fresh, tmp_path, 3)
    assert result.steps == 3 and len(_losses(tmp_path / "metrics.jsonl")) == 3
    already = _model(lora=True)
    apply_lora(already, rank=4, alpha=4)  # adapters applied by the caller are kept, not doubled
    n_before = sum(1 for n, _ in already.named_parameters() if ".lora_A." in n)
    train(already.config, data, already, tmp_path / "other", 1)
    assert sum(1 for n, _ in already.named_parameters() if ".lora_A." in n) == n_before


@pytest.mark.slow
def test_training_lowers_the_loss(tmp_path):
    """40 steps on four fixed samples lower the loss on those samples, measured with fixed flow times and noise
    (eight seeded generators) so the per-step sampling noise of the flow loss does not hide it."""
    from model.data.loader import collate

    model = tiny_model(seed=0, train={"batch_size": 4, "checkpoint_every": 100, "lr": 3e-3, "warmup_ratio": 0.0,
                                      "lr_schedule": "constant"})  # fmt: skip
    data = SyntheticSamples(model.config, size=4)
    batch = collate([data[i] for i in range(4)])

    def fixed_loss():
        with torch.no_grad():
            return sum(
                model.loss(batch, generator=torch.Generator().manual_seed(100 + i)).loss.item() for i in range(8)
            )

    before = fixed_loss()
    train(model.config, data, model, tmp_path, 40)
    after = fixed_loss()
    print(f"fixed-noise loss before {before / 8:.3f} after {after / 8:.3f}")
    assert after < 0.97 * before  # measured: 3.878 -> 3.670 (the overfit benchmark is benchmarks/train.py's job)


KILL_CHILD = """
import os, signal, sys
from pathlib import Path
import torch
torch.set_num_threads(int(sys.argv[3]))  # the parent's: bit-equal sums need the same thread count
from model.trainer import train
from tests.model.batches import tiny_model
from tests.model.synthetic_dataset import SyntheticSamples

model = tiny_model(seed=0, train={"batch_size": 2, "checkpoint_every": 3})
data = SyntheticSamples(model.config, size=5)

def kill(record):
    if record["step"] == int(sys.argv[2]):
        os.kill(os.getpid(), signal.SIGKILL)

train(model.config, data, model, Path(sys.argv[1]), 7, on_step=kill)
"""


@pytest.mark.slow
def test_resume_after_sigkill_gives_the_uninterrupted_loss_curve(tmp_path):
    """A training process killed with SIGKILL after step 5 (checkpoint at 3) resumes in another process onto the
    loss curve of an uninterrupted in-process run."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root)}
    run = tmp_path / "killed"
    proc = subprocess.run(
        [sys.executable, "-c", KILL_CHILD, str(run), "5", str(torch.get_num_threads())],
        env=env,
        cwd=root,
        capture_output=True,
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()[-2000:]
    assert [c.step for c in list_checkpoints(run)] == [3]

    model = tiny_model(seed=0, train={"batch_size": 2, "checkpoint_every": 3})
    data = SyntheticSamples(model.config, size=5)
    train(model.config, data, model, run, 7)
    reference = tiny_model(seed=0, train={"batch_size": 2, "checkpoint_every": 3})
    train(reference.config, data, reference, tmp_path / "reference", 7)
    assert _losses(run / "metrics.jsonl") == _losses(tmp_path / "reference" / "metrics.jsonl")


def test_a_run_on_a_published_version_records_its_data(tmp_path, published):
    """The real loader (model/data WamDataset over a published version) drives the trainer: the checkpoint holds
    the version's content hash, its data record and the normaliser's tensors; resuming checks the record."""
    from model.data.loader import WamDataset
    from model.data.source import open_pinned

    model = _model(checkpoint_every=2)
    source = open_pinned(published.ref, published.root, verify=True)
    dataset = WamDataset(source, "amo", model.config.horizon)
    result = train(model.config, dataset, model, tmp_path, 2)
    last = latest_checkpoint(tmp_path)
    assert result.dataset_content_hash == source.content_hash == last.record["dataset_content_hash"]
    assert last.record["data_record"]["dataset"] == published.ref
    assert last.record["data_record"]["profile"] == "amo"
    extras = last.extras()
    assert extras and all(k.startswith("normalizer.") for k in extras)
    for key, value in dataset.normalizer.state_dict().items():
        assert torch.equal(extras[f"normalizer.{key}"], value), key
    other = WamDataset(source, "sonic", model.config.horizon)
    with pytest.raises(Exception, match="profile"):
        train(model.config, other, _model(checkpoint_every=2), tmp_path, 3)
