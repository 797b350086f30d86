"""The Gymnasium envs (issue 29; docs/gym.md): registration, check_env, seeded determinism,
the env as a view of the project's own loop (the proportional controller's E, P and T equal
to the last digit), vector envs, render, the MCAP wrapper, ``--policy`` and its bad input,
and the PPO trainer when stable-baselines3 is installed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hybridnav.envs  # noqa: F401 - registers the envs
from hybridnav.analysis import metrics
from hybridnav.architecture import run_parameters
from hybridnav.cli import main
from hybridnav.control.baselines import Proportional
from hybridnav.envs.navigation import NavigationEnv
from hybridnav.envs.target_reaching import TargetReachingEnv
from hybridnav.envs.wrappers import RecordMCAP
from hybridnav.experiments import protocols
from hybridnav.experiments import scenarios as S

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper.yaml"
EPS = [0.005, 0.01, 0.025]



@pytest.fixture(scope="module")
def ctrl(cfg):
    return Proportional(**run_parameters(cfg.architecture, cfg.load_robot()))


def run_targets(env, policy, n, seed=0):
    """Step ``env`` with ``policy`` through n targets (episodes); their records."""
    obs, _ = env.reset(seed=seed)
    ended = []
    while True:
        obs, _, term, trunc, info = env.step(policy(obs))
        if term or trunc:
            ended.append(info["record"])
            if len(ended) == n:
                return ended
            obs, _ = env.reset()


def test_make_registers_both_ids():
    for env_id in hybridnav.envs.ENV_IDS:
        assert gym.spec(env_id).entry_point.startswith("hybridnav.envs.")
    for env_id in ("hybridnav.envs:hybridnav/TargetReaching-v0", "hybridnav/TargetReaching-v0",
                   "hybridnav/Navigation-v0"):
        # a fresh interpreter, nothing of hybridnav imported: the installed hybridnav-gym.pth
        # registers the envs on `import gymnasium` (hybridnav/gym_plugin.py)
        code = (f"import gymnasium as gym; e = gym.make({env_id!r}); "
                "o, _ = e.reset(seed=1); print(type(o).__name__)")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")
        assert out.returncode == 0 and out.stdout.strip().splitlines()[-1] in ("ndarray", "dict"), (
            env_id, out.stderr[-2000:])


def test_the_start_up_hook_registers_on_import_and_imports_no_env():
    """_hybridnav_gym (what hybridnav-gym.pth runs): idempotent, not used up by a probe of
    the spec, gone from sys.meta_path after the import, nothing of hybridnav imported before
    it and no env module after it; off with HYBRIDNAV_NO_GYM_HOOK."""
    code = ("import sys, importlib.util; import _hybridnav_gym as h; h.install(); h.install(); "
            "n = sum(type(f).__name__ == 'Finder' for f in sys.meta_path); "
            "before = 'hybridnav' in sys.modules; importlib.util.find_spec('gymnasium'); "
            "import gymnasium as gym; "
            "print(n, before, 'hybridnav/Navigation-v0' in gym.registry, 'hybridnav.envs' in sys.modules, "
            "sum(type(f).__name__ == 'Finder' for f in sys.meta_path), type(gym.__loader__).__name__)")
    env = {**os.environ, "HYBRIDNAV_NO_GYM_HOOK": "",
           "PYTHONPATH": os.pathsep.join([str(ROOT), *sys.path])}
    out = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1", "False", "True", "False", "0", "SourceFileLoader"], out.stdout
    off = subprocess.run([sys.executable, "-c", "import gymnasium as gym; "
                          "print('hybridnav/TargetReaching-v0' in gym.registry)"],
                         capture_output=True, text=True, env={**env, "HYBRIDNAV_NO_GYM_HOOK": "1"})
    assert off.returncode == 0 and off.stdout.strip() == "False", off.stderr


# check_env's two warnings that are by design: the action is the wheel command in speed
# units, +-c* (issue 29), not [-1, 1]; and a wrapped env is not its unwrapped self
BY_DESIGN = ("symmetric and normalized space", "different from the unwrapped version")


def checked(env) -> None:
    """check_env passes with no warning but those BY_DESIGN."""
    import warnings

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    other = [str(w.message) for w in seen if not any(b in str(w.message) for b in BY_DESIGN)]
    assert not other, other


def test_check_env_target_reaching():
    checked(TargetReachingEnv(CONFIG))
    checked(gym.make("hybridnav/TargetReaching-v0", config=CONFIG).unwrapped)
    checked(gym.wrappers.RescaleAction(TargetReachingEnv(CONFIG), -1.0, 1.0))


def test_check_env_navigation():
    checked(NavigationEnv(CONFIG, scenario="static_obstacle"))
    checked(gym.wrappers.RescaleAction(NavigationEnv(CONFIG), -1.0, 1.0))


def trajectory(env, seed, n_steps, actions_seed=5):
    """obs, rewards and flags of n_steps random actions (their own seeded generator)."""
    rng = np.random.default_rng(actions_seed)
    out = [env.reset(seed=seed)[0].tobytes()]
    for _ in range(n_steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-6, 6, 2))
        out.append(obs.tobytes() + np.float64(r).tobytes() + bytes([term, trunc]))
        if term or trunc:
            out.append(env.reset()[0].tobytes())
    return out


def test_seeded_determinism_byte_for_byte():
    a = trajectory(TargetReachingEnv(CONFIG), 7, 150)
    assert a == trajectory(TargetReachingEnv(CONFIG), 7, 150)
    assert a != trajectory(TargetReachingEnv(CONFIG), 8, 150)  # the seed matters
    nav = trajectory(NavigationEnv(CONFIG, scenario="moving_obstacle"), 3, 12)
    assert nav == trajectory(NavigationEnv(CONFIG, scenario="moving_obstacle"), 3, 12)


def test_env_gives_the_projects_E_P_T_to_the_last_digit(cfg, ctrl):
    """The proportional controller through the env, on the test set, against the project's
    evaluation path (hybridnav evaluate): the same table, the same E, P and T."""
    df = protocols.evaluate(cfg, ctrl)
    env = gym.make("hybridnav/TargetReaching-v0", config=cfg, target_set="test")
    rows = run_targets(env, lambda o: ctrl.control(*o.tolist())[0], cfg.test.n_targets)
    import pandas as pd

    through = pd.DataFrame(rows)
    assert metrics.summary(through, EPS) == metrics.summary(df, EPS)
    cols = ["x", "y", "stopped", "reason", "final_error_m", "steps", "final_x_m", "final_y_m"]
    assert through[cols].equals(df[cols])
    # and the env's seeded runs are not the test: the test's numbers are not baked in
    free = pd.DataFrame(run_targets(TargetReachingEnv(cfg), lambda o: ctrl.control(*o.tolist())[0], 5))
    assert not np.allclose(free["x"], df["x"][:5])


def test_navigation_is_the_scenario_run(cfg, ctrl):
    """The env's run of a seed is variant 0 of ``run_variants`` with that seed: the same
    summary (success by the scenario code's own rule)."""
    env = NavigationEnv(cfg, scenario="static_obstacle")
    obs, _ = env.reset(seed=3)
    while True:
        obs, _, term, trunc, info = env.step(ctrl.control(*obs[:2].tolist())[0])
        if term or trunc:
            break
    ref = S.run_variants(cfg, "static_obstacle", ctrl, 1, seed=3, out_dir="/tmp/unused", mcap=False)
    want = ref["variants"][0]
    for k in ("success", "final_error_m", "contacts", "checkpoints_reached", "sim_time_s"):
        assert info["summary"][k] == want[k], k
    assert info["is_success"] == want["success"] and term == (want["end_reason"] == "done")


def test_policy_left_to_avoid_and_contacts_end_the_episode(cfg):
    """Avoidance left to the policy: straight ahead at full speed meets a wall, and the
    contact ends the episode with its class."""
    env = NavigationEnv(cfg, avoidance="policy")
    env.reset(seed=0)
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.array([env.c_star, env.c_star]))
        if term or trunc:
            break
    assert term and "contact" in info and info["contact"]["class"]
    assert r < -env.contact_cost_mm / 2 and info["is_success"] is False


