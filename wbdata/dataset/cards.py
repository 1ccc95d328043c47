"""The Markdown data card of a published version, rendered from a template (``data_cards/TEMPLATE.md``).

The template is plain Markdown with ``{{placeholder}}`` fields (``PLACEHOLDERS``); every field is computed from the
version record, the writer's :class:`~wbdata.dataset.summary.DatasetSummary` and the written metadata, so a card
states only what the dataset holds: sources and licences, counts and hours, tasks, features, per-profile masks, the
label spec version, the retarget quality summary, per-slot statistics and the known issues. The card is written as
the version's ``README.md`` (the Hub dataset card, with its YAML front matter) and optionally into a cards directory.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterator, Mapping, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pyarrow.parquet as pq
import pydantic

from wbdata.dataset.errors import DatasetError
from wbdata.dataset.metadata import UWBC_PATH
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.summary import DatasetSummary
from wbdata.schema import Contract, load_contract

TEMPLATE_ENV = "WBDATA_CARD_TEMPLATE"
LICENCES_FILE = "dataset/source_licences.yaml"
LICENCES_KIND = "wbdata.source_licences"
UNKNOWN = "unknown"
PLACEHOLDERS = (
    "front_matter",
    "ref",
    "description",
    "hub_tag",
    "parent",
    "content_hash",
    "created_utc",
    "codebase_version",
    "overview_table",
    "sources_table",
    "tasks_table",
    "features_table",
    "label_spec",
    "masks_table",
    "quality_table",
    "stats_table",
    "known_issues",
    "loading",
    "lineage",
    "gate_distribution",
    "videos",
    "training",
)
#: The lerobot release the card's training command is written for (tests/dataset/test_lerobot_train.py runs it).
LEROBOT_RELEASE = "0.6.1"
#: Stands for the registry directory in the card's commands (the version is REGISTRY_ROOT/NAME/X.Y.Z).
REGISTRY_ROOT = "REGISTRY_ROOT"
_FIELD = re.compile(r"\{\{\s*([a-z_]+)\s*\}\}")
#: Rows of the task table before the rest are summed into one line.
MAX_TASK_ROWS = 30


def default_template() -> Path:
    """``$WBDATA_CARD_TEMPLATE``, else ``data_cards/TEMPLATE.md`` of the repository this package runs from."""
    env = os.environ.get(TEMPLATE_ENV)
    return Path(env) if env else Path(__file__).resolve().parents[2] / "data_cards" / "TEMPLATE.md"


class SourceLicence(Contract):
    """The licence of one capture format's sources (``schemas/dataset/source_licences.yaml``).

    Attributes:
        licence: the licence as the card states it (``unknown`` where the data owner sets it).
        hub_license: the Hugging Face Hub license id (None: none applies to every source of the format).
        note: where the terms come from.
    """

    licence: Annotated[str, pydantic.StringConstraints(min_length=1)]
    hub_license: str | None
    note: str


class SourceLicences(Contract):
    formats: dict[str, SourceLicence]


#: A format the licences file does not list.
UNLISTED = SourceLicence(licence=UNKNOWN, hub_license=None, note="format not in schemas/dataset/source_licences.yaml")


@lru_cache(maxsize=1)
def source_licences() -> dict[str, SourceLicence]:
    """format -> its :class:`SourceLicence` (``schemas/dataset/source_licences.yaml``, validated)."""
    return load_contract(SourceLicences, LICENCES_FILE, kind=LICENCES_KIND).formats


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def cell(v: Any) -> str:
        return str(v).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _licences(summary: DatasetSummary) -> list[tuple[str, int, int, str, str]]:
    """(format, episodes, frames, licence, note) rows; an episode's own licence wins over the format default."""
    known = source_licences()
    rows = []
    for fmt, src in sorted(summary.sources.items()):
        default = known.get(fmt, UNLISTED)
        for licence, count in sorted(src["licences"].items()):
            text = licence or default.licence
            note = "recorded per capture" if licence else default.note
            frames = src["frames"] if len(src["licences"]) == 1 else "-"
            rows.append((fmt, count, frames, text, note))
    return rows


