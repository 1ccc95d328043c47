"""Multi-process training: the process group from the ``torchrun`` environment, the model wrapped in DDP or FSDP2,
the batch split into shards whose noise does not depend on how many processes run, rank-0-only writes.

Run it (the ``wbdata train`` arguments are the single-process ones; ``torchrun`` sets RANK, WORLD_SIZE,
LOCAL_RANK, MASTER_ADDR and MASTER_PORT, which :func:`init_distributed` reads)::

    # one machine, 8 GPUs (backend nccl; process r drives cuda:LOCAL_RANK)
    torchrun --standalone --nproc_per_node 8 -m wbdata.cli train --dataset NAME@X.Y.Z --root DIR \\
        --profile PROFILE --preset dreamzero-14b --steps N --out RUN

    # two machines of 8 GPUs: the same command on each, --node_rank 0 and 1, RUN on a shared filesystem
    torchrun --nnodes 2 --node_rank 0 --nproc_per_node 8 --rdzv_backend c10d \\
        --rdzv_endpoint HOST0:29500 -m wbdata.cli train ...

    # CPU (tests, a laptop): gloo, two processes
    torchrun --standalone --nproc_per_node 2 -m wbdata.cli train ... --preset tiny-cpu

(``torchrun --no-python wbdata train ...`` runs the installed script instead of ``-m wbdata.cli``.) The caller
(the ``train`` command) does ``with distributed() as ctx:``, moves the model to ``ctx.device`` and passes
``dist=ctx`` to :func:`model.trainer.train`.

``train.batch_size`` is per process and per micro-batch: the global batch of one optimizer step is
``batch_size * grad_accum_steps * WORLD_SIZE``. ``train.parallel`` picks the wrapper: ``ddp`` (every process
holds the whole model; gradients all-reduced) or ``fsdp`` (FSDP2 ``fully_shard`` on every DiT block and on the
root: parameters, gradients and AdamW moments sharded across processes; the 14B preset needs it).

Equivalence with one process (tests/model/test_distributed.py): the run's samples are a global stream, and one
optimizer step consumes ``S = WORLD_SIZE * grad_accum_steps`` *shards* of ``batch_size`` samples. Shard ``s``
holds the global positions ``p + s + S * i`` (i < batch_size) of the step's samples, which is exactly what rank
``s % WORLD_SIZE``'s sampler yields for its micro-batch ``s // WORLD_SIZE`` (model/data/loader.py: rank r takes
positions r, r + W, ...); its flow times and noise come from :func:`shard_generator` (seed, step, s); its loss is
the shard's mean (model/flow.py) and the step's gradient the mean over the S shards. So W processes with
accumulation A compute the same step as one process with accumulation W * A, up to float summation order.
Rank 0 alone writes checkpoints and metrics; every rank reads the same checkpoint on resume (checked), so RUN
must be on a filesystem all nodes see.
"""

from __future__ import annotations

import datetime
import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import Tensor, nn

ENV_KEYS = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")
PARALLEL_MODES = ("ddp", "fsdp")


