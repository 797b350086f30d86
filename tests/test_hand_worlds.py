"""Hand-written worlds unlike the three-room one (issue 21's bars): an accurate controller
completes them under the paper's architecture. Between them they have narrow doorways
(85 mm for a 55 mm robot), wall ends beside the path, obstacles the planner does not know
(``known_to_planner: false``), a known pillar, and gates that close and open during the
run; see each file's comments.

The bars, for the proportional controller (the baseline ``proportional``) with the robot's
Braitenberg avoidance: at least 95 % of 20 seeded variants (the noise seeds of
``run_variants(..., seed=0)``, as ``hybridnav scenario custom --world FILE --variants 20``
runs them) succeed, and at least 95 % have no contact. Z (Eq. 9) was chosen on the seed-777
variants (benchmarks/studies/avoidance_weights/choose_z.py), never on these. Each world is
about 7 s of CPU (20 runs); marked slow with the other end-to-end tests, which .ci/run's pytest runs.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from hybridnav.core.world import load_world
from hybridnav.experiments import scenarios as S
from hybridnav.experiments.baselines import make_baseline

ROOT = Path(__file__).resolve().parents[1]
WORLDS = sorted((ROOT / "tests" / "worlds").glob("*.yaml"))
VARIANTS = 20
BAR = 0.95



def test_the_worlds_have_what_issue_21_asks_for():
    worlds = [load_world(p) for p in WORLDS]
    assert len(worlds) == 3
    assert any(not b.known_to_planner for w in worlds for b in [*w.boxes, *w.cylinders])
    assert any(d.toggle_at_s is not None or d.toggle_after_checkpoint is not None
               for w in worlds for d in w.doors)
    from hybridnav.planning import plan

    # a doorway narrower than 100 mm (between the extended wall ends) on some route
    narrow = [c for w in worlds for c in (lambda p: [p.graph.edges[e]["length"] for e in p.graph.edges])(
        plan(w, w.start.xy, w.goal))]
    assert min(narrow) < 0.1


@pytest.mark.slow
@pytest.mark.parametrize("path", WORLDS, ids=lambda p: p.stem)
def test_the_proportional_controller_completes_the_world(cfg, path, tmp_path):
    world = load_world(path)
    module, avoidance = make_baseline(cfg, "proportional")
    res = S.run_variants(cfg, "custom", module, VARIANTS, seed=0, out_dir=tmp_path, world=world,
                         avoidance=avoidance, mcap=False)
    runs = res["variants"]
    why = {r["variant"]: r["failure_causes"][:1] for r in runs if not r["success"]}
    assert res["success_rate"] >= BAR, why
    assert sum(r["contacts"] == 0 for r in runs) >= BAR * VARIANTS, why
    assert not runs[0]["planner_warnings"]  # every checkpoint where avoidance falls silent
