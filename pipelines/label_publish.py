"""Label a workspace and publish it as one version while the labels are made (``wbdata label-uwbc --ws WS --publish``).

:func:`label_and_publish` runs :func:`wbdata.api.publish` on a generator that drives
:func:`pipelines.label.label_workspace`: as each capture's last segment is labelled, the capture's episodes are
planned with :func:`wbdata.dataset.workspace.capture_episodes` (the planner of ``wbdata publish --ws``) and handed to
the version writer in catalog order. A capture finished ahead of an earlier one waits as its catalog row until the
earlier one is done, so the version is byte-identical to ``label-uwbc --ws`` then ``publish --ws`` whatever order the
tasks complete in, while the writer runs in the driver beside the label workers. Publishing stays atomic: the
version is written in the registry's staging directory and renamed into place only when complete, so an error or a
crash mid-stream leaves no version; the labels recorded so far stay in the catalog and a rerun finds them cached.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from pipelines.label import LabelReport, label_workspace
from wbdata.dataset.episode import EpisodeInput
from wbdata.dataset.published import PublishedVersion
from wbdata.dataset.workspace import capture_episodes, label_artifacts_by_input
from wbdata.workspace import Workspace
from wbdata.workspace.catalog import ArtifactRow, CaptureRow


class LabelsByInput(Mapping[str, list[ArtifactRow]]):
    """:func:`wbdata.dataset.workspace.label_artifacts_by_input` read from the catalog when asked, holding nothing:
    the planner consults it only for a segment whose current labels are not of its motion, so a stream of N
    episodes does not keep N label rows."""

    def __init__(self, catalog: Any):
        self.catalog = catalog

    def _index(self) -> dict[str, list[ArtifactRow]]:
        return label_artifacts_by_input(self.catalog)

    def __getitem__(self, sha256: str) -> list[ArtifactRow]:
        return self._index()[sha256]

    def __iter__(self) -> Iterator[str]:
        return iter(self._index())

    def __len__(self) -> int:
        return len(self._index())


def stream_episodes(
    ws: Workspace,
    reports: Iterator[LabelReport],
    skipped: list[dict[str, Any]],
    on_report: Callable[[LabelReport], None] | None = None,
) -> Generator[EpisodeInput, None, None]:
    """The workspace's labelled episodes in catalog order (as :func:`plan_workspace_episodes` plans them), each
    loaded once every capture up to its own has its label report from ``reports``; the segments not published are
    appended to ``skipped`` (``{"episode_id", "reason"}``). ``on_report`` sees every report as it arrives."""
    with ws.catalog() as catalog:
        labels_by_input = LabelsByInput(catalog)
        order: list[CaptureRow] = []  # the captures, read once the label run holds the workspace
        ready: set[str] = set()  # captures whose report is in (or that get none: no segment), not yet handed on
        position = 0

        def release(final: bool) -> Iterator[EpisodeInput]:
            """Hand on the captures at the head of ``order`` that are ready (every one when ``final``)."""
            nonlocal position
            while position < len(order) and (final or order[position].capture_id in ready):
                capture = order[position]
                ready.discard(capture.capture_id)
                position += 1
                found, missed = capture_episodes(ws, catalog, capture, labels_by_input)
                skipped.extend(missed)
                for source in found:
                    yield source.load()

        def start() -> None:
            if not order:
                order.extend(catalog.captures())
                ready.update(c.capture_id for c in order if not c.num_segments)

        for report in reports:
            start()
            if on_report is not None:
                on_report(report)
            ready.add(report.capture_id)
            yield from release(final=False)
        start()
        yield from release(final=True)


def label_and_publish(
    ws: Workspace,
    profile_names: Sequence[str],
    *,
    name: str,
    version: str,
    root: str | Path,
    selection: Mapping[str, Any] | None = None,
    jobs: int | None = None,
    gate: bool = False,
    gate_params: Any = None,
    hand_model: str | None = None,
    fps: float | str | None = None,
    progress: Any = None,
    executor: Any = None,
    on_report: Callable[[LabelReport], None] | None = None,
    retarget: bool = False,
    retarget_config: Any = None,
    on_retarget: Callable[[Any], None] | None = None,
    **publish_options: Any,
) -> tuple[PublishedVersion, list[dict[str, Any]]]:
    """Label every robot-motion segment of ``ws`` (as :func:`label_workspace` with these label options) and publish
    its labelled episodes as ``name@version`` under ``root`` while the labels are made (as ``wbdata publish --ws``
    with ``publish_options``: parent, target_profile, action_profile, description, ...). Returns the version and
    the segments skipped.

    ``selection``: the dataset lineage's selection record (default ``{"workspace": ws.root, "select": []}``; its
    ``skipped`` count is added at the end). ``on_report`` sees each capture's label report as it arrives. With
    ``retarget``, the human captures are retargeted in the same stream (``retarget_config``, ``on_retarget``: as
    :func:`label_workspace`), so the version is the one ``retarget --ws``, ``label-uwbc --ws`` and ``publish --ws``
    write one after the other, with publishing overlapping the retarget too.

    Raises:
        VersionExistsError, RegistryError: before anything is labelled. DatasetError: an episode cannot be written,
        or none was labelled (no version becomes visible; the labels made so far stay recorded).
    """
    from wbdata import api

    skipped: list[dict[str, Any]] = []
    base = dict(selection) if selection is not None else {"workspace": str(ws.root), "select": []}
    reports = label_workspace(
        ws,
        profile_names,
        jobs=jobs,
        gate=gate,
        gate_params=gate_params,
        hand_model=hand_model,
        fps=fps,
        progress=progress,
        executor=executor,
        retarget=retarget,
        retarget_config=retarget_config,
        on_retarget=on_retarget,
    )
    episodes = stream_episodes(ws, reports, skipped, on_report)
    try:
        published = api.publish(
            episodes,
            name=name,
            version=version,
            root=root,
            dataset_lineage=lambda: {"selection": {**base, "skipped": len(skipped)}},
            **publish_options,
        )
    finally:  # a publish that failed mid-stream stops the label run now (its workspace lock released)
        episodes.close()
        reports.close()
    return published, skipped