@pytest.mark.parametrize("vector", ["sync", "async"])
def test_vector_env_of_copies_matches_single_envs(vector):
    fns = [lambda: TargetReachingEnv(CONFIG) for _ in range(3)]
    venv = gym.vector.SyncVectorEnv(fns) if vector == "sync" else gym.vector.AsyncVectorEnv(fns)
    try:
        obs, _ = venv.reset(seed=[10, 11, 12])
        acts = np.random.default_rng(0).uniform(-8, 8, (6, 3, 2))
        seen = [obs]
        for a in acts:
            obs, *_ = venv.step(a)
            seen.append(obs)
    finally:
        venv.close()
    for i in range(3):
        single = TargetReachingEnv(CONFIG)
        want = [single.reset(seed=10 + i)[0]]
        for a in acts:  # no episode of these ends within 6 random steps (checked: obs equal)
            want.append(single.step(a[i])[0])
        assert np.array_equal(np.array([s[i] for s in seen]), np.array(want))


def test_render_draws_the_run_plot(ctrl):
    env = TargetReachingEnv(CONFIG, render_mode="rgb_array")
    run_targets(env, lambda o: ctrl.control(*o.tolist())[0], 2)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10  # a picture, not a blank
    nav = NavigationEnv(CONFIG, render_mode="rgb_array")
    nav.reset(seed=1)
    nav.step(np.zeros(2))
    img2 = nav.render()
    assert img2.dtype == np.uint8 and img2.shape[2] == 3 and img2.shape != img.shape
    assert TargetReachingEnv(CONFIG).render() is None  # no render_mode: nothing drawn


