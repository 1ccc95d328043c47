# The UWBC label file: the npz that `wbdata label-uwbc` writes (OUT.npz, a workspace label artifact's labels.npz)
# and `wbdata publish` / `wbdata export-native` read. Loaded by wbdata/labels.py (LabelFileContract); the one type
# of labels in memory is wbdata.labels.Labels, whose save/load write and read exactly these keys.
#
# Storage: an uncompressed, pickle-free npz (np.load(..., allow_pickle=False)) plus a JSON metadata record
# (wbdata/io.py META_KEY) holding `format`, the spec / profile / robot model hashes, `smoothing`, the episode frame,
# `residual_source`, `hand_model`, `manipulation_units`, the gate parameters (`gate`, null without a gate) and
# `ranges` (the per-profile range reports). Keys are written in the order listed here, per profile in name order.
#
# format             the format written into the metadata record.
# readable_formats   formats that still read: /1 stored in `uwbc`'s residual slots the first *given* profile's
#                    derivation (its `residual_source` says which), /2 the first by name. A file whose metadata names
#                    no format reads too (label files of another labeller that keeps these keys).
# dims               the dimension names the shapes use.
# keys               npz key -> dtype written, dtype kinds accepted on read (numpy kind letters: f float, b bool,
#                    U str, i/u integer), shape, whether a label file must have it, what it holds. `{profile}` stands
#                    for each labelled profile (schemas/controllers/).
schema: wbdata.label_file
version: 1
format: wbdata.uwbc_labels/2
readable_formats: [wbdata.uwbc_labels/1, wbdata.uwbc_labels/2]
dims:
  T: frames (the motion's, at fps)
  D: UWBC slots (56 for uwbc-1, schemas/uwbc/uwbc1.yaml)
  M: manipulation columns (14 arm joints, then the hand model's joints)
  R: residual slots, the last R of the D (10 for uwbc-1)
keys:
  uwbc:
    {dtype: float32, accepts: f, shape: [T, D], required: true, doc: "UWBC labels, units per slot (slot_names)"}
  uwbc_valid:
    {dtype: bool, accepts: b, shape: [T, D], required: true, doc: per-slot validity}
  manipulation:
    dtype: float32
    accepts: f
    shape: [T, M]
    required: true
    doc: 14 arm joint targets (rad, SDK joints 15..28), then the hand model's joints (their units)
  manipulation_names:
    {dtype: str, accepts: U, shape: [M], required: true, doc: manipulation column names}
  manipulation_valid:
    {dtype: bool, accepts: b, shape: [T, M], required: false, doc: per-column validity}
  fps:
    {dtype: float64, accepts: fiu, shape: [], required: true, doc: "label rate, Hz (the motion's)"}
  slot_names:
    {dtype: str, accepts: U, shape: [D], required: false, doc: "UWBC slot names (older files: uwbc_names)"}
  mask_{profile}:
    {dtype: bool, accepts: b, shape: [D], required: false, doc: slots the profile consumes AND the motion provides}
  residuals_{profile}:
    dtype: float32
    accepts: f
    shape: [T, R]
    required: false
    doc: the residual slots as that profile derives them (present for every profile with a mask since 0.1)
  residuals_valid_{profile}:
    {dtype: bool, accepts: b, shape: [T, R], required: false, doc: their validity}
  gate:
    dtype: float32
    accepts: f
    shape: [T]
    required: true
    doc: coordination gate g(t) = max(g_L, g_R) in [0, 1]; NaN everywhere when not computed
  gate_valid:
    {dtype: bool, accepts: b, shape: [T], required: false, doc: "frame valid and gate finite (default: finite)"}
  gate_g_arm:
    {dtype: float32, accepts: f, shape: [T, 2], required: false, doc: "per-arm gate (arm 0 = left); with a gate"}
  gate_c_arm:
    {dtype: float32, accepts: f, shape: [T, 2], required: false, doc: "capability along the task direction, m/s"}
  gate_c_ref_arm:
    {dtype: float32, accepts: f, shape: [T, 2], required: false, doc: "the map's reference capability, m/s"}
  gate_direction_torso:
    {dtype: float32, accepts: f, shape: [T, 2, 3], required: false, doc: "unit task direction, torso frame"}
  gate_direction_valid:
    {dtype: bool, accepts: b, shape: [T, 2], required: false, doc: where the task direction is defined}
