"""``wbdata gate-map``: build (or find in the cache) the coordination gate's manipulability map.

Registered on the ``wbdata`` group by ``wbdata/cli.py`` (``cli.add_command(gate_map)``). Exit status: 0 success,
1 bad parameters or an unusable cache directory (one-line message), 2 usage error.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import click

from wbdata.commands._errors import handle_errors


@click.group("gate-map")
def gate_map() -> None:
    """The coordination gate's voxelised manipulability map (built once per robot model and parameters, cached)."""


@gate_map.command("build")
@click.option(
    "--samples",
    type=click.IntRange(min=1),
    default=None,
    help="Arm configurations sampled per arm [default: schemas/uwbc/gate.yaml map.num_samples].",
)
@click.option(
    "--voxel-size",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Voxel edge, m [default: schemas/uwbc/gate.yaml map.voxel_size_m].",
)
@click.option(
    "--orientation-bins",
    type=click.IntRange(min=1),
    default=None,
    help="Pose-aware voxels: bins of the end-effector axis per position voxel; 1 = position only "
    "[default: schemas/uwbc/gate.yaml map.orientation_bins].",
)
@click.option(
    "--samples-per-voxel",
    type=click.IntRange(min=1),
    default=None,
    help="C^-1 of at most this many samples kept per cell [default: map.samples_per_voxel].",
)
@click.option(
    "--cache-dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Cache root; maps go to CACHE_DIR/gate_maps/ [default: $WBDATA_CACHE or ~/.cache/wbdata].",
)
@click.option("--rebuild", is_flag=True, help="Build and overwrite even when the cache holds the map.")
@click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON object (the map's parameters record, path, timing)."
)
@handle_errors
def build(
    samples: int | None,
    voxel_size: float | None,
    orientation_bins: int | None,
    samples_per_voxel: int | None,
    cache_dir: Path | None,
    rebuild: bool,
    as_json: bool,
) -> None:
    """Build the map of both G1 arms for the given parameters, or report the cached one."""
    from wbdata.uwbc.gate_map import (
        GateParams,
        build_gate_map,
        cache_path,
        load_or_build_gate_map,
    )

    params = GateParams.defaults().with_overrides(
        num_samples=samples,
        voxel_size_m=voxel_size,
        orientation_bins=orientation_bins,
        samples_per_voxel=samples_per_voxel,
    )
    path = cache_path(params, cache_dir)
    started = time.perf_counter()
    if rebuild:
        gate = build_gate_map(params)
        gate.save(path)  # an OSError here is one line, exit 1 (handle_errors)
    else:
        gate = load_or_build_gate_map(params, cache_dir)
    elapsed = time.perf_counter() - started
    cache_hit = gate.loaded_from is not None
    if as_json:
        click.echo(
            json.dumps(
                {
                    **gate.parameters_record(),
                    "path": str(path),
                    "cache_hit": cache_hit,
                    "build_seconds": gate.build_seconds,
                    "elapsed_seconds": elapsed,
                    "map_bytes": gate.nbytes(),
                }
            )
        )
        return
    status = "cache hit" if cache_hit else f"built in {gate.build_seconds:.2f} s"
    click.echo(f"gate map {gate.key[:16]} ({status}): {path}")
    record = gate.parameters_record()
    p = gate.params
    click.echo(
        f"  model {gate.model_hash[:16]}, voxels: {record['voxels']}, voxel {p.voxel_size_m:g} m, "
        f"{p.num_samples} samples per arm, up to {p.samples_per_voxel} kept per cell, "
        f"lambda {p.damping_lambda_m_s:g} m/s, {gate.nbytes() / 1e6:.1f} MB"
    )
    for arm, info in record["arms"].items():
        click.echo(
            f"  {arm:<5} grid {'x'.join(str(v) for v in info['grid_shape'])} from "
            f"{', '.join(f'{v:+.2f}' for v in info['origin_torso_m'])} m (torso frame), "
            f"{info['occupied_voxels']} occupied voxels, {info['kept_samples']} kept samples"
        )