def test_mcap_wrapper_records_an_episode(tmp_path, ctrl):
    from hybridnav.recording import read_topic

    env = RecordMCAP(TargetReachingEnv(CONFIG), tmp_path, name_prefix="tr")
    obs, _ = env.reset(seed=4)
    steps = 0
    while True:
        obs, _, term, trunc, _ = env.step(ctrl.control(*obs.tolist())[0])
        steps += 1
        if term or trunc:
            break
    path = tmp_path / "tr-episode-0.mcap"
    assert env.paths == [path] and path.is_file()
    assert not list(tmp_path.glob("*.partial"))
    ctl = read_topic(path, "/controller")
    assert len(ctl) >= steps  # every target-reaching tick of the episode is in the log


def test_bad_actions_and_order():
    env = TargetReachingEnv(CONFIG)
    with pytest.raises(RuntimeError):
        env.step(np.zeros(2))
    made = gym.make("hybridnav/TargetReaching-v0", config=CONFIG)  # no OrderEnforcing layer:
    assert "OrderEnforcing" not in str(made)  # the env enforces the order itself
    with pytest.raises(RuntimeError, match="before reset"):
        made.step(np.zeros(2))
    env.reset(seed=0)
    for bad in ([1.0], [np.nan, 0.0], "ab"):
        with pytest.raises(ValueError):
            env.step(bad)
    with pytest.raises(ValueError):
        TargetReachingEnv(CONFIG, target_set="train")
    with pytest.raises(ValueError):
        NavigationEnv(CONFIG, avoidance="none")


POLICY_FILE = '''
from hybridnav.control.baselines import Proportional
_p = Proportional(beta=0.8)
def policy(obs):
    return _p.control(float(obs[0]), float(obs[1]))[0]
def short(obs):
    return [1.0]
class Gain:
    def __init__(self, gain):
        self.gain = gain
    def __call__(self, obs):
        return [self.gain * obs[1], self.gain * obs[1]]
'''


