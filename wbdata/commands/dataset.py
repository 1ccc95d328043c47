"""``wbdata publish`` and ``wbdata datasets list|show|diff|push``: versioned LeRobot datasets.

Registered on the ``wbdata`` group by ``wbdata/cli.py`` (``cli.add_command(publish)``, ``cli.add_command(datasets)``).

- ``wbdata publish --ws WS --name NAME --version X.Y.Z --root DIR [--profiles P,..] [--target-profile P] [--fps HZ]
  [--select PAT ..] [--json]``:
  every labelled episode of the workspace (robot-motion captures and retargeted segments with a ``label`` artifact).
- ``wbdata publish --episodes DIR --name NAME --version X.Y.Z --root DIR``: explicit files instead, ``<stem>.npz``
  (RobotMotion) + ``<stem>.labels.npz`` (labels) + optional ``<stem>.episode.json`` (task, lineage, quality).
- either with ``--render-cameras head,left_wrist,right_wrist [--render-size WxH]``: the robot's camera views rendered
  along each motion (MuJoCo) as ``observation.images.<camera>``; a recorded video of a camera is kept; with --ws the
  render stage's artifacts (``wbdata render --ws WS``) are reused where they match.

``--json`` prints one object: {"name", "version", "path", "episodes", "frames", "content_hash"} (plus "parent" and
"skipped"). Exit status: 0 success; 1 nothing published (bad input, version exists, registry locked); 2 usage error.
Errors are one line on stderr, never a traceback.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import click

from wbdata.commands._errors import fail, handle_errors
from wbdata.errors import WbdataError

DEFAULT_ROOT = "wbdata-datasets"

root_option = click.option(
    "--root",
    "root",
    type=click.Path(file_okay=False, path_type=Path),
    default=lambda: os.environ.get("WBDATA_DATASETS", DEFAULT_ROOT),
    show_default=f"$WBDATA_DATASETS or ./{DEFAULT_ROOT}",
    help="Dataset registry directory.",
)


def _split(values: tuple[str, ...]) -> list[str]:
    return [v.strip() for value in values for v in value.split(",") if v.strip()]


@click.command("publish")
@click.option(
    "--ws",
    "ws_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Workspace whose labelled episodes to publish.",
)
@click.option(
    "--episodes",
    "episodes_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Directory of explicit episode files (<stem>.npz + <stem>.labels.npz [+ <stem>.episode.json]).",
)
@click.option("--name", required=True, help="Dataset name (letters, digits, _ - .).")
@click.option("--version", "version", required=True, help="New version X.Y.Z (published versions are immutable).")
@root_option
@click.option(
    "--parent",
    default=None,
    help="Parent version (NAME@X.Y.Z or X.Y.Z); 'none' for a first version [default: newest of NAME].",
)
@click.option(
    "--profiles",
    multiple=True,
    help="Controller profiles whose masks to record (comma-separated or repeated) [default: all labelled].",
)
@click.option(
    "--target-profile",
    default=None,
    help="Profile whose residual derivation fills action.uwbc's residual slots [default: the first of the "
    "profiles by name]; every profile's own residuals are in label.uwbc_residuals.",
)
@click.option(
    "--action-profile",
    default=None,
    help="LeRobot's `action` carries only this controller's consumed UWBC slots after the manipulation "
    "stream (names in info.json, slices in meta/modality.json) [default: all 56 slots]; it is the target "
    "profile too.",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Publish labels made at this rate, Hz (label with `wbdata label-uwbc --fps`) [default: the "
    "rate they were labelled at; a dataset has one rate].",
)
@click.option(
    "--select",
    multiple=True,
    help="Only captures whose id starts with / path or episode id matches (glob) PATTERN; repeatable.",
)
@click.option(
    "--render-cameras",
    "render_cameras",
    multiple=True,
    help="Publish these rig cameras' views as observation.images.<camera> (comma-separated or repeated: head, "
    "left_wrist, right_wrist), rendered along each motion where the episode has no recorded video of that camera.",
)
@click.option("--render-size", default=None, metavar="WxH", help="Size of the rendered views, px [default: the rig's].")
@click.option(
    "--render-rig",
    default=None,
    help="Camera rig YAML (absolute, or relative to schemas/) [default: the G1 D435i rig].",
)
@click.option(
    "--render-scene", default=None, help="Scene YAML (absolute, or relative to schemas/) [default: the default scene]."
)
@click.option("--task", default="", help="Task of --episodes episodes whose sidecar names none.")
@click.option("--description", default="", help="Text for the data card.")
@click.option("--known-issue", "known_issues", multiple=True, help="A line for the card's known issues; repeatable.")
@click.option(
    "--cards-dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Also write the card to CARDS_DIR/NAME@X.Y.Z.md (e.g. the repository's data_cards/).",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@handle_errors
def publish(
    ws_dir: Path | None,
    episodes_dir: Path | None,
    name: str,
    version: str,
    root: Path,
    parent: str | None,
    profiles: tuple[str, ...],
    target_profile: str | None,
    action_profile: str | None,
    fps: float | None,
    select: tuple[str, ...],
    render_cameras: tuple[str, ...],
    render_size: str | None,
    render_rig: str | None,
    render_scene: str | None,
    task: str,
    description: str,
    known_issues: tuple[str, ...],
    cards_dir: Path | None,
    as_json: bool,
) -> None:
    """Publish labelled episodes as an immutable LeRobot v3.0 dataset version NAME@X.Y.Z under --root."""
    from wbdata import api
    from wbdata.dataset.episode import episodes_from_dir
    from wbdata.dataset.refs import LATEST
    from wbdata.dataset.registry import publisher_lock

    if (ws_dir is None) == (episodes_dir is None):
        fail("give exactly one of --ws WS or --episodes DIR", 2)
    if episodes_dir is not None and select:
        fail("--select applies to --ws only", 2)
    profile_list = _split(profiles) or None
    cameras = _split(render_cameras)
    if (render_size or render_rig or render_scene) and not cameras:
        fail("--render-size, --render-rig and --render-scene apply with --render-cameras only", 2)
    size = None
    if render_size:
        from wbdata.dataset.rendered import parse_size

        try:
            size = parse_size(render_size)
        except WbdataError as exc:
            fail(f"--render-size: {exc}", 2)
    skipped: list[dict[str, Any]] = []
    render_cache = None
    try:
        with publisher_lock(root):  # first: a second publisher fails before anything is planned or hashed
            if ws_dir is not None:
                from wbdata.dataset.workspace import plan_workspace_episodes
                from wbdata.workspace import Workspace

                workspace = Workspace.open(ws_dir)
                render_cache = workspace if cameras else None
                sources, skipped = plan_workspace_episodes(
                    workspace, profiles=profile_list, fps=fps, select=_split(select)
                )
                if not sources:
                    reasons = "; ".join(f"{s['episode_id']}: {s['reason']}" for s in skipped[:3])
                    fail(f"{ws_dir}: no labelled episode to publish" + (f" ({reasons})" if reasons else ""))

                episode_iter: Iterator[Any] = (source.load() for source in sources)  # one in memory at a time
                selection = {
                    "workspace": str(Path(ws_dir).absolute()),
                    "select": _split(select),
                    "skipped": len(skipped),
                }
            else:
                assert episodes_dir is not None  # exactly one of the two, checked above
                episode_iter = episodes_from_dir(episodes_dir, task=task)
                selection = {"episodes_dir": str(Path(episodes_dir).absolute())}
            parent_arg = LATEST if parent is None else (None if parent.lower() == "none" else parent)
            if cameras:
                from tqdm import tqdm

                total = len(sources) if ws_dir is not None else None
                episode_iter = iter(tqdm(episode_iter, total=total, desc="publish", unit="episode", disable=None))
            published = api.publish(
                episode_iter,
                name=name,
                version=version,
                root=root,
                fps=fps,
                parent=parent_arg,
                profiles=profile_list,
                target_profile=target_profile,
                action_profile=action_profile,
                render_cameras=cameras or None,
                render_size=size,
                render_rig=render_rig,
                render_scene=render_scene,
                render_cache=render_cache,
                description=description,
                known_issues=known_issues,
                cards_dir=cards_dir,
                dataset_lineage={"selection": selection},
            )
    except WbdataError as exc:
        fail(str(exc))
    report_published(published, skipped, as_json)


def report_published(
    published: Any, skipped: list[dict[str, Any]], as_json: bool, write: Callable[[str], None] = click.echo
) -> None:
    """Print a new version as ``publish`` does: one JSON line (``--json``), else its summary (through ``write``,
    e.g. a progress bar's) and the skipped episodes on stderr."""
    out = {**published.summary_line(), "parent": published.parent, "skipped": skipped}
    if as_json:
        click.echo(json.dumps(out))
        return
    write(f"published {published.ref}: {out['episodes']} episodes, {out['frames']} frames -> {published.path}")
    write(
        f"  content {published.content_hash}, parent {published.parent or 'none'}, "
        f"hub tag {published.record['hub_tag']}"
    )
    for s in skipped:
        click.echo(f"  skipped {s['episode_id']}: {s['reason']}", err=True)


@click.group("datasets")
def datasets() -> None:
    """Inspect published dataset versions: list, show, diff; push one to the Hugging Face Hub."""


@datasets.command("list")
@root_option
@click.option("--name", default=None, help="Only this dataset.")
@click.option("--json", "as_json", is_flag=True, help="One JSON object per version.")
@handle_errors
def datasets_list(root: Path, name: str | None, as_json: bool) -> None:
    """List published versions (oldest first per name)."""
    from wbdata.dataset.registry import list_versions

    try:
        versions = list_versions(root, name)
    except WbdataError as exc:
        fail(str(exc))
    if as_json:
        for v in versions:
            click.echo(json.dumps({**v.summary_line(), "parent": v.parent, "created_utc": v.record["created_utc"]}))
        _flag_problems(versions)
        return
    if not versions:
        click.echo(f"no published versions in {root} (publish one with `wbdata publish`)")
        return
    click.echo(f"{'version':<32} {'episodes':>8} {'frames':>9} {'hours':>7}  {'content':<12}  parent")
    for v in versions:
        r = v.record
        click.echo(
            f"{str(v.ref):<32} {r['episodes']:>8} {r['frames']:>9} {r['duration_s'] / 3600:>7.3f}  "
            f"{v.content_hash[:12]}  {v.parent or '-'}" + ("  MODIFIED" if v.problem else "")
        )
    _flag_problems(versions)


def _flag_problems(versions: list) -> None:
    """A version that fails the cheap integrity check: its reason on stderr and exit 1 (the others are listed)."""
    problems = [v.problem for v in versions if v.problem]
    if problems:
        for problem in problems[:-1]:
            click.echo(f"error: {problem}", err=True)
        fail(problems[-1])


@datasets.command("show")
@click.argument("ref")
@root_option
@click.option("--verify", is_flag=True, help="Recompute every file hash against the record.")
@click.option("--json", "as_json", is_flag=True, help="Print the version record as JSON.")
@handle_errors
def datasets_show(ref: str, root: Path, verify: bool, as_json: bool) -> None:
    """Show one version NAME@X.Y.Z: record, counts, tasks, profiles, lineage summary."""
    from wbdata.dataset.registry import open_version

    try:
        version = open_version(ref, root, verify=verify)
    except WbdataError as exc:
        fail(str(exc))
    record = dict(version.record)
    if as_json:
        click.echo(json.dumps({**record, "path": str(version.path), "verified": verify}, indent=1))
        return
    s = record["summary"]
    click.echo(f"{version.ref}  ({version.path})")
    for key in ("parent", "content_hash", "hub_tag", "created_utc", "episodes", "frames", "fps"):
        click.echo(f"  {key:>13}: {record.get(key)}")
    click.echo(f"  {'hours':>13}: {record['duration_s'] / 3600:.3f}")
    click.echo(f"  {'robot_type':>13}: {s['robot_type']} (hand {s['hand_model'] or 'none'})")
    click.echo(f"  {'tasks':>13}: {len(s['tasks'])}")
    for profile, info in s["profiles"].items():
        click.echo(f"  {'profile':>13}: {profile}: {len(info['active_slots'])} active slots")
    if verify:
        click.echo(f"  {'verified':>13}: every file matches its recorded sha256")


@datasets.command("diff")
@click.argument("ref_a")
@click.argument("ref_b")
@root_option
@click.option("--json", "as_json", is_flag=True, help="Print the full diff as JSON.")
@handle_errors
def datasets_diff(ref_a: str, ref_b: str, root: Path, as_json: bool) -> None:
    """What changed from version REF_A to REF_B (episodes, features, tasks, stats, files, lineage)."""
    from wbdata.dataset.diff import diff_versions

    try:
        d = diff_versions(ref_a, ref_b, root)
    except WbdataError as exc:
        fail(str(exc))
    if as_json:
        click.echo(json.dumps(d, indent=1))
        return
    click.echo(f"{d['a']} -> {d['b']}: " + ("same content" if d["same_content"] else "content differs"))
    for key, counts in d["counts"].items():
        click.echo(f"  {key:>9}: {counts['a']} -> {counts['b']}")
    e = d["episodes"]
    click.echo(f"  episodes: +{len(e['added'])} -{len(e['removed'])} ~{len(e['changed'])} ={e['unchanged']}")
    f = d["features"]
    for label, keys in (("added", f["added"]), ("removed", f["removed"]), ("changed", list(f["changed"]))):
        if keys:
            click.echo(f"  features {label}: {', '.join(keys)}")
    for label in ("added", "removed"):
        if d["tasks"][label]:
            click.echo(f"  tasks {label}: {len(d['tasks'][label])}")
    for key, info in d["info"].items():
        click.echo(f"  {key}: {info['a']} -> {info['b']}")
    for key, info in d["lineage"].items():
        click.echo(f"  lineage {key}: {json.dumps(info['a'])} -> {json.dumps(info['b'])}")


@datasets.command("push")
@click.argument("ref")
@root_option
@click.option("--repo-id", required=True, help="Hugging Face dataset repo (user/name).")
@click.option("--private", is_flag=True, default=None, help="Create the repo private.")
@handle_errors
def datasets_push(ref: str, root: Path, repo_id: str, private: bool | None) -> None:
    """Upload version REF to the Hub and tag it data-X.Y.Z (needs huggingface_hub and a login)."""
    from wbdata.dataset.hub import push_to_hub

    try:
        out = push_to_hub(ref, root, repo_id, private=private)
    except WbdataError as exc:
        fail(str(exc))
    click.echo(f"pushed {out['ref']} to {out['repo_id']} at {out['commit']} (tag {out['tag']})")