@dataclass(frozen=True)
class DistContext:
    """Where this process stands: ``rank`` of ``world_size`` (``local_rank`` on its node), the backend (None for
    a single process without a process group) and the device it trains on."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    backend: str | None = None
    device: torch.device = torch.device("cpu")

    @property
    def enabled(self) -> bool:
        """True when a process group spans more than one process."""
        return self.backend is not None and self.world_size > 1

    @property
    def is_main(self) -> bool:
        """Rank 0: the process that writes checkpoints, metrics and the progress bar."""
        return self.rank == 0

    def barrier(self) -> None:
        if self.enabled:
            dist.barrier()

    def mean(self, values: Tensor) -> Tensor:
        """The mean of ``values`` (any shape, float) over the ranks (itself in one process)."""
        if not self.enabled:
            return values
        out = values.detach().clone().to(self.device if self.backend == "nccl" else "cpu")
        dist.all_reduce(out, op=dist.ReduceOp.SUM)
        return (out / self.world_size).to(values.device)

    def agree(self, value: Any, what: str) -> Any:
        """``value`` as rank 0 has it, after checking every rank has the same (raised on every rank otherwise,
        naming ``what`` and the ranks that differ). ``value`` must be picklable (JSON-like)."""
        if not self.enabled:
            return value
        gathered: list[Any] = [None] * self.world_size
        dist.all_gather_object(gathered, value)
        differ = [r for r, v in enumerate(gathered) if v != gathered[0]]
        if differ:
            raise RuntimeError(
                f"{what}: rank(s) {differ} see {gathered[differ[0]]!r}, rank 0 sees {gathered[0]!r} "
                "(is the run directory on a filesystem every node shares?)"
            )
        return gathered[0]


def env_world(environ: Mapping[str, str] | None = None) -> tuple[int, int, int]:
    """(rank, world_size, local_rank) from the torchrun variables; (0, 1, 0) when WORLD_SIZE is absent. A
    malformed or inconsistent value is a one-line ``ValueError`` naming the variable."""
    env = os.environ if environ is None else environ
    if "WORLD_SIZE" not in env:
        return 0, 1, 0
    values = {}
    for key in ("RANK", "WORLD_SIZE", "LOCAL_RANK"):
        raw = env.get(key, "0")
        try:
            values[key] = int(raw)
        except ValueError:
            raise ValueError(f"environment {key}={raw!r}: expected an integer (set by torchrun)") from None
    rank, world, local = values["RANK"], values["WORLD_SIZE"], values["LOCAL_RANK"]
    if world < 1:
        raise ValueError(f"environment WORLD_SIZE={world}: expected >= 1")
    if not 0 <= rank < world:
        raise ValueError(f"environment RANK={rank}: outside [0, WORLD_SIZE={world})")
    if local < 0:
        raise ValueError(f"environment LOCAL_RANK={local}: expected >= 0")
    return rank, world, local


def init_distributed(device: str | torch.device | None = None, *, timeout_s: float = 1800.0) -> DistContext:
    """The process group of a ``torchrun`` launch (``env://``: RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR,
    MASTER_PORT), or a single-process context when WORLD_SIZE is absent or 1.

    ``device``: None picks ``cuda:LOCAL_RANK`` when CUDA is available, else CPU; the backend is nccl on CUDA and
    gloo on CPU. An already initialised default group is reused (and not destroyed by :func:`teardown`'s caller
    unless it owns it)."""
    rank, world, local = env_world()
    if device is None:
        dev = torch.device(f"cuda:{local}") if torch.cuda.is_available() else torch.device("cpu")
    else:
        dev = torch.device(device)
        if dev.type == "cuda" and dev.index is None:
            dev = torch.device(f"cuda:{local}")
    if world == 1:
        return DistContext(0, 1, 0, None, dev)
    missing = [k for k in ("MASTER_ADDR", "MASTER_PORT") if k not in os.environ]
    if missing:
        raise ValueError(f"environment {missing[0]} is not set (launch with torchrun)")
    backend = "nccl" if dev.type == "cuda" else "gloo"
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    if not dist.is_initialized():
        dist.init_process_group(
            backend,
            init_method="env://",
            rank=rank,
            world_size=world,
            timeout=datetime.timedelta(seconds=timeout_s),
            device_id=dev if dev.type == "cuda" else None,
        )
    elif dist.get_world_size() != world or dist.get_rank() != rank:
        raise RuntimeError(
            f"a process group of rank {dist.get_rank()}/{dist.get_world_size()} exists, env says {rank}/{world}"
        )
    return DistContext(rank, world, local, dist.get_backend(), dev)


def teardown(ctx: DistContext) -> None:
    """Wait for every rank, then destroy the process group (no-op for a single process)."""
    if ctx.enabled and dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()


@contextmanager
def distributed(device: str | torch.device | None = None) -> Iterator[DistContext]:
    """``with distributed() as ctx: train(..., dist=ctx)``: the torchrun process group for the block, destroyed
    after it (also on an exception, without the barrier, so a failing rank does not hang in teardown)."""
    owned = not dist.is_initialized()
    ctx = init_distributed(device)
    try:
        yield ctx
    except BaseException:
        if owned and ctx.enabled and dist.is_initialized():
            dist.destroy_process_group()
        raise
    if owned:
        teardown(ctx)


class LossModule(nn.Module):
    """``forward(batch, generator) = model.loss(batch, generator)``: DDP and FSDP hook ``forward``, while the
    WholeBodyWAM trains through ``loss``; this gives them one to hook. Holds the model as ``module``."""

    def __init__(self, model: nn.Module):
        super().__init__()
        self.module = model

    def forward(self, batch: Mapping[str, Any], generator: torch.Generator | None = None) -> Any:
        loss: Any = self.module.loss  # WholeBodyWAM.loss
        return loss(batch, generator=generator)


def wrap_model(model: nn.Module, ctx: DistContext, parallel: str = "ddp") -> nn.Module:
    """The module a training step calls: ``LossModule(model)``, wrapped in DDP or sharded with FSDP2 across the
    process group (unwrapped in one process). ``model`` keeps its parameters (DDP shares them; FSDP turns them
    into sharded DTensors in place), so build the optimizer from ``model`` after this call.

    FSDP2: ``fully_shard`` on every entry of ``model.blocks`` (the DiT blocks) and on the root, in float32
    parameters with bf16 compute left to the trainer's autocast."""
    if parallel not in PARALLEL_MODES:
        raise ValueError(f"train.parallel: unknown {parallel!r} (known: {', '.join(PARALLEL_MODES)})")
    runner = LossModule(model)
    if not ctx.enabled:
        return runner
    if parallel == "ddp":
        from torch.nn.parallel import DistributedDataParallel as DDP

        ids = [ctx.device.index] if ctx.device.type == "cuda" else None
        # Unused parameters (e.g. the video head of a run without cameras) keep grad None as in one process.
        return DDP(runner, device_ids=ids, find_unused_parameters=True)
    from torch.distributed.fsdp import fully_shard

    for block in getattr(model, "blocks", ()):
        fully_shard(block)
    fully_shard(runner)
    return runner