def _front_matter(licence_rows: list[tuple]) -> str:
    """The Hub card's YAML header; ``license`` is a Hub id only when every source maps to the same one."""
    known = source_licences()
    hub_ids = {
        None if note == "recorded per capture" else known.get(fmt, UNLISTED).hub_license
        for fmt, _, _, _, note in licence_rows
    }
    license_id = next(iter(hub_ids)) if len(hub_ids) == 1 and None not in hub_ids else "other"
    return "\n".join(
        [
            "---",
            f"license: {license_id}",
            "task_categories:",
            "- robotics",
            "tags:",
            "- LeRobot",
            "- unitree_g1",
            "- humanoid",
            "- whole-body-control",
            "configs:",
            "- config_name: default",
            "  data_files: data/*/*.parquet",
            "---",
        ]
    )


def _known_issues(
    summary: DatasetSummary, reader: LeRobotReader, licence_rows: list[tuple], extra: Sequence[str]
) -> str:
    issues = list(extra)
    if summary.episodes_without_task:
        issues.append(
            f"{summary.episodes_without_task} of {summary.episodes} episodes have no recorded "
            "instruction (they carry the feature spec's default task)"
        )
    unknown = sum(r[1] for r in licence_rows if r[3] == UNKNOWN)
    if unknown:
        issues.append(f"{unknown} episodes have no known licence: record it in their capture lineage before release")
    q = summary.quality
    flagged = {v: n for v, n in q["verdicts"].items() if v != "ok"}
    if flagged:
        issues.append("retarget quality: " + ", ".join(f"{n} episodes '{v}'" for v, n in sorted(flagged.items())))
    if q["not_retargeted"]:
        issues.append(
            f"{q['not_retargeted']} episodes carry no retarget quality report (robot-motion captures "
            "or motions retargeted outside wbdata)"
        )
    for profile, info in summary.profiles.items():
        partial = [name for name, n in info["episodes_providing"].items() if n < summary.episodes]
        if partial:
            issues.append(
                f"profile {profile}: {len(partial)} slots are provided by only some episodes and are masked "
                f"for the whole dataset ({', '.join(partial[:6])}{', ...' if len(partial) > 6 else ''})"
            )
    if "label.gate_g_arm" not in reader.features:
        issues.append(
            "no coordination-gate parts (labels made without a gate map): label.gate is 0 and "
            "label.gate_valid False where the gate was not computed"
        )
    videos = {k: ft.get("info", {}) for k, ft in reader.features.items() if ft["dtype"] == "video"}
    recorded = [k for k, info in videos.items() if "recorded" in info.get("source", "recorded")]
    rendered = [k for k, info in videos.items() if "rendered" in info.get("source", "")]
    if recorded:
        issues.append(
            f"recorded video ({', '.join(recorded)}): h264 re-encodes of the capture's camera video, each frame the "
            "source frame nearest in time (no interpolation; lossy)"
        )
    if rendered:
        render = videos[rendered[0]].get("render", {})
        issues.append(
            f"rendered video ({', '.join(rendered)}; meta/info.json features[key].info.source says which episodes): "
            "what the robot's cameras would see along the motion, rendered with MuJoCo (rig "
            f"{render.get('rig_name', '?')}, scene {render.get('scene_name', '?')}, "
            f"{render.get('width', '?')}x{render.get('height', '?')} px, "
            f"{'official meshes' if render.get('robot_meshes') else 'embedded primitive geometry'}): synthetic "
            "images of the robot's own body and the scene's props, not of the capture's surroundings"
        )
    if not videos:
        issues.append("no video: the dataset holds joint, root and label streams only")
    issues.append(
        "stats.json quantiles (q01..q99) are count-weighted means of per-episode quantiles (LeRobot's "
        "aggregation), not pooled quantiles"
    )
    return "\n".join(f"- {i}" for i in issues)


