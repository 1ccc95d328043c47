"""``wbdata train``, ``wbdata predict`` and ``wbdata eval``: the WholeBodyWAM on pinned published versions
(registered in ``wbdata/cli.py``; the model package is imported only when one of them runs).

Errors follow the CLI contract: one ``error:`` line, exit 1 for rejected input (an unpinned name, a changed file,
a missing checkpoint), exit 2 for usage errors.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from wbdata.commands._errors import fail

_DATASET_HELP = "Pinned published version NAME@X.Y.Z (a bare name or a range is refused)."


def parse_episodes(text: str | None) -> list[int] | None:
    """``"0,2,5-7"`` -> [0, 2, 5, 6, 7]; None -> None.

    Raises:
        click.BadParameter: not a list of indices or ranges.
    """
    if text is None:
        return None
    out: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError(part)
                out.extend(range(lo, hi + 1))
            elif part:
                out.append(int(part))
    except ValueError:
        raise click.BadParameter(f"'{text}': expected episode indices like 0,2,5-7", param_hint="'--episodes'")
    if not out or min(out) < 0:
        raise click.BadParameter(f"'{text}': expected episode indices like 0,2,5-7", param_hint="'--episodes'")
    return sorted(set(out))


@contextmanager
def _model_errors() -> Iterator[None]:
    """The model package's configuration and data errors (ValueError, KeyError) as one line, exit 1; toolkit
    errors (WbdataError) pass to the group's handler."""
    from wbdata.errors import WbdataError

    try:
        yield
    except WbdataError:
        raise
    except (ValueError, KeyError, FloatingPointError) as exc:
        fail(" ".join(str(exc).split()) or type(exc).__name__)


def _echo_json(obj: dict[str, Any]) -> None:
    click.echo(json.dumps(obj))


@click.command("train")
@click.option("--dataset", "ref", required=True, help=_DATASET_HELP)
@click.option("--root", type=click.Path(file_okay=False, path_type=Path), required=True, help="Registry root.")
@click.option("--profile", required=True, help="Target controller profile (its mask selects the UWBC fields).")
@click.option("--preset", default="tiny-cpu", show_default=True, help="Model preset (schemas/model/presets.yaml).")
@click.option("--steps", type=click.IntRange(min=1), required=True, help="Total optimizer steps of the run.")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Run directory (checkpoints, metrics.jsonl); resumed when it holds a checkpoint.")  # fmt: skip
@click.option("--episodes", default=None, help="Train on these episodes only (e.g. 0-3,7); default all.")
@click.option("--workers", type=click.IntRange(min=0), default=0, show_default=True, help="DataLoader workers.")
@click.option("--ablation", type=click.Choice(["no-uwbc", "no-casa", "monolithic"]), default=None,
              help="A paper ablation on top of the preset: no-uwbc (the profile's native commands as the WBC "
                   "stream), no-casa (casa_beta 0), monolithic (one action stream).")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="One JSON object per logged step, then a summary object.")
def train(
    ref: str,
    root: Path,
    profile: str,
    preset: str,
    steps: int,
    out_dir: Path,
    episodes: str | None,
    workers: int,
    ablation: str | None,
    as_json: bool,
) -> None:
    """Train a WholeBodyWAM on a pinned published version for one controller profile.

    Every file of the version is hashed against its record before the first step (a changed file refuses the
    run, naming it); the version's content hash goes into every checkpoint. A progress bar goes to stderr.

    \b
    Many GPUs or nodes: the same arguments under torchrun (DDP; FSDP for presets with train.parallel: fsdp):
      torchrun --standalone --nproc_per_node 8 -m wbdata.cli train --dataset NAME@X.Y.Z --root DIR ...
      torchrun --nnodes 2 --node_rank R --nproc_per_node 8 --rdzv_backend c10d --rdzv_endpoint HOST0:29500 \\
        -m wbdata.cli train ...      (RUN on a filesystem every node sees)
    """
    from model.run import ablation_overrides, train_run

    chosen = parse_episodes(episodes)

    def on_log(record: dict[str, Any]) -> None:
        if as_json:
            _echo_json(record)

    with _model_errors():
        result = train_run(
            ref,
            root,
            profile=profile,
            preset=preset,
            steps=steps,
            out=out_dir,
            episodes=chosen,
            num_workers=workers,
            progress=True,
            on_log=on_log,
            overrides=ablation_overrides(ablation) or None,
        )
    summary = {
        "checkpoint": str(result.checkpoint),
        "steps": result.steps,
        "loss_first": result.loss_first,
        "loss_last": result.loss_last,
        "dataset_content_hash": result.dataset_content_hash,
        "metrics": str(result.metrics),
    }
    from model.trainer.distributed import env_world

    if env_world()[0] != 0:  # under torchrun only rank 0 reports (it alone wrote the checkpoint)
        return
    if as_json:
        _echo_json(summary)
    else:
        click.echo(
            f"trained    {result.steps} steps, loss {result.loss_first:.4f} -> {result.loss_last:.4f}\n"
            f"checkpoint {result.checkpoint}\n"
            f"dataset    {ref} content {str(result.dataset_content_hash)[:12]}"
        )


@click.command("predict")
@click.option("--checkpoint", "ckpt", type=click.Path(path_type=Path), required=True,
              help="A run directory (its latest checkpoint) or a checkpoints/step-* directory.")  # fmt: skip
