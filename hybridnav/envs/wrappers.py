"""Wrappers of the hybridnav envs."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import gymnasium as gym


class RecordMCAP(gym.Wrapper):
    """Record episodes as the project's MCAP logs (hybridnav.experiments.logging: the same
    channels as ``hybridnav evaluate`` and ``hybridnav scenario`` write, for Foxglove or
    :func:`hybridnav.recording.read_topic`), one file an episode:
    ``folder/{name_prefix}-episode-{i}.mcap``. ``episode_trigger(i)`` picks the episodes
    (default: every one). A recorded episode is a run of its own: for TargetReaching-v0 a
    run of its one target from the world's start (the seed, or the env's generator, draws
    it), for Navigation-v0 the scenario run it always is. The log is complete when the
    episode ends; one cut short by a reset or ``close`` is left ``.partial``."""

    def __init__(self, env: gym.Env, folder: str | Path,
                 episode_trigger: Callable[[int], bool] | None = None, name_prefix: str = "hybridnav"):
        super().__init__(env)
        self.folder = Path(folder)
        self.episode_trigger = episode_trigger or (lambda i: True)
        self.name_prefix = name_prefix
        self.episode_id = -1
        self.paths: list[Path] = []  # the logs written (or being written)

    def reset(self, *, seed=None, options=None):
        self.episode_id += 1
        if self.episode_trigger(self.episode_id):
            self.folder.mkdir(parents=True, exist_ok=True)
            path = self.folder / f"{self.name_prefix}-episode-{self.episode_id}.mcap"
            self.paths.append(path)
            options = {**(options or {}), "mcap": str(path)}
        return self.env.reset(seed=seed, options=options)