def _tags_cell(tags: Mapping[str, int]) -> str:
    """``pick (3), kitchen (1)``: the task's tags by episodes, most first; ``-`` without."""
    return ", ".join(f"{t} ({n})" for t, n in sorted(tags.items(), key=lambda kv: (-kv[1], kv[0]))) or "-"


def _stats_table(reader: LeRobotReader) -> str:
    if "action.uwbc" not in reader.stats:
        return "(no action.uwbc)"
    uwbc = reader.meta_json(UWBC_PATH)
    st = reader.stats["action.uwbc"]
    valid = reader.stats.get("label.uwbc_valid", {}).get("mean")
    units = uwbc.get("slot_units") or [""] * uwbc["dim"]
    comps = ((uwbc.get("normalization") or {}).get("features", {}).get("action.uwbc") or {}).get("components")
    rows = []
    for i, name in enumerate(uwbc["slot_names"]):
        row = [
            i,
            name,
            units[i],
            _fmt(st["mean"][i]),
            _fmt(st["std"][i]),
            _fmt(st["min"][i]),
            _fmt(st["max"][i]),
            "-" if valid is None else f"{100 * valid[i]:.1f}%",
        ]
        if comps:  # binary / categorical / never valid: identity stats in stats.json, frames per code here
            c = comps[i]
            codes = ", ".join(f"{k}: {n}" for k, n in c.get("code_counts", {}).items())
            row.append("yes" if c["normalize"] else f"no ({c['type']}{'; ' + codes if codes else ''})")
        rows.append(row)
    header = ["slot", "name", "unit", "mean", "std", "min", "max", "valid frames"]
    return _table(header + (["normalise (frames per code)"] if comps else []), rows)


def gate_distribution_text(reader: LeRobotReader) -> str:
    """The coordination gate's distribution over the dataset's frames with a task direction (``label.gate_valid``
    and a capability ``label.gate_c_arm_m_s`` > 0 on either arm: c >= lambda > 0 where defined, 0-filled where
    not), as one line; "not computed" without the gate's parts. Read one row group at a time, the quantiles exact
    (:func:`wbdata.dataset.quantiles.streamed_quantiles`): memory does not grow with the dataset."""
    if "label.gate_c_arm_m_s" not in reader.features:
        return "not computed"
    from wbdata.dataset.arrow import column_to_numpy
    from wbdata.dataset.quantiles import streamed_quantiles
    from wbdata.uwbc.gate import DISTRIBUTION_QUANTILES, format_gate_distribution, gate_distribution

    columns = ["label.gate", "label.gate_valid", "label.gate_c_arm_m_s"]

    def gates() -> Iterator[np.ndarray]:
        """g (float64) of the frames counted, one row group at a time (memory flat in the dataset's size)."""
        for path in reader.data_files():
            pf = pq.ParquetFile(path)
            for group in range(pf.num_row_groups):
                t = pf.read_row_group(group, columns=columns)
                g, valid, c_arm = (column_to_numpy(t.column(name)) for name in columns)
                g = np.asarray(g, dtype=np.float64)
                yield g[valid.astype(bool) & (c_arm > 0).any(axis=1) & np.isfinite(g)]

    count = zero = above_half = 0
    total, lo, hi = 0.0, np.inf, -np.inf
    for g in gates():
        if len(g):
            count += len(g)
            zero += int(np.count_nonzero(g == 0.0))
            above_half += int(np.count_nonzero(g > 0.5))
            total += float(g.sum())
            lo, hi = min(lo, float(g.min())), max(hi, float(g.max()))
    if not count:
        return format_gate_distribution(gate_distribution(np.zeros(0), np.zeros(0, bool)))
    q = streamed_quantiles(gates, DISTRIBUTION_QUANTILES, count, lo, hi)
    summary = {
        "frames": count,
        "fraction_zero": zero / count,
        "fraction_above_half": above_half / count,
        "mean": total / count,
        "quantiles": {f"q{round(100 * p)}": float(v) for p, v in zip(DISTRIBUTION_QUANTILES, q)},
    }
    return format_gate_distribution(summary)


