"""The bottom layer: what every other package shares, with no PyBullet and no other
hybridnav package below it.

- :mod:`~hybridnav.core.kinematics`: differential-drive kinematics and the motor response
  (``wrap_angle``, ``bearing_distance``, ``arc_step``, ``speed_response``, the speed constants);
- :mod:`~hybridnav.core.robot` and :mod:`~hybridnav.core.world`: the robot and world files;
- :mod:`~hybridnav.core.config`: typed YAML loading with one-line errors;
- :mod:`~hybridnav.core.errors`: the errors a user sees (``hybridnav: error: ...``);
- :mod:`~hybridnav.core.provenance`: versions and git revision of a run.
"""
