"""``--live``: a run served on the Foxglove SDK's WebSocket server, seen by a client.

Every connection goes to 127.0.0.1 (the server binds nowhere else); every wait is bounded.
"""

from __future__ import annotations

import json
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from websockets.sync.client import connect

from hybridnav.recording import TOPIC_SCHEMAS, summarize

REPO = Path(__file__).resolve().parents[1]
CONFIG = "configs/ci_small.yaml"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def snapshot(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("snap")
    subprocess.run([sys.executable, "-m", "hybridnav", "train", "--config", CONFIG, "--method",
                    "indirect", "--seed", "0", "--steps", "20", "--out", str(out), "--no-mcap"],
                   cwd=REPO, check=True, capture_output=True, timeout=300)
    return out / "snap_000020.npz"


def connect_when_up(port: int, proc: subprocess.Popen, deadline_s: float = 120.0):
    """A client on ws://127.0.0.1:port once the run's server is up."""
    end = time.monotonic() + deadline_s
    while True:
        try:
            return connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                           open_timeout=5, max_size=None)
        except OSError:
            if proc.poll() is not None or time.monotonic() > end:
                raise
            time.sleep(0.2)


def watch(ws, deadline_s: float = 240.0) -> tuple[dict[int, dict], dict[str, list], list[int]]:
    """Subscribe to every advertised channel and read until the server goes away:
    (advertised channels by id, message payloads by topic, broadcast times)."""
    channels: dict[int, dict] = {}
    got: dict[str, list] = {}
    times: list[int] = []
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        try:
            frame = ws.recv(timeout=max(0.1, end - time.monotonic()))
        except Exception:  # noqa: BLE001 - the run ended and its server closed the connection
            break
        if isinstance(frame, str):
            op = json.loads(frame)
            if op["op"] == "advertise":
                new = [c for c in op["channels"] if c["id"] not in channels]
                channels.update({c["id"]: c for c in new})
                ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": c["id"], "channelId": c["id"]} for c in new]}))
            elif op["op"] == "status" and op.get("message", "").startswith("Unknown channel ID: "):
                # The SDK (0.30, websocket/connected_client.rs advertise_channels) sends an
                # advertisement before it enters the channel in the client's map, and refuses
                # a subscription that comes in between: subscribe again, as a client must.
                cid = int(op["message"].rsplit(":", 1)[1])
                if cid in channels:
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": cid, "channelId": cid}]}))
        elif frame[0] == 0x01:  # message data: subscription id, log time, payload
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            got.setdefault(channels[sub]["topic"], []).append((log_time, frame[13:]))
        elif frame[0] == 0x02:  # time
            times.append(struct.unpack_from("<Q", frame, 1)[0])
    return channels, got, times


def test_a_live_scenario_is_seen_by_a_websocket_client_and_ends_by_itself(snapshot, tmp_path):
    """The client connects once the run says it waits for one, as a user does on seeing the
    URL, and subscribes again to a channel the server refused as unknown (watch(); twice on
    a loaded 2-core CI machine a client lost every /tf message so: docs/foxglove.md)."""
    port = free_port()
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hybridnav", "scenario", "static_obstacle", "--config", CONFIG,
         "--model", str(snapshot), "--seed", "1", "--out", str(out), "--live", str(port),
         "--live-wait", "120"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    lines: list[str] = []
    waiting = threading.Event()

    def read_stderr():
        for line in proc.stderr:
            lines.append(line)
            if "waiting up to" in line:
                waiting.set()
        waiting.set()  # the run ended without waiting: the assertions below say why

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        assert waiting.wait(120), "the run never said it waits for a client"
        with connect_when_up(port, proc) as ws:
            channels, got, times = watch(ws)
        proc.wait(timeout=240)
        reader.join(timeout=30)
        stderr = "".join(lines)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr
    assert f"ws://127.0.0.1:{port}" in stderr
    advertised = {c["topic"]: c for c in channels.values()}
    assert {t: c["schemaName"] for t, c in advertised.items()} == TOPIC_SCHEMAS
    assert advertised["/tf"]["encoding"] == "protobuf"
    assert advertised["/controller"]["encoding"] == "json"
    # the client saw the run from its start: the world, then every message of the log
    s = summarize(out / "run.mcap")
    assert s["complete"]
    # every topic the file holds (/log only if an event happened: a checkpoint, a contact)
    assert set(got) == {t for t, n in s["message_counts"].items() if n}
    assert set(TOPIC_SCHEMAS) - {"/log"} <= set(got)
    assert {t: len(m) for t, m in got.items()} == {t: n for t, n in s["message_counts"].items() if n}
    ctrl = [json.loads(data) for _, data in got["/controller"]]
    assert all(c["timestamp"]["sec"] * 10**9 + c["timestamp"]["nsec"] == t
               for c, (t, _) in zip(ctrl, got["/controller"], strict=True))
    assert times and times == sorted(times) and times[-1] == got["/controller"][-1][0]