def train_command(record: Mapping[str, Any], policy: str = "act") -> list[str]:
    """The ``lerobot-train`` command (argv) that trains a stock LeRobot policy on the version: its ``action``, its
    ``observation.*`` and cameras as they are; video decoded with PyAV (torchcodec needs a system FFmpeg)."""
    name, version = record["name"], record["version"]
    return [
        "lerobot-train",
        f"--dataset.repo_id={name}",
        f"--dataset.root={REGISTRY_ROOT}/{name}/{version}",
        "--dataset.video_backend=pyav",
        f"--policy.type={policy}",
        "--policy.push_to_hub=false",
        f"--output_dir=outputs/train/{name}-{version}-{policy}",
    ]


def _training(record: Mapping[str, Any], reader: LeRobotReader) -> str:
    """The "how to train" section: the exact lerobot-train command and how ``action`` is laid out and masked."""
    uwbc = reader.meta_json(UWBC_PATH)
    action = uwbc.get("action") or {}
    features = reader.features
    if "action" not in features:
        return "(this version has no `action` feature: it was published before stock-policy support)"
    names = features["action"]["names"]
    m = int(action.get("manipulation_columns", 0))
    profile = action.get("profile")
    slots = "every UWBC slot" if profile is None else f"the {len(names) - m} UWBC slots controller `{profile}` consumes"
    valid = reader.stats.get("label.action_valid", {}).get("mean")
    never = [names[i] for i, v in enumerate(valid or []) if v == 0]
    cameras = [k for k, ft in features.items() if ft.get("dtype") == "video"]
    command = " \\\n  ".join(train_command(record))
    lines = [
        f"LeRobot's policies read `action` ({len(names)} columns: the {m} manipulation columns, then {slots}; "
        "names in `meta/info.json`, groups in `meta/modality.json`, layout in `meta/uwbc.json` `action`) and take "
        f"`observation.*` and the cameras ({', '.join(f'`{c}`' for c in cameras) or 'none'}) as inputs. With "
        f"lerobot {LEROBOT_RELEASE} (`pip install 'lerobot[dataset,training]=={LEROBOT_RELEASE}'`, and "
        "`lerobot[diffusion]` for `--policy.type=diffusion`), with `REGISTRY_ROOT` the registry directory:",
        "",
        "```bash",
        command,
        "```",
        "",
        "- `--policy.type=diffusion` trains a Diffusion Policy with the same command.",
        "- Masked columns: `action` is 0 wherever `label.action_valid` is False (an untracked frame, a slot the "
        "motion cannot provide there, a residual no labelled profile consumes, an unassigned slot). Stock ACT / "
        "Diffusion losses have no per-column mask, so they "
        "learn those 0s as targets; binary and categorical residual slots carry identity statistics (not "
        "normalised). To train one controller, publish with `--action-profile PROFILE`: `action` then holds only "
        "the slots it consumes."
        + (
            f" Never valid in this version (0 throughout): {', '.join(f'`{n}`' for n in never[:12])}"
            + (", ..." if len(never) > 12 else "")
            + "."
            if never
            else ""
        ),
        "- `action.uwbc` (all 56 slots, the target profile's residuals) and `action.manipulation` stay for "
        "`wbdata train`. LeRobot types every key starting with `action` as an action, so a checkpoint's "
        "`output_features` lists them too; they are inert there: policies take their target from "
        "`PreTrainedConfig.action_feature`, the feature named exactly `action`.",
    ]
    if not cameras:
        lines.append(
            "- This version has no camera: ACT, Diffusion and the VLA policies need a camera or "
            "`observation.environment_state` among their inputs; publish it with `wbdata publish ... "
            "--render-cameras head,left_wrist,right_wrist` for rendered robot views."
        )
    return "\n".join(lines)


