"""Versioned LeRobot datasets: episodes (RobotMotion + UWBC labels) -> a LeRobot v3.0 dataset, published as an
immutable, content-hashed version with lineage and a data card.

The dataset API (re-exported here): :func:`open_version` (a pinned published version), :class:`PublishedVersion`
and :class:`LeRobotReader` (its frames, statistics and per-profile UWBC vectors). The modules, one concept each:

Episodes       ``episode``        EpisodeInput (a RobotMotion and its wbdata.labels.Labels), label-file reading
               ``workspace``      the labelled episodes of a wbdata workspace
Columns        ``feature_spec``   the feature spec contract (schemas/dataset/lerobot_g1.yaml)
               ``sources``        the per-frame arrays of an episode and the names of their components
               ``columns``        the dataset schema fixed by the first episode; an episode's columns
               ``modality``       meta/modality.json
Statistics     ``normalization``  the normalisation contract (schemas/dataset/normalization.yaml), column plans
               ``stats``          per-episode and dataset statistics, streamed
               ``video_stats``    lerobot's image statistics of the camera videos
LeRobot files  ``metadata``       the layout, info.json, tasks and episodes parquet, meta/uwbc.json's slot table
               ``arrow``          Arrow schema and columns, the rolling parquet writer
               ``video``          the camera video features (decode, resample, encode, roll over)
               ``writer``         the streaming writer; ``summary`` its bounded facts
               ``reader``         the pyarrow reader; ``uwbc_view`` a profile's UWBC vector
Versions       ``refs``           NAME@X.Y.Z, name/version rules, Hub tags
               ``published``      a published version, its integrity check and content hash
               ``registry``       the registry layout and lock, list and open versions
               ``publishing``     atomic publish; ``diff`` two versions; ``hub`` push to the Hub
               ``cards``          the Markdown data card
"""

from wbdata.dataset.published import PublishedVersion
from wbdata.dataset.reader import LeRobotReader
from wbdata.dataset.registry import open_version

__all__ = ["LeRobotReader", "PublishedVersion", "open_version"]
