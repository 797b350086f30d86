"""The simulator: the only package that imports PyBullet.

It builds the arena of a world file (:mod:`~hybridnav.sim.world`) and steps the Khepera of
a robot file (:mod:`~hybridnav.sim.robot`; :mod:`~hybridnav.sim.wheels` for the wheel-joint
dynamics). The maths it shares with the controllers lives below it, in
:mod:`hybridnav.core.kinematics`. ``Simulation`` is imported lazily: importing the package alone does not load PyBullet.
"""

from __future__ import annotations

__all__ = ["Simulation"]


def __getattr__(name: str):
    if name == "Simulation":
        from hybridnav.sim.robot import Simulation

        return Simulation
    raise AttributeError(f"module 'hybridnav.sim' has no attribute {name!r}")
