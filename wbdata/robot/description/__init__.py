"""The embedded robot description (``schemas/robots/unitree_g1.yaml``): load, validate, compose hands, hash.

The YAML is wbdata's own schema (``wbdata.robot_description`` version 1, documented at the top of the file).
Loading checks every key, type, number and tree invariant and raises :class:`~wbdata.errors.SchemaError` naming
the file and the bad key, e.g. ``joints[left_knee_joint].axis``. The result is a frozen :class:`RobotDescription`;
the URDF / MuJoCo / pinocchio builders (``urdf.py``, ``mjcf.py``, ``model.py``) read nothing else.

Frames and units: metres, radians, kilograms, N m; every pose is the child frame in the parent frame, with URDF
fixed-axis roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)).
"""

from .contract import DescriptionFile, parse_description
from .loading import g1, load_description
from .model import (
    G1_DESCRIPTION,
    GEOMETRY_TYPES,
    JOINT_TYPES,
    SCHEMA_KIND,
    SCHEMA_VERSION,
    ExtraFrame,
    FootContacts,
    Geometry,
    Inertial,
    Joint,
    Link,
    Origin,
    RobotDescription,
    model_hash,
)

__all__ = [
    "G1_DESCRIPTION",
    "GEOMETRY_TYPES",
    "JOINT_TYPES",
    "SCHEMA_KIND",
    "SCHEMA_VERSION",
    "DescriptionFile",
    "ExtraFrame",
    "FootContacts",
    "Geometry",
    "Inertial",
    "Joint",
    "Link",
    "Origin",
    "RobotDescription",
    "g1",
    "load_description",
    "model_hash",
    "parse_description",
]
