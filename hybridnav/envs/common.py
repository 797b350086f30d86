"""What both envs share: the config, the world's size, rendering through the project's run plot."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from hybridnav.experiments.config import ExperimentConfig, load_experiment

REPO = Path(__file__).resolve().parents[2]
DEFAULT_CONFIG = "configs/paper.yaml"


def experiment(config) -> ExperimentConfig:
    """An ExperimentConfig, or a config file: as given, else relative to the checkout (so
    ``gymnasium.make`` works from any working directory with the shipped config)."""
    if isinstance(config, ExperimentConfig):
        return config
    p = Path(config)
    if not p.is_file() and not p.is_absolute() and (REPO / p).is_file():
        p = REPO / p
    return load_experiment(p)


def max_distance_m(world) -> float:
    """The largest distance between two points of the world [m]: the diagonal of its bounds."""
    xmin, ymin, xmax, ymax = world.bounds
    return math.hypot(xmax - xmin, ymax - ymin)


def plot_image(draw) -> np.ndarray:
    """``draw(tmpdir)`` writes the project's run plot there (hybridnav.figures.run_plot);
    returns its PNG as an H x W x 3 uint8 array."""
    from matplotlib.image import imread

    with tempfile.TemporaryDirectory(prefix="hybridnav_render_") as d:
        draw(Path(d))
        img = imread(Path(d) / "plot.png")
    if img.dtype != np.uint8:
        img = (np.clip(img, 0.0, 1.0) * 255).round().astype(np.uint8)
    return np.ascontiguousarray(img[..., :3])
