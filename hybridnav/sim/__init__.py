"""The simulator: the only package that imports PyBullet."""

from hybridnav.sim.robot import Simulation

__all__ = ["Simulation"]
