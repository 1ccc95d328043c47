"""Robot hand models (``schemas/hands/<name>.yaml``, ``wbdata.hand_model`` version 1): load, validate, query.

A hand model is the data contract of one dexterous hand on the G1: its actuated joints per side, in the order of
the hand's SDK (the order unitree_IL_lerobot stores them), each with its unit, position limits, and how its value
is derived from the captured OpenXR hand joints (``schemas/skeletons/hand26.yaml``):

- ``derive``: a *derivation kind* (one of :data:`DERIVATION_KINDS`, implemented in ``wbdata/retarget/hands.py``)
  applied to a chain of hand26 joints, giving a human angle in rad;
- ``map``: the linear map into the joint's unit, ``value = offset + gain * angle_rad``, clipped to ``limits``.

A flat open hand gives angle 0 for every kind, so the model's *open pose* is ``clip(offset, limits)``.

Units: ``rad`` (a joint angle of the robot's URDF) or ``normalized`` (the hand's SDK command in [0, 1]; the file
states per joint which end is open and, where public sources give it, the URDF angle at each end). Loading checks
every key, type and number and raises :class:`~wbdata.errors.SchemaError` naming the file and the bad key, e.g.
``joints.left[left_hand_index_0_joint].derive.joints[1]``. Adding a hand is adding a file.
"""

from .contract import HandModelFile, parse_hand_model
from .loading import hand_model, hand_model_names, load_hand_model
from .model import DERIVATION_KINDS, HANDS_DIR, SCHEMA_KIND, SCHEMA_VERSION, SIDES, UNITS, HandJoint, HandModel

__all__ = [
    "DERIVATION_KINDS",
    "HANDS_DIR",
    "SCHEMA_KIND",
    "SCHEMA_VERSION",
    "SIDES",
    "UNITS",
    "HandJoint",
    "HandModel",
    "HandModelFile",
    "hand_model",
    "hand_model_names",
    "load_hand_model",
    "parse_hand_model",
]