def no_sync(runner: Any, sync: bool) -> Any:
    """The context of one micro-batch's backward: DDP skips the gradient all-reduce unless ``sync`` (the last
    micro-batch of the step); FSDP2 skips the reduce-scatter likewise; a plain module always syncs."""
    if sync:
        if hasattr(runner, "set_requires_gradient_sync"):
            runner.set_requires_gradient_sync(True)
        return nullcontext()
    if hasattr(runner, "no_sync"):  # DDP
        return runner.no_sync()
    if hasattr(runner, "set_requires_gradient_sync"):  # FSDP2
        runner.set_requires_gradient_sync(False)
    return nullcontext()


def shard_generator(seed: int, step: int, shard: int, device: torch.device | str = "cpu") -> torch.Generator:
    """The generator of shard ``shard`` of optimizer step ``step``: shard 0 is the single-process generator
    (model.trainer.loop.step_generator), the others are offset so no two (step, shard) pairs share a seed."""
    g = torch.Generator(device=device)
    g.manual_seed((int(seed) * 1_000_003 + int(step) + int(shard) * 7_919_000_003) % (2**63 - 1))
    return g


def split_batch(batch: Mapping[str, Any], parts: int) -> list[dict[str, Any]]:
    """A collated batch of ``parts * b`` samples as ``parts`` micro-batches, micro-batch j taking samples j,
    j + parts, ... (the strided split that makes a shard's samples independent of the process count, see the
    module docstring). Tensors are split on dim 0, lists element-wise."""
    if parts == 1:
        return [dict(batch)]
    out: list[dict[str, Any]] = [{} for _ in range(parts)]
    for key, value in batch.items():
        n = len(value)
        if n % parts:
            raise ValueError(f"batch key {key!r}: {n} samples do not split into {parts} micro-batches")
        for j in range(parts):
            out[j][key] = value[j::parts]
    return out


@dataclass(frozen=True)
class StepLoss:
    """A step's loss, mean over its shards on every rank (what rank 0 logs), and the mean stream terms."""

    loss: Tensor
    terms: dict[str, float]


