"""Versioned LeRobot datasets: episodes (RobotMotion + UWBC labels) -> a LeRobot v3.0 dataset, published as an
immutable, content-hashed version with lineage and a data card.

``episode``   EpisodeInput / EpisodeLabels / label-file reading        ``features``  the feature spec (YAML) -> columns
``stats``     LeRobot statistics, streamed                             ``lerobot``   the streaming writer and a reader
``versions``  the registry: publish, list, show, diff, open, push      ``cards``     the Markdown data card
``workspace`` labelled episodes of a wbdata workspace
"""

from wbdata.dataset.episode import EpisodeInput, EpisodeLabels, episodes_from_dir, load_episode, read_label_file
from wbdata.dataset.errors import (
    DatasetError,
    EpisodeInputError,
    IntegrityError,
    RegistryError,
    VersionExistsError,
    VersionNotFoundError,
)
from wbdata.dataset.features import load_feature_spec
from wbdata.dataset.lerobot import LeRobotReader, LeRobotWriter, write_dataset
from wbdata.dataset.versions import (
    LATEST,
    PublishedVersion,
    VersionRef,
    diff_versions,
    hub_tag,
    list_versions,
    open_version,
    publish,
)

__all__ = [
    "DatasetError",
    "EpisodeInput",
    "EpisodeInputError",
    "EpisodeLabels",
    "IntegrityError",
    "LATEST",
    "LeRobotReader",
    "LeRobotWriter",
    "PublishedVersion",
    "RegistryError",
    "VersionExistsError",
    "VersionNotFoundError",
    "VersionRef",
    "diff_versions",
    "episodes_from_dir",
    "hub_tag",
    "list_versions",
    "load_episode",
    "load_feature_spec",
    "open_version",
    "publish",
    "read_label_file",
    "write_dataset",
]
