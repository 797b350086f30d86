"""pytest set-up: headless matplotlib (no display in CI)."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