def card_fields(
    record: Mapping[str, Any], summary: DatasetSummary, reader: LeRobotReader, known_issues: Sequence[str] = ()
) -> dict[str, str]:
    """The value of every placeholder (``PLACEHOLDERS``)."""
    uwbc = reader.meta_json(UWBC_PATH)
    licence_rows = _licences(summary)
    ref = record["ref"]
    overview = _table(
        ["", ""],
        [
            ("episodes", summary.episodes),
            ("frames", summary.frames),
            ("hours", f"{summary.duration_s / 3600:.3f} ({summary.duration_s:.1f} s)"),
            ("fps", summary.fps),
            ("robot_type", summary.robot_type),
            ("hand model", summary.hand_model or "none"),
            ("tasks", len(summary.tasks)),
            ("data files", len(summary.data_files)),
        ],
    )
    tasks = sorted(summary.tasks.items(), key=lambda kv: (-kv[1], kv[0]))
    task_rows = [(t, n, _tags_cell(summary.task_tags.get(t, {}))) for t, n in tasks[:MAX_TASK_ROWS]]
    if len(tasks) > MAX_TASK_ROWS:
        task_rows.append((f"... {len(tasks) - MAX_TASK_ROWS} more tasks", sum(n for _, n in tasks[MAX_TASK_ROWS:]), ""))
    features = []
    for key, ft in reader.features.items():
        info = ft.get("info") or {}
        features.append(
            (
                key,
                ft["dtype"],
                ft["shape"],
                info.get("unit", ""),
                info.get("frame", ""),
                info.get("meaning", "LeRobot index column"),
            )
        )
    masks = [
        (p, len(info["active_slots"]), ", ".join(info["active_slots"]) or "(none)")
        for p, info in summary.profiles.items()
    ]
    gate = uwbc.get("gate")
    rates = sorted(
        {
            float(v["control_rate_hz"])
            for v in (uwbc.get("profile_versions") or {}).values()
            if isinstance(v, dict) and "control_rate_hz" in v
        }
    )
    rate_text = (
        f"the controllers' command rate ({', '.join(f'{r:g}' for r in rates)} Hz)"
        if rates == [summary.fps]
        else f"controller command rates {', '.join(f'{r:g}' for r in rates) or 'unknown'} Hz"
    )
    target = uwbc.get("target_profile")
    label_spec = "\n".join(
        [
            f"- slot table: `{uwbc.get('spec')}` revision {uwbc.get('spec_revision', 1)} (sha256 "
            f"`{uwbc.get('spec_hash')}`), {uwbc['dim']} slots in `action.uwbc`, validity in `label.uwbc_valid`; slot "
            "names, units, frames, residual codes and per-slot normalisation in `meta/uwbc.json` "
            f"(`{uwbc.get('format')}`, dataset schema `{uwbc.get('dataset_schema', 'wbdata.dataset_features/1')}`)",
            f"- labels at {summary.fps} Hz; {rate_text}",
            (
                f"- `action.uwbc`'s residual slots carry the derivation of the target profile `{target}`; every profile's "
                "own in `label.uwbc_residuals` (`reader.uwbc_for_profile(PROFILE, EPISODE)` assembles a controller's "
                "vector and mask)"
            )
            if target
            else f"- residual slots carry the derivation of: {json.dumps(uwbc.get('residual_source'))}",
            f"- label settings shared by all episodes: {json.dumps(uwbc.get('labels', {}))}",
            f"- coordination gate: {'parameters in meta/uwbc.json gate' if gate else 'not computed'}",
        ]
    )
    q = summary.quality
    quality_rows = [(f"verdict {v}", n) for v, n in sorted(q["verdicts"].items())]
    quality_rows.append(("no quality report", q["not_retargeted"]))
    metric_rows = [(name, _fmt(m["mean"]), _fmt(m["max"]), m["episodes"]) for name, m in sorted(q["metrics"].items())]
    quality = _table(["episodes", "count"], quality_rows)
    if metric_rows:
        quality += "\n\n" + _table(["metric", "mean over episodes", "max", "episodes"], metric_rows)
    loading = "\n".join(
        [
            "```python",
            "from wbdata.dataset import open_version",
            f'path = open_version("{ref}", REGISTRY_ROOT).path',
            "from lerobot.datasets.lerobot_dataset import LeRobotDataset  # lerobot 0.6.1",
            f'ds = LeRobotDataset("{record["name"]}", root=path)',
            f'# from the Hub: LeRobotDataset(REPO_ID, revision="{record["hub_tag"]}")',
            "# one controller's UWBC target, validity and mask for episode 0:",
            f'values, valid, mask = open_version("{ref}", REGISTRY_ROOT).reader().uwbc_for_profile('
            f'"{target or "PROFILE"}", 0)',
            "```",
        ]
    )
    lineage_json = summary.lineage
    lineage = "\n".join(
        [
            f"- code: `{json.dumps(lineage_json.get('code_version'))}`",
            f"- robot model hash: `{lineage_json.get('robot_model_hash')}`",
            f"- feature spec: `{record['feature_spec']['name']}` (sha256 `{record['feature_spec']['content_hash']}`)",
            "- per-episode provenance (raw capture hashes, artifact keys, configs): `meta/lineage.json`",
        ]
    )
    return {
        "front_matter": _front_matter(licence_rows),
        "ref": ref,
        "description": record.get("description") or "Unitree G1 whole-body demonstrations with UWBC labels.",
        "hub_tag": record["hub_tag"],
        "parent": f"`{record['parent']}`" if record.get("parent") else "none",
        "content_hash": record["content_hash"],
        "created_utc": record["created_utc"],
        "codebase_version": reader.info["codebase_version"],
        "overview_table": overview,
        "sources_table": _table(["format", "episodes", "frames", "licence", "note"], licence_rows),
        "tasks_table": _table(["task (instruction)", "episodes", "tags (episodes)"], task_rows),
        "features_table": _table(["key", "dtype", "shape", "unit", "frame", "meaning"], features),
        "label_spec": label_spec,
        "masks_table": _table(["profile", "active slots", "slots"], masks),
        "quality_table": quality,
        "stats_table": _stats_table(reader),
        "known_issues": _known_issues(summary, reader, licence_rows, known_issues),
        "loading": loading,
        "lineage": lineage,
        "gate_distribution": gate_distribution_text(reader),
        "videos": ", ".join(
            f"`{k}` ({ft.get('info', {}).get('video.codec', 'video')}, {ft.get('info', {}).get('source', 'recorded')})"
            for k, ft in reader.features.items()
            if ft.get("dtype") == "video"
        )
        or "no video",
        "training": _training(record, reader),
    }


def render_card(
    record: Mapping[str, Any],
    summary: DatasetSummary,
    reader: LeRobotReader,
    *,
    template: str | Path | None = None,
    known_issues: Sequence[str] = (),
) -> str:
    """The card text: the template with every ``{{field}}`` replaced.

    Raises:
        DatasetError: the template is missing or names an unknown field.
    """
    path = Path(template) if template is not None else default_template()
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read the data card template ({exc}); set ${TEMPLATE_ENV}") from None
    unknown = sorted({m for m in _FIELD.findall(text) if m not in PLACEHOLDERS})
    if unknown:
        raise DatasetError(f"{path}: unknown card field {{{{{unknown[0]}}}}} (fields: {', '.join(PLACEHOLDERS)})")
    fields = card_fields(record, summary, reader, known_issues)
    return _FIELD.sub(lambda m: fields[m.group(1)], text)
