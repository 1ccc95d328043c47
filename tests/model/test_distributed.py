"""model/trainer/distributed.py: two gloo processes on CPU launched with torchrun (what users run) train the real
tiny-cpu WholeBodyWAM on synthetic batch-contract samples; their loss curve and weights equal a one-process run with
the same global batch (4 = 2 processes x 2 samples = 1 process x 2 micro-batches of 2), also after a resume in a
new launch's fresh model, and FSDP2 (fully_shard per DiT block) gives DDP's losses and weights.

One torchrun launch runs several jobs (tests/model/distributed_worker.py), so the imports are paid once per launch:
the DDP launch is the fast test, the FSDP launch is marked slow."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from model.trainer import latest_checkpoint, list_checkpoints, step_generator, train
from model.trainer.checkpoint import load_safetensors
from model.trainer.distributed import (
    DistContext,
    LossModule,
    env_world,
    shard_generator,
    split_batch,
    step_loss_and_backward,
    wrap_model,
)
from tests.model.batches import make_batch, tiny_model
from tests.model.synthetic_dataset import SyntheticSamples

ROOT = Path(__file__).resolve().parents[2]
BATCH, ACCUM_REF, SIZE, STEPS = 2, 2, 6, 4  # per-rank batch 2 on 2 ranks; 16 samples of 6 wrap into epoch 2
WORKER = ROOT / "tests" / "model" / "distributed_worker.py"


def _torchrun(root: Path, *jobs: str) -> str:
    """Launch the worker on 2 processes (``--standalone``: a free rendezvous port on localhost); its output."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", str(WORKER),
           str(root), str(BATCH), "1", str(SIZE), *jobs]  # fmt: skip
    proc = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    return proc.stdout


def _losses(run: Path) -> list[float]:
    return [json.loads(line)["loss"] for line in (run / "metrics.jsonl").read_text().splitlines()]