@click.option("--dataset", "ref", required=True, help=_DATASET_HELP)
@click.option("--root", type=click.Path(file_okay=False, path_type=Path), required=True, help="Registry root.")
@click.option("--episode", type=click.IntRange(min=0), required=True, help="Episode index.")
@click.option("--frame", type=click.IntRange(min=0), required=True, help="Conditioning frame in the episode.")
@click.option("--profile", default=None, help="Target controller [default: the checkpoint's].")
@click.option("--sampler", type=click.Choice(["unipc", "euler"]), default=None, help="[default: the preset's]")
@click.option("--sampling-steps", type=click.IntRange(min=1), default=None, help="[default: the preset's (16)]")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the sampler's noise.")
@click.option("--native-out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the prediction as the controller's native commands (export-native's npz).")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print the prediction as one JSON object.")
def predict(
    ckpt: Path,
    ref: str,
    root: Path,
    episode: int,
    frame: int,
    profile: str | None,
    sampler: str | None,
    sampling_steps: int | None,
    seed: int,
    native_out: Path | None,
    as_json: bool,
) -> None:
    """Predict the future chunk at one frame: uwbc (H x 56, physical units, inactive fields 0), mask (56),
    manipulation (H x D), profile."""
    from model.predict import predict_frame, save_native_prediction
    from model.run import load_checkpoint
    from wbdata.commands._errors import check_output_path

    if native_out is not None:
        check_output_path(native_out, "'--native-out'")
    with _model_errors():
        loaded = load_checkpoint(ckpt)
        pred = predict_frame(
            loaded, ref, root, episode, frame, profile=profile, sampler=sampler, steps=sampling_steps, seed=seed
        )
        if native_out is not None:
            save_native_prediction(
                native_out, pred, {"source": {"checkpoint": str(loaded.path), "dataset": ref, "episode": episode,
                                              "frame": frame}},
            )  # fmt: skip
    record = {**pred.as_json(), "checkpoint": str(loaded.path)}
    if native_out is not None:
        record["native_out"] = str(native_out)
    if as_json:
        _echo_json(record)
        return
    h = pred.uwbc.shape[0]
    click.echo(f"profile    {pred.profile} ({int(pred.mask.sum())} active fields), horizon {h} at {pred.fps:g} Hz")
    click.echo(f"checkpoint {loaded.path}")
    active = [i for i in range(pred.mask.shape[0]) if pred.mask[i]]
    click.echo("uwbc (step 0, active slots): " + ", ".join(f"{i}={pred.uwbc[0, i]:.4f}" for i in active))
    click.echo("manipulation (step 0): " + ", ".join(f"{x:.4f}" for x in pred.manipulation[0]))
    if native_out is not None:
        click.echo(f"native     {native_out}")


@click.command("eval")
@click.option("--checkpoint", "ckpt", type=click.Path(path_type=Path), required=True,
              help="A run directory (its latest checkpoint) or a checkpoints/step-* directory.")  # fmt: skip
@click.option("--dataset", "ref", required=True, help=_DATASET_HELP)
@click.option("--root", type=click.Path(file_okay=False, path_type=Path), required=True, help="Registry root.")
@click.option("--episodes", default=None, help="Episodes to evaluate (e.g. 3,4) [default: those not trained on].")
@click.option("--profile", "profiles", multiple=True, help="Profile(s) to evaluate [default: the checkpoint's].")
@click.option("--frame-stride", type=click.IntRange(min=1), default=1, show_default=True,
              help="Evaluate every N-th conditioning frame.")  # fmt: skip
@click.option("--sampler", type=click.Choice(["unipc", "euler"]), default=None, help="[default: the preset's]")
@click.option("--sampling-steps", type=click.IntRange(min=1), default=None, help="[default: the preset's (16)]")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the sampler's noise.")
@click.option("--json", "as_json", is_flag=True, help="Print the report as one JSON object.")
def evaluate(
    ckpt: Path,
    ref: str,
    root: Path,
    episodes: str | None,
    profiles: tuple[str, ...],
    frame_stride: int,
    sampler: str | None,
    sampling_steps: int | None,
    seed: int,
    as_json: bool,
) -> None:
    """Offline evaluation: the error of every active UWBC field in its physical units (MAE, RMSE) on held-out
    episodes, per profile, beside the per-field mean predictor's RMSE."""
    from model.evaluate import evaluate as run_eval
    from model.run import load_checkpoint

    chosen = parse_episodes(episodes)
    with _model_errors():
        loaded = load_checkpoint(ckpt)
        report = run_eval(
            loaded,
            ref,
            root,
            episodes=chosen,
            profiles=list(profiles) or None,
            frame_stride=frame_stride,
            sampler=sampler,
            steps=sampling_steps,
            seed=seed,
        )
    if as_json:
        _echo_json(report)
        return
    held = "held out" if report["held_out"] else "NOT held out (the run trained on them)"
    click.echo(f"checkpoint {report['checkpoint']} (step {report['step']})")
    click.echo(f"dataset    {report['dataset']}, episodes {report['episodes']} ({held}), {report['frames']} frames")
    for profile, rep in report["profiles"].items():
        ratio = rep["rmse_over_mean_predictor"]
        click.echo(f"profile    {profile}: {rep['active_fields']} active fields, mean RMSE / mean-predictor RMSE "
                   f"{'n/a' if ratio is None else f'{ratio:.3f}'}")  # fmt: skip
        click.echo(f"  {'field':<34} {'unit':<6} {'count':>6} {'MAE':>10} {'RMSE':>10} {'mean-pred':>10}")
        for name, f in rep["fields"].items():
            click.echo(
                f"  {name:<34} {f['unit']:<6} {f['count']:>6} {f['mae']:>10.4f} {f['rmse']:>10.4f} "
                f"{f['mean_predictor_rmse']:>10.4f}"
            )
    sys.stdout.flush()
