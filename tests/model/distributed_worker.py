"""One rank of the two-process training runs of tests/model/test_distributed.py, launched with torchrun:

    python -m torch.distributed.run --standalone --nproc_per_node 2 tests/model/distributed_worker.py \\
        ROOT BATCH_SIZE ACCUM DATASET_SIZE JOB...

Each JOB ``NAME:PARALLEL:STEPS[,STEPS...]`` trains the tiny-cpu WholeBodyWAM (seed 0) on the synthetic
batch-contract samples through model.trainer.train with the torchrun process group (gloo on CPU) into ROOT/NAME,
once per listed total (a fresh model each time, so ``2,4`` is a run resumed from its step-2 checkpoint in a new
model); rank 0 writes the checkpoints and metrics. One launch runs every job: the imports are paid once."""

from __future__ import annotations

import sys
from pathlib import Path

import torch

torch.set_num_threads(1)  # as tests/model/conftest.py: the reference run in the test process uses one thread

from model.trainer import train  # noqa: E402
from model.trainer.distributed import distributed  # noqa: E402
from tests.model.batches import tiny_model  # noqa: E402
from tests.model.synthetic_dataset import SyntheticSamples  # noqa: E402


def main(argv: list[str]) -> None:
    root, batch_size, accum, size, *jobs = argv
    with distributed("cpu") as ctx:
        assert ctx.world_size == 2 and ctx.backend == "gloo", ctx
        for job in jobs:
            name, parallel, totals = job.split(":")
            for steps in totals.split(","):
                model = tiny_model(
                    seed=0,
                    train={"batch_size": int(batch_size), "grad_accum_steps": int(accum), "checkpoint_every": 2,
                           "parallel": parallel},
                )  # fmt: skip
                data = SyntheticSamples(model.config, size=int(size))
                result = train(model.config, data, model, Path(root) / name, int(steps), dist=ctx)
                print(f"rank {ctx.rank} {name}: steps {result.steps} loss_last {result.loss_last}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
