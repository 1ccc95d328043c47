"""Retarget configs (``schemas/retarget/*.yaml``, kind ``wbdata.retarget_config``): the validated content
(:mod:`.content`), the file contract that validates a file into it (:mod:`.contract`) and finding configs by
name, path or capture source (:mod:`.loading`)."""

from .content import (
    ADAPTIVE_DAMPING_OFF,
    CONFIG_KIND,
    CONFIG_VERSION,
    SCALING_METHODS,
    SELF_COLLISION_OFF,
    WARM_STARTS,
    AdaptiveDampingConfig,
    FeetConfig,
    RetargetConfig,
    ScalingConfig,
    SelfCollisionConfig,
    SolverConfig,
    TargetEntry,
    TargetFilterConfig,
    with_self_collision,
)
from .contract import RetargetConfigFile, parse_config
from .loading import CONFIG_DIR, config_dir, config_for_source, load_config, packaged_config_names, resolve_config

__all__ = [
    "ADAPTIVE_DAMPING_OFF",
    "CONFIG_DIR",
    "CONFIG_KIND",
    "CONFIG_VERSION",
    "SCALING_METHODS",
    "SELF_COLLISION_OFF",
    "WARM_STARTS",
    "AdaptiveDampingConfig",
    "FeetConfig",
    "RetargetConfig",
    "RetargetConfigFile",
    "ScalingConfig",
    "SelfCollisionConfig",
    "SolverConfig",
    "TargetEntry",
    "TargetFilterConfig",
    "config_dir",
    "config_for_source",
    "load_config",
    "packaged_config_names",
    "parse_config",
    "resolve_config",
    "with_self_collision",
]
