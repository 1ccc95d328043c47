# How published statistics treat validity and value types (meta/stats.json, meta/uwbc.json `normalization`).
# Loaded and validated by wbdata/dataset/normalization.py (load_normalization); errors name this file and the bad key.
#
# Validity. A feature whose spec entry names a `valid` feature (schemas/dataset/lerobot_g1.yaml: action.uwbc ->
# label.uwbc_valid per slot, the gate columns -> label.gate_valid per frame) has its min/max/mean/std/quantiles
# computed per component over the frames where that component is valid only. stats.json keeps LeRobot's shapes:
# `count` stays (1,) = the frames of the episode / dataset (lerobot's aggregate_stats requires shape (1,)); the
# per-component valid-frame counts are in meta/uwbc.json normalization.masked_features.
#
# types          the value type of a component -> whether a trainer should normalise it, and why. The type of a
#                UWBC slot is its residual registry `type` (schemas/uwbc/residuals.yaml: continuous | binary |
#                categorical); shared slots (schemas/uwbc/uwbc1.yaml) are continuous; residual slots without a
#                registered field are `unassigned`. Every other feature component is continuous.
#   normalize    false: stats.json carries `identity` for the component (so any LeRobot normalisation mode leaves
#                it unchanged) and meta/uwbc.json carries its per-code frame counts (binary / categorical).
#   reason       recorded per slot in meta/uwbc.json.
# no_valid_frame the same for a component with no valid frame in the whole dataset (its stats are `identity`).
# identity       the statistics that make every LeRobot normalisation mode (MEAN_STD, MIN_MAX, QUANTILES,
#                QUANTILE10) the identity: mean 0, std 1, min -1, max 1; quantiles below the median -1, the median 0,
#                above the median 1. Episode statistics (episodes parquet) of a component with no valid frame in
#                that episode are `identity` too.
schema: wbdata.dataset_normalization
version: 1
types:
  continuous:
    normalize: true
    reason: continuous quantity; statistics over its valid frames
  binary:
    normalize: false
    reason: 0/1 flag (residual registry type binary); identity statistics, frame counts per code
  categorical:
    normalize: false
    reason: integer category codes (residual registry type categorical); identity statistics, frame counts per code
  unassigned:
    normalize: false
    reason: residual slot without a registered field (never valid)
no_valid_frame:
  normalize: false
  reason: no valid frame in this dataset; identity statistics
identity:
  mean: 0.0
  std: 1.0
  min: -1.0
  max: 1.0
  below_median: -1.0
  median: 0.0
  above_median: 1.0