def _weights(run: Path) -> dict[str, torch.Tensor]:
    return load_safetensors(latest_checkpoint(run).path / "model.safetensors")[0]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One process, global batch 4 as 2 micro-batches of 2 (grad_accum_steps 2): losses and final weights."""
    run = tmp_path_factory.mktemp("one_process")
    model = tiny_model(seed=0, train={"batch_size": BATCH, "grad_accum_steps": ACCUM_REF, "checkpoint_every": 2})
    train(model.config, SyntheticSamples(model.config, size=SIZE), model, run, STEPS)
    return _losses(run), {n: p.detach().clone() for n, p in model.named_parameters()}


@pytest.fixture(scope="module")
def ddp_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("ddp")
    _torchrun(root, f"ddp:ddp:{STEPS}", f"resumed:ddp:2,{STEPS}")
    return root


def _assert_same_run(run: Path, reference) -> None:
    ref_losses, ref_params = reference
    assert _losses(run) == pytest.approx(ref_losses, rel=1e-5, abs=1e-6)
    weights = _weights(run)
    assert set(weights) == set(ref_params)
    for name, value in ref_params.items():
        torch.testing.assert_close(weights[name], value, rtol=1e-5, atol=1e-6, msg=name)


def test_two_process_ddp_equals_one_process_with_the_same_global_batch(ddp_runs, reference):
    run = ddp_runs / "ddp"
    _assert_same_run(run, reference)
    assert reference[0][0] != reference[0][1]  # a real curve, not a constant
    # Rank 0 alone wrote: one metrics record per step with the global sample count, checkpoints every 2 steps,
    # the data order's global position (16 samples of 6 consumed: epoch 2, position 4).
    records = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in records] == [1, 2, 3, 4] and records[-1]["samples"] == 16
    assert [c.step for c in list_checkpoints(run)] == [2, 4]
    assert latest_checkpoint(run).record["data"] == {"seed": 0, "epoch": 2, "position": 4, "num_items": SIZE}
    assert not [p for p in (run / "checkpoints").iterdir() if p.name.startswith(".tmp")]


def test_a_ddp_run_resumed_in_fresh_models_continues_the_curve(ddp_runs, reference):
    """2 steps, then fresh models on both ranks resume from the step-2 checkpoint (every rank reads it, the
    ranks' agreement on the step is checked) and go on to 4: the one-process curve and weights."""
    _assert_same_run(ddp_runs / "resumed", reference)


@pytest.mark.slow
def test_fsdp_two_processes_equal_ddp_and_one_process(tmp_path, ddp_runs, reference):
    """FSDP2 (fully_shard per DiT block and the root; parameters and AdamW moments sharded over the 2 gloo
    processes) trains to DDP's losses and weights; its checkpoints hold the gathered whole tensors, and a resume
    re-shards the optimizer state."""
    _torchrun(tmp_path, f"fsdp:fsdp:{STEPS}", f"resumed:fsdp:2,{STEPS}")
    _assert_same_run(tmp_path / "fsdp", reference)
    _assert_same_run(tmp_path / "resumed", reference)
    assert _losses(tmp_path / "fsdp") == pytest.approx(_losses(ddp_runs / "ddp"), rel=1e-5, abs=1e-6)
    opt, _ = load_safetensors(latest_checkpoint(tmp_path / "fsdp").path / "optimizer.safetensors")
    ddp_opt, _ = load_safetensors(latest_checkpoint(ddp_runs / "ddp").path / "optimizer.safetensors")
    assert set(opt) == set(ddp_opt)
    for key in opt:
        if key.startswith("state."):
            assert opt[key].shape == ddp_opt[key].shape, key  # whole moments, not one rank's shard


# ------------------------------------------------------------------------------------------ in-process units
def test_env_world_reads_torchrun_variables_and_names_a_bad_one():
    assert env_world({}) == (0, 1, 0)
    assert env_world({"RANK": "3", "WORLD_SIZE": "4", "LOCAL_RANK": "1"}) == (3, 4, 1)
    with pytest.raises(ValueError, match="RANK=4: outside"):
        env_world({"RANK": "4", "WORLD_SIZE": "4", "LOCAL_RANK": "0"})
    with pytest.raises(ValueError, match="WORLD_SIZE='two'"):
        env_world({"RANK": "0", "WORLD_SIZE": "two"})


def test_split_batch_is_strided_like_the_rank_samplers():
    """Micro-batch j of a process holds local samples j, j + A, ...: with the rank sampler's positions r, r + W,
    ... that is global positions s, s + W*A, ... for shard s = r + W*j, whatever W and A are."""
    config = tiny_model(seed=0).config
    batch = make_batch(config, batch_size=6, seed=1)
    parts = split_batch(batch, 3)
    assert [p["episode_index"].tolist() for p in parts] == [[0, 3], [1, 4], [2, 5]]
    assert parts[1]["instruction"] == [batch["instruction"][1], batch["instruction"][4]]
    torch.testing.assert_close(parts[2]["uwbc"], batch["uwbc"][2::3])
    with pytest.raises(ValueError, match="do not split into 4"):
        split_batch(batch, 4)


def test_shard_generators():
    """Shard 0 draws what the single-process step generator draws; other shards and steps draw otherwise."""
    draws = {(st, sh): torch.rand(4, generator=shard_generator(0, st, sh)) for st in (1, 2) for sh in (0, 1, 2)}
    assert torch.equal(draws[(1, 0)], torch.rand(4, generator=step_generator(0, 1)))
    values = [tuple(v.tolist()) for v in draws.values()]
    assert len(set(values)) == len(values)


def test_single_process_step_is_the_plain_loss_and_backward():
    """Without a process group: no wrapper but LossModule, and one micro-batch's step is model.loss on the
    step generator, backward included (bit for bit)."""
    model = tiny_model(seed=0)
    ctx = DistContext()
    assert not ctx.enabled and ctx.is_main and ctx.agree(5, "x") == 5
    runner = wrap_model(model, ctx, "fsdp")
    assert isinstance(runner, LossModule) and runner.module is model
    with pytest.raises(ValueError, match="train.parallel: unknown 'zero'"):
        wrap_model(model, ctx, "zero")
    batch = make_batch(model.config, batch_size=2, seed=3)
    out = step_loss_and_backward(runner, batch, ctx, seed=0, step=7, accum=1)
    grads = {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}
    model.zero_grad(set_to_none=True)
    loss = model.loss(batch, generator=step_generator(0, 7)).loss
    loss.backward()
    assert out.loss.item() == loss.item()
    for n, p in model.named_parameters():
        if p.grad is not None:
            assert torch.equal(grads[n], p.grad), n