def test_policy_on_the_protocol_equals_the_controller(tmp_path, capsys):
    (tmp_path / "pol.py").write_text(POLICY_FILE)
    small = str(ROOT / "configs" / "ci_small.yaml")
    a, b = tmp_path / "p.parquet", tmp_path / "c.parquet"
    assert main(["evaluate", "--config", small, "--policy", f"{tmp_path / 'pol.py'}:policy",
                 "--out", str(a), "--no-mcap"]) == 0
    assert main(["evaluate", "--config", small, "--baseline", "proportional", "--seed", "0",
                 "--out", str(b), "--no-mcap"]) == 0
    import pandas as pd

    pa, pb = pd.read_parquet(a), pd.read_parquet(b)
    assert metrics.summary(pa, EPS) == metrics.summary(pb, EPS)
    assert main(["evaluate", "--config", small, "--set", "holdout", "--policy",
                 f"{tmp_path / 'pol.py'}:Gain", "--policy-kwargs", '{"gain": 40}',
                 "--out", str(tmp_path / "g.parquet"), "--no-mcap"]) == 0


@pytest.mark.parametrize("args, says", [
    (["--policy", "nosuch"], "expected FILE.py:NAME"),
    (["--policy", "{d}/pol.py:missing"], "has no 'missing'"),
    (["--policy", "{d}/nofile.py:policy"], "not found"),
    (["--policy", "{d}/pol.py:short"], "must be 2 finite speeds"),
    (["--policy", "{d}/pol.py:Gain"], "Gain(**{}) failed"),
    (["--policy", "{d}/pol.py:Gain", "--policy-kwargs", "{{x"], "--policy-kwargs: not JSON"),
    (["--policy", "{d}/pol.py:Gain", "--policy-kwargs", "[1]"], "must be a JSON object"),
    (["--controller", "x.py:C", "--policy-kwargs", "{{}}"], "only with --policy"),
])
def test_bad_policy_input_is_one_line_and_exit_2(tmp_path, capsys, args, says):
    (tmp_path / "pol.py").write_text(POLICY_FILE)
    out = tmp_path / "t.parquet"
    out.write_bytes(b"keep")
    argv = ["evaluate", "--out", str(out), "--no-mcap"] + [x.format(d=tmp_path) for x in args]
    assert main(argv) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if "pybullet build" not in line]
    assert len(err) == 1 and err[0].startswith("hybridnav: error: ") and says in err[0], err
    assert out.read_bytes() == b"keep"


def test_ppo_trains_and_runs_on_the_protocol(tmp_path):
    pytest.importorskip("stable_baselines3")
    from hybridnav.envs import ppo

    info = ppo.train(128, 0, tmp_path / "m", CONFIG, n_steps=64, batch_size=32, n_epochs=1)
    assert info["steps"] == 128 and (tmp_path / "m" / "model.zip").is_file()
    pol = ppo.Policy(str(tmp_path / "m" / "model.zip"), str(CONFIG))
    a = pol(np.array([0.3, 0.1]))
    assert a.shape == (2,) and np.all(np.abs(a) <= TargetReachingEnv(CONFIG).c_star)
    assert main(["evaluate", "--config", str(ROOT / "configs" / "ci_small.yaml"), "--policy",
                 "hybridnav.envs.ppo:Policy", "--policy-kwargs",
                 f'{{"path": "{tmp_path / "m" / "model.zip"}"}}', "--out",
                 str(tmp_path / "e.parquet"), "--no-mcap"]) == 0


def test_the_learning_rate_rule(tmp_path, cfg, ctrl):
    """results/reference/rl/README.md's rule: the lower validation E, a difference under
    0.5 mm going to the default (3e-4); it needs no RL library."""
    from hybridnav.envs.ppo import CANDIDATES, select

    good = protocols.evaluate(cfg, ctrl, cfg.validation)
    worse = good.assign(final_error_m=good["final_error_m"] + 0.002)
    near = good.assign(final_error_m=good["final_error_m"] + 0.0004)
    for name, df in (("good", good), ("worse", worse), ("near", near)):
        df.to_parquet(tmp_path / f"{name}.parquet")
    default, other = CANDIDATES
    assert select({default: tmp_path / "worse.parquet", other: tmp_path / "good.parquet"})[
        "learning_rate"] == other
    assert select({default: tmp_path / "near.parquet", other: tmp_path / "good.parquet"})[
        "learning_rate"] == default
    assert select({default: tmp_path / "good.parquet", other: tmp_path / "worse.parquet"})[
        "learning_rate"] == default
