"""The deliberative planning module (paper §2.1): workspace cell decomposition and
checkpoints at the doorways plus the goal. Pure Python (shapely, networkx)."""

from hybridnav.planning.cells import Cell, adjacency, decompose, free_space, obstacles
from hybridnav.planning.checkpoints import Plan, plan

__all__ = ["Cell", "Plan", "adjacency", "decompose", "free_space", "obstacles", "plan"]