def test_the_same_run_with_and_without_live_gives_the_same_results(snapshot, tmp_path):
    """No client: the run waits --live-wait, then runs; its files are those of a plain run."""
    base = ["scenario", "static_obstacle", "--config", CONFIG, "--model", str(snapshot),
            "--seed", "2"]
    for name, extra in (("plain", []), ("live", ["--live", str(free_port()), "--live-wait", "0.5"])):
        proc = subprocess.run([sys.executable, "-m", "hybridnav", *base, "--out",
                               str(tmp_path / name), *extra], cwd=REPO, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
    assert "no client yet" in proc.stderr
    for f in ("trajectory.parquet", "events.json"):
        assert (tmp_path / "plain" / f).read_bytes() == (tmp_path / "live" / f).read_bytes(), f
    from hybridnav.recording import iter_messages

    assert list(iter_messages(tmp_path / "plain" / "run.mcap")) == list(
        iter_messages(tmp_path / "live" / "run.mcap"))


def test_live_port_in_use_is_a_one_line_error_and_writes_nothing(snapshot, tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = subprocess.run(
            [sys.executable, "-m", "hybridnav", "scenario", "static_obstacle", "--config", CONFIG,
             "--model", str(snapshot), "--out", str(tmp_path / "r"), "--live", str(port)],
            cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    err = [ln for ln in proc.stderr.splitlines() if not ln.startswith("pybullet build time")]
    assert len(err) == 1 and "in use" in err[0]
    assert err[0].startswith(f"hybridnav: error: --live {port}: cannot serve on 127.0.0.1:{port}")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("args, message", [
    (["--live", "70000"], "--live: port 70000"),
    (["--live", "x"], "invalid int value"),
    (["--live", "0", "--live-wait", "-1"], "allowed: >= 0"),
    (["--live", "--no-mcap"], "not with --no-mcap"),
])
def test_bad_live_arguments(args, message, tmp_path, capsys):
    from hybridnav.cli import main

    with pytest.raises(SystemExit) if message == "invalid int value" else _nothing():
        code = main(["train", "--config", CONFIG, "--method", "indirect", "--seed", "0",
                     "--steps", "5", "--out", str(tmp_path / "t"), *args])
        assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("hybridnav: error: ") and message in err and err.count("\n") == 1
    assert not (tmp_path / "t").exists()


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def _subscribe_later(server, ids, gap_s):
    import threading
    from types import SimpleNamespace

    def go():
        for i in ids:
            time.sleep(gap_s)
            server.on_subscribe(None, SimpleNamespace(id=i))

    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t


def test_the_run_waits_for_every_channel_or_a_quiet_spell_not_longer():
    """wait_for_client: every advertised channel subscribed ends the wait (long before a
    quiet spell would); a client that subscribes to fewer (an app's panels) is given quiet_s
    after its last subscription, not the whole settle_s; no client at all, wait_s. The bounds
    are wide: each case tells which rule ended the wait, not how fast the machine is."""
    import io

    from hybridnav.recording.live import LiveServer

    with LiveServer(0, wait_s=30, out=io.StringIO()) as live:  # all three, 0.3 s apart
        _subscribe_later(live, [1, 2, 3], 0.3)
        t = time.monotonic()
        live.wait_for_client(3, quiet_s=8.0, settle_s=20.0)
        took = time.monotonic() - t
        assert live._channels == {1, 2, 3} and took < 7.0, took  # not the quiet spell's 8 s
    with LiveServer(0, wait_s=30, out=io.StringIO()) as live:  # two of five: the quiet spell
        t = time.monotonic()  # before the thread starts: its last subscription is >= t + 0.2
        _subscribe_later(live, [1, 2], 0.1)
        live.wait_for_client(5, quiet_s=0.5, settle_s=20.0)
        took = time.monotonic() - t
        assert live._channels == {1, 2} and 0.2 + 0.5 <= took < 10.0, took  # not settle_s
    out = io.StringIO()
    with LiveServer(0, wait_s=0.3, out=out) as live:  # nobody: the run starts after wait_s
        t = time.monotonic()
        live.wait_for_client(3)
        assert 0.3 <= time.monotonic() - t < 10.0 and "no client yet" in out.getvalue()
