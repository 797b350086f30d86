"""Helpers shared by the CLI commands."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from hybridnav.core.errors import UserError

DEFAULT_CONFIG = "configs/paper.yaml"


def add_config(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default=DEFAULT_CONFIG, help=f"experiment config (default {DEFAULT_CONFIG})")


def add_live(p: argparse.ArgumentParser) -> None:
    """``--live [PORT]``, ``--live-wait S``, ``--live-speed X`` (see live_server)."""
    p.add_argument("--live", nargs="?", const=8765, type=int, metavar="PORT",
                   help="also serve the run on the Foxglove SDK's WebSocket server on "
                        "127.0.0.1:PORT (default 8765; 0: any free port) while writing its log")
    p.add_argument("--live-wait", type=float, default=60.0, metavar="S",
                   help="with --live: wait up to S s for a client to subscribe before the run "
                        "starts (default 60; 0: start at once)")
    p.add_argument("--live-speed", type=float, default=0.0, metavar="X",
                   help="with --live: run at X simulated seconds per second (default 0: as "
                        "fast as it goes); results are the same either way")


@contextlib.contextmanager
def live_server(args, logging: bool = True):
    """The LiveServer of ``--live`` (None without it), stopped on exit. ``logging``: whether
    the run writes its log, which --live serves."""
    if args.live is None:
        yield None
        return
    if not logging:
        raise UserError("--live serves the run's MCAP log: not with --no-mcap (or "
                        "training.log_every 0)")
    from hybridnav.recording.live import LiveServer

    with LiveServer(args.live, wait_s=args.live_wait, speed=args.live_speed) as live:
        yield live


def freeze_start_up() -> None:
    """Take every object made so far (the imports: numpy, pandas, numba, PyBullet; the
    config, the map) out of the garbage collector's sight, before a run that allocates
    many short-lived objects: otherwise its collections walk them again and again (in a
    logged training trial, 40 % of the time). Called by the run commands just before
    their run; it frees nothing and changes no result."""
    import gc

    gc.freeze()


def load_config(args):
    from hybridnav.experiments.config import load_experiment

    return load_experiment(args.config)


def existing_file(path: str, what: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: {what} not found")
    return p


def _keywords_taken(fn, names) -> list[str]:
    """Which of ``names`` ``fn`` (a class: its constructor) takes by keyword: each that is a
    named parameter, or all of them when it takes ``**kwargs``."""
    import inspect

    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):  # no signature to read (some builtins)
        return []
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return list(names)
    return [n for n in names if n in params
            and params[n].kind in (params[n].POSITIONAL_OR_KEYWORD, params[n].KEYWORD_ONLY)]


def _failed(option: str, spec: str, what: str, e: BaseException) -> UserError:
    """The one-line error of a plug-in ``spec`` given to ``option`` that failed at ``what``."""
    msg = f"{type(e).__name__}: {e}".splitlines()[0]
    return UserError(f"{option} {spec!r}: {what} ({msg})")


def load_object(spec: str, option: str = "--controller"):
    """The object NAME of ``FILE.py:NAME`` or ``package.module:NAME`` (importable from the
    current directory or an installed package; a FILE.py can import modules beside it).
    Any failure is a one-line UserError naming ``option`` and the spec."""
    import hashlib
    import importlib
    import importlib.util
    import sys

    where, sep, name = spec.rpartition(":")
    if not sep or not where or not name.isidentifier():
        raise UserError(f"{option} {spec!r}: expected FILE.py:NAME or package.module:NAME")

    def failed(what: str, e: BaseException) -> UserError:
        return _failed(option, spec, what, e)

    dont_write = sys.dont_write_bytecode
    sys.dont_write_bytecode = True  # leave no __pycache__ beside the user's file
    try:
        if where.endswith(".py"):
            path = Path(where)
            if not path.is_file():
                raise UserError(f"{option} {spec!r}: file {where} not found")
            folder = str(path.resolve().parent)
            if folder not in sys.path:
                sys.path.insert(0, folder)  # so that it can import its neighbours
            digest = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:12]
            mod_name = f"hybridnav_controller_{digest}"
            module_spec = importlib.util.spec_from_file_location(mod_name, path)
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[mod_name] = module  # dataclasses and pickling look modules up here
            try:
                module_spec.loader.exec_module(module)
            except BaseException:
                sys.modules.pop(mod_name, None)
                raise
        else:
            if "" not in sys.path and "." not in sys.path:
                sys.path.append(".")  # the console script does not put the working directory there
            module = importlib.import_module(where)
    except UserError:
        raise
    except (Exception, SystemExit) as e:  # the user's module failed, or tried to exit
        raise failed(f"could not import {where}", e) from None
    finally:
        sys.dont_write_bytecode = dont_write
    missing = object()
    obj = getattr(module, name, missing)
    if obj is missing:
        raise UserError(f"{option} {spec!r}: {where} has no {name!r}")
    return obj


def load_controller(spec: str, architecture, robot=None):
    """A target-reaching module of one's own from ``FILE.py:NAME`` or ``package.module:NAME``
    (importable from the current directory or an installed package). NAME is a class or
    factory, or a ready object; either way the result must have ``control(alpha, d)``
    returning a (left, right) command and a winner index
    (hybridnav.architecture.TargetReaching; docs/extending.md). A class or factory is
    called without arguments, except that a ``beta``, ``period_s`` or ``unit_m_s``
    parameter (or ``**kwargs``: all three) gets the run's value
    (:func:`hybridnav.architecture.run_parameters`: ``architecture`` is the run's
    :class:`~hybridnav.architecture.ArchitectureConfig`, ``robot`` its robot file), so that
    it fuses, times and scales its commands as the run does; a ready object is used as it
    is. A FILE.py can import
    modules beside it. Any failure is a one-line UserError naming the spec."""
    import math

    factory = load_object(spec, "--controller")
    name = spec.rpartition(":")[2]

    def failed(what: str, e: BaseException) -> UserError:
        return _failed("--controller", spec, what, e)

    if callable(getattr(factory, "control", None)) and not isinstance(factory, type):
        obj = factory  # a ready object
    else:
        from hybridnav.architecture import run_parameters

        params = run_parameters(architecture, robot)
        kwargs = {k: params[k] for k in _keywords_taken(factory, params)}
        try:
            obj = factory(**kwargs)
        except (Exception, SystemExit) as e:  # the user's factory failed
            raise failed(f"{name}() failed", e) from None
    if not callable(getattr(obj, "control", None)):
        raise UserError(f"--controller {spec!r}: {name} gives no object with a "
                        f"control(alpha, d) method (see docs/extending.md)")
    try:  # one trial call: a wrong return shape fails here, not mid-run
        c, k = obj.control(0.3, 0.1)
        c = [float(v) for v in c]
        if len(c) != 2 or not all(math.isfinite(v) for v in c) or int(k) != k:
            raise ValueError(f"got ({c!r}, {k!r})")
    except (Exception, SystemExit) as e:
        raise failed("control(0.3, 0.1) must return ((left, right), winner index)", e) from None
    return obj


def load_policy(spec: str, kwargs_json: str | None, cfg):
    """``--policy MODULE:CALLABLE`` (``--policy-kwargs JSON``) as a target-reaching module
    (hybridnav.envs.policy.PolicyController). CALLABLE is a policy of TargetReaching-v0 (a
    callable from its observation, (alpha [rad], d [m]), to its action, the (left, right)
    command in speed units), or a class or factory that returns one when called with the
    JSON object's keywords. One trial call checks the action; any failure is a one-line
    UserError naming the spec."""
    import json
    import math

    kwargs = {}
    if kwargs_json is not None:
        try:
            kwargs = json.loads(kwargs_json)
        except json.JSONDecodeError as e:
            raise UserError(f"--policy-kwargs: not JSON ({e.msg} at character {e.pos})") from None
        if not isinstance(kwargs, dict):
            raise UserError("--policy-kwargs: must be a JSON object of keyword arguments")
    obj = load_object(spec, "--policy")

    def failed(what: str, e: BaseException) -> UserError:
        return _failed("--policy", spec, what, e)

    if isinstance(obj, type) or kwargs:
        try:
            obj = obj(**kwargs)
        except (Exception, SystemExit) as e:
            raise failed(f"{spec.rpartition(':')[2]}(**{kwargs!r}) failed", e) from None
    if not callable(obj):
        raise UserError(f"--policy {spec!r}: not callable (expected a policy: observation -> action)")
    from hybridnav.envs.policy import PolicyController
    from hybridnav.envs.target_reaching import observation

    try:  # one trial call: a wrong action fails here, not mid-run
        a = [float(v) for v in obj(observation(0.3, 0.1))]
        if len(a) != 2 or not all(math.isfinite(v) for v in a):
            raise ValueError(f"got {a!r}")
    except (Exception, SystemExit) as e:
        raise failed("the action for the observation (0.3, 0.1) must be 2 finite speeds", e) from None
    return PolicyController(obj, cfg.c_star())


def not_ready(name: str, issue: str) -> int:
    raise UserError(f"'hybridnav {name}' is not implemented yet ({issue})")
