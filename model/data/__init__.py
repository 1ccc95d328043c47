"""model/data: published dataset versions -> training batches (the batch contract of ``schemas/model/batch.yaml``).

``source``     the one adapter onto wbdata.dataset: pinned open, hash verification, content hash, metadata
``samples``    a sample at conditioning frame t (LeRobot delta_timestamps semantics, is_pad, masks)
``normalize``  normalisation from meta/stats.json (normalisable fields only), checkpointable, invertible
``loader``     the torch Dataset (memory-mapped parquet, column projection), resumable sampler, collate, batches
"""

from model.data.loader import (
    BatchStream,
    ResumableSampler,
    WamDataset,
    check_data_record,
    collate,
    data_record,
    epoch_order,
)
from model.data.normalize import Normalizer
from model.data.samples import (
    BatchSpec,
    delta_timestamps,
    horizon_offsets,
    load_batch_spec,
    video_frame_offsets,
    window,
)
from model.data.source import DatasetSource, open_pinned, parse_pinned

__all__ = [
    "BatchSpec",
    "BatchStream",
    "DatasetSource",
    "Normalizer",
    "ResumableSampler",
    "WamDataset",
    "check_data_record",
    "collate",
    "data_record",
    "delta_timestamps",
    "epoch_order",
    "horizon_offsets",
    "load_batch_spec",
    "open_pinned",
    "parse_pinned",
    "video_frame_offsets",
    "window",
]
