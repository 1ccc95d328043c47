"""AMASS-style SMPL-family npz captures: the file's fields (``sequence``), joint positions (``joints``) and the
reader (``reader``)."""
