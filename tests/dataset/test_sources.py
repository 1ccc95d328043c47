"""The per-frame sources of an episode and the roles they may fill."""

from __future__ import annotations


def test_every_source_has_its_roles():
    from wbdata.dataset.sources import SOURCE_ROLES, SOURCES

    assert set(SOURCES) == set(SOURCE_ROLES)
    # only what the robot observes of itself at run time: joints, pelvis IMU, odometry in the episode frame
    assert [s for s, roles in SOURCE_ROLES.items() if "observation" in roles] == [
        "robot.joint_pos_rad",
        "robot.hand_joint_pos",
        "robot.joint_vel_rad_s",
        "robot.imu_gravity_pelvis",
        "robot.imu_ang_vel_pelvis_rad_s",
        "robot.odometry_heading_sin_cos_episode",
        "robot.odometry_pelvis_xy_episode_m",
    ]
    assert all("observation" not in SOURCE_ROLES[s] for s in SOURCES if s.startswith("labels."))
