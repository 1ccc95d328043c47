"""Readers for robot-motion files already retargeted to the Unitree G1 (29 DoF), so teams can label them: one module
per format (``beyondmimic``, ``gmr_pkl``, ``robot_csv``), the shared checks and motion building (``track``) and the
bounds contract (``bounds``, ``schemas/capture/robot_files.yaml``).

Each reader turns one file into one :class:`~wbdata.motion.RobotMotion` (root = pelvis, Z-up world, metres,
radians, root quaternion wxyz, joints in Unitree SDK order ``schemas/robots/unitree_g1_29dof_joints.yaml``).
"""