def step_loss_and_backward(
    runner: nn.Module,
    batch: Mapping[str, Any],
    ctx: DistContext,
    *,
    seed: int,
    step: int,
    accum: int,
    autocast=None,
) -> StepLoss:
    """Forward and backward of one optimizer step's local batch (``accum * batch_size`` samples, in the loader's
    order): ``accum`` micro-batches (:func:`split_batch`), shard ``rank + world * j`` with
    :func:`shard_generator`, each loss scaled by 1/accum (DDP/FSDP average over the ranks), gradients synced on
    the last. Raises ``FloatingPointError`` naming the step on a non-finite shard loss."""
    micro = split_batch(batch, accum)
    total = torch.zeros((), dtype=torch.float64)
    terms: dict[str, float] = {}
    for j, part in enumerate(micro):
        shard = ctx.rank + ctx.world_size * j
        with no_sync(runner, j == accum - 1), autocast if autocast is not None else nullcontext():
            out = runner(part, shard_generator(seed, step, shard))  # on CPU: the same draws on every device
        loss = out.loss
        if not torch.isfinite(loss):
            raise FloatingPointError(f"step {step}: loss is {loss.item()} (shard {shard}, terms {out.terms})")
        (loss / accum).backward()
        total += loss.detach().double().cpu()
        for k, v in out.terms.items():
            terms[k] = terms.get(k, 0.0) + float(v)
    names = sorted(terms)
    local = torch.tensor([float(total), *(terms[k] for k in names)], dtype=torch.float64) / accum
    mean = ctx.mean(local)
    return StepLoss(loss=mean[0].float(), terms={k: float(mean[i + 1]) for i, k in enumerate(names)})


def grad_norm_(params: list[Tensor], max_norm: float) -> float:
    """The global gradient norm of ``params`` (all ranks' shards under FSDP), clipped to ``max_norm`` in place
    when ``max_norm > 0`` (torch's ``clip_grad_norm_``; it handles sharded DTensor gradients)."""
    if max_norm > 0:
        norm = torch.nn.utils.clip_grad_norm_(params, max_norm)
        return float(_full(norm))
    norms = [p.grad.norm() for p in params if p.grad is not None]
    norms = [_full(n) for n in norms]
    return float(torch.linalg.vector_norm(torch.stack(norms))) if norms else 0.0


def _full(value: Any) -> Tensor:
    """A DTensor gathered whole (a collective), any other tensor as it is."""
    return value.full_tensor() if _is_dtensor(value) else value


def _is_dtensor(value: Any) -> bool:
    try:
        from torch.distributed.tensor import DTensor
    except ImportError:  # pragma: no cover
        return False
    return isinstance(value, DTensor)


def full_tensors(tensors: Mapping[str, Tensor]) -> dict[str, Tensor]:
    """Sharded DTensors gathered into whole tensors (a collective: every rank calls it, and the keys are visited
    in sorted order so the ranks' gathers pair up whatever order their dicts have); others as they are."""
    return {k: _full(tensors[k]) for k in sorted(tensors)}


class FullStateOptimizer:
    """An optimizer view whose ``state_dict()`` has every sharded (FSDP) state tensor gathered whole, for
    model/trainer/checkpoint.py. Building it is a collective: every rank constructs it, rank 0 saves it."""

    def __init__(self, optimizer: torch.optim.Optimizer):
        sd = optimizer.state_dict()
        self._sd = {
            "state": {i: full_tensors(sd["state"][i]) for i in sorted(sd["state"])},
            "param_groups": sd["param_groups"],
        }

    def state_dict(self) -> dict[str, Any]:
        return self._sd


def shard_optimizer_state(optimizer: torch.optim.Optimizer) -> None:
    """After ``optimizer.load_state_dict`` of whole tensors (a checkpoint): each state tensor of a sharded
    parameter re-distributed like the parameter (a no-op for plain parameters). Every rank holds the whole
    tensor, so each takes its own shard without communication (``src_data_rank=None``; the checkpoint's
    safetensors dicts come in a per-process order, so collectives here could pair up the wrong tensors)."""
    from torch.distributed.tensor import distribute_tensor

    for group in optimizer.param_groups:
        for p in group["params"]:
            if not _is_dtensor(p) or p not in optimizer.state:
                continue
            state = optimizer.state[p]
            for key in sorted(state):
                value = state[key]
                if isinstance(value, Tensor) and not _is_dtensor(value) and value.shape == p.shape:
                    state[key] = distribute_tensor(value.to(p.device), p.device_mesh, p.placements, src_data_rank=None)
