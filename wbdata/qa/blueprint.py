"""The layout of a QA recording (a Rerun blueprint), from the panels of ``schemas/qa/rerun_recording.yaml``.

::

    +------------------------------+----------------------------+
    |                              | panel 1 (time series)      |
    |  3D: robot + human +         | panel 2                    |
    |  retarget targets/errors     | ...                        |
    |                              +----------------------------+
    +------------------------------+ tabs: more time series     |
    | tabs: quality report | masks |                            |
    +------------------------------+----------------------------+

Every time-series view shows its series' entities with their sub-entities (``/<path>/**``), on the recording's
duration timeline (the time panel opens on it). A series without data in a recording (no labels, no targets) leaves its view empty.
"""

from __future__ import annotations

import rerun.blueprint as rrb

from wbdata.qa import entities
from wbdata.qa.config import Panel, QaConfig

#: Shares of the two columns (3D + text | time series) and of the 3D view vs the text tabs.
COLUMN_SHARES = (3.0, 2.0)
SPATIAL_ROW_SHARES = (3.0, 1.0)


def time_series_view(panel: Panel) -> rrb.TimeSeriesView:
    """A time-series view of the panel's series (each entity path with everything under it)."""
    return rrb.TimeSeriesView(name=panel.name, origin="/", contents=[f"/{path}/**" for path in panel.series])


def qa_blueprint(config: QaConfig) -> rrb.Blueprint:
    """The QA blueprint (see the module docstring)."""
    spatial = rrb.Spatial3DView(
        name="robot vs human", origin=entities.ROOT, contents=[f"/{root}/**" for root in entities.SPATIAL_ROOTS]
    )
    texts = rrb.Tabs(
        rrb.TextDocumentView(name="quality", origin=f"/{entities.QUALITY_REPORT}"),
        rrb.TextDocumentView(name="masks", origin=f"/{entities.LABEL_MASKS}"),
    )
    left = rrb.Vertical(spatial, texts, row_shares=list(SPATIAL_ROW_SHARES))
    right_parts: list[rrb.Container | rrb.View] = [time_series_view(p) for p in config.panels]
    if config.tabs:
        right_parts.append(rrb.Tabs(*[time_series_view(p) for p in config.tabs]))
    right = rrb.Vertical(*right_parts)
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=list(COLUMN_SHARES)),
        rrb.TimePanel(state="expanded", timeline=config.timeline),
        collapse_panels=False,
    )
