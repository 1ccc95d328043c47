"""The BVH capture format: parsing (``parse``), forward kinematics (``fk``), skeleton maps onto SMPL-24
(``skeleton_map``, ``schemas/skeletons/bvh_*.yaml``), conversion (``convert``) and the reader (``reader``)."""
