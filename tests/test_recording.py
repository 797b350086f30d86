"""Tests for hybridnav.recording: the SDK-based writer, schemas, reader, recovery, inspect."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import jsonschema
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from hybridnav.cli import main as cli_main
from hybridnav.core.errors import DataError, UserError
from hybridnav.recording import (
    TOPIC_SCHEMAS,
    Recorder,
    iter_messages,
    provenance,
    read_topic,
    summarize,
    validate_file,
)
from hybridnav.recording.writer import controller_schema


def inspect_main(argv: list[str]) -> int:
    """``hybridnav inspect ARGV...``: its exit status (usage errors too)."""
    try:
        return cli_main(["inspect", *argv])
    except SystemExit as e:  # argparse: usage error or --help
        return e.code if isinstance(e.code, int) else 2

REPO = Path(__file__).resolve().parents[1]
SHARED_SCHEMAS = REPO.parent / "shared" / "foxglove-schemas"
IR_ANGLES = [math.radians(a) for a in (-90, -45, -10, 10, 45, 90, 170, -170)]
STEPS = 300
DT = 0.01
CONFIG = {"robot": {"radius_m": 0.0265, "dynamics": "planar"}, "dt_s": DT, "goals": [[1, 2]]}


def _write_run(path: Path, chunk_size: int = 4096, steps: int = STEPS) -> dict[str, int]:
    """A synthetic run on every topic; returns the expected message count per topic."""
    counts = dict.fromkeys(TOPIC_SCHEMAS, 0)
    meta = {"config": CONFIG, "seed": 1234, **provenance()}
    with Recorder(path, meta, chunk_size=chunk_size) as rec:
        rec.scene(0.0, [
            {"id": "wall-0", "kind": "cube", "x": 0.5, "y": 0.0, "yaw": 0.3,
             "size": [1.0, 0.02, 0.05], "color": [0.5, 0.5, 0.5, 1.0], "frame_id": "world"},
            {"id": "robot", "kind": "cylinder", "x": 0.0, "y": 0.0, "z": 0.015,
             "size": [0.053, 0.053, 0.03], "color": [0.1, 0.3, 0.9, 1.0]},
            {"id": "goal", "kind": "sphere", "x": 1.0, "y": 2.0, "size": [0.02, 0.02, 0.02],
             "color": [0.0, 1.0, 0.0, 0.6], "metadata": {"role": "goal"}},
        ])
        counts["/scene"] += 1
        x = y = th = 0.0
        for k in range(steps):
            t = k * DT
            x += 0.01 * math.cos(th)
            y += 0.01 * math.sin(th)
            th += 0.02
            rec.frame_transform(t, x, y, th)
            rec.pose(t, x, y, th)
            rec.laser_scan(t, [0.01 * (i + 1) for i in range(8)], IR_ANGLES,
                           [100.0 + i + k for i in range(8)])
            rec.controller_values(
                t, u_p=[0.1 * math.sin(t), 2.0 - t / 10], winner=k % 17, winner_w=[0.1, 1.9],
                winner_M=[[0.1, 0.2], [0.3, 0.4]], c_p=[0.05, 0.06], c_o=[0.0, -0.01 * (k % 3)],
                c=[0.05, 0.06 - 0.01 * (k % 3)], wheel_speeds_m_s=[0.05, 0.055])
            counts["/tf"] += 1
            counts["/robot/pose"] += 1
            counts["/sensors/ir"] += 1
            counts["/controller"] += 1
            if k % 10 == 0:
                rec.log(t, ["DEBUG", "INFO", "WARNING", "ERROR"][k // 10 % 4], f"step {k}: x={x:.3f}")
                counts["/log"] += 1
            if k == steps // 2:
                rec.scene(t, [{"id": "goal", "kind": "sphere", "x": 1.5, "y": 2.0,
                               "size": [0.02, 0.02, 0.02]}], deletions=["wall-0"])
                counts["/scene"] += 1
        # logged training steps, then one more message
        for k in range(steps, steps + 2 * steps):
            t = k * DT
            rec.tf_and_controller(t, 0.001 * k, -0.002 * k, 0.01 * k, (0.3, 0.1 / k), k % 225,
                                  [1.0 / k, 2.0], [0.0, -0.5], [0.8 / k, 1.6], (0.01, 0.02),
                                  [0.1, 0.05], [[1.0 / 3, 2.0], [-k / 7.0, 0.5]], None)
            for topic in ("/tf", "/controller"):
                counts[topic] += 1
        rec.log(3 * steps * DT, "INFO", "done")
        counts["/log"] += 1
        rec.add_metadata("result", {"reached": True, "steps": steps, "note": "synthetic"})
    return counts


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, int]]:
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    counts = _write_run(path)
    return path, counts


# -- writing and schemas ------------------------------------------------------------------


def _official(name: str) -> dict:
    """The official Foxglove JSON schema of ``name`` (shared/foxglove-schemas)."""
    src = SHARED_SCHEMAS / f"{name.split('.', 1)[1]}.json"
    if not src.exists():
        pytest.skip("shared Foxglove schemas not available")
    return json.loads(src.read_text())


def test_every_message_validates_against_its_schema(run):
    """Every message decodes; the typed ones, decoded, are what the official Foxglove JSON
    schema of their type describes (every required field), /controller matches ours."""
    path, counts = run
    assert validate_file(path) == []
    schemas = {t: controller_schema() if n.startswith("hybridnav.") else _official(n)
               for t, n in TOPIC_SCHEMAS.items()}
    n = 0
    for topic, _schema, _t, msg in iter_messages(path):
        jsonschema.Draft202012Validator(schemas[topic]).validate(msg)
        for req in schemas[topic]["required"]:
            assert req in msg, (topic, req)
        n += 1
    assert n == sum(counts.values())


def test_typed_channels_carry_the_sdks_protobuf_schemas(run):
    from foxglove import messages as fm

    with open(run[0], "rb") as f:
        summary = make_reader(f).get_summary()
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        if ch.topic == "/controller":
            assert json.loads(schema.data) == controller_schema()
            continue
        sdk = getattr(fm, schema.name.split(".", 1)[1]).get_schema()
        assert (schema.name, schema.encoding, schema.data) == (sdk.name, sdk.encoding, sdk.data)


def _raw_log(path: Path, messages) -> None:
    """A file written with the SDK directly: (topic, schema, encoding, data) messages."""
    import foxglove

    ctx = foxglove.Context()
    with foxglove.open_mcap(path, context=ctx):
        chans = {}
        for i, (topic, schema, encoding, data) in enumerate(messages):
            if topic not in chans:
                chans[topic] = foxglove.Channel(topic, schema=schema, message_encoding=encoding,
                                                context=ctx)
            chans[topic].log(data, log_time=i * 500_000_000)


def test_validate_file_reports_bad_messages(tmp_path):
    from foxglove import messages as fm

    path = tmp_path / "bad.mcap"
    tf = fm.FrameTransform.get_schema()
    _raw_log(path, [
        ("/controller", controller_schema(), "json", b'{"u_p": [1.0]}'),  # too short, no c_p...
        ("/controller", controller_schema(), "json", b'{"u_p": [1.0, '),  # not JSON
        ("/tf", tf, "protobuf", b"\xff\xff\xff"),  # not a FrameTransform
        ("/robot/pose", tf, "protobuf", fm.FrameTransform().encode()),  # the wrong type
    ])
    problems = validate_file(path)
    assert any("/controller message 0" in p and "c_p" in p for p in problems), problems
    assert any("/controller message 1" in p and "does not decode" in p for p in problems)
    assert any("/tf message 0" in p for p in problems)
    assert any("/robot/pose: schema 'foxglove.FrameTransform', expected" in p for p in problems)
    assert inspect_main([str(path), "--validate"]) == 1
    with pytest.raises(DataError, match="/tf at t=1 s does not decode"):
        read_topic(path, "/tf")


def test_the_same_run_gives_the_same_bytes(tmp_path):
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    _write_run(a, chunk_size=2048)
    _write_run(b, chunk_size=2048)
    assert a.read_bytes() == b.read_bytes()
    with open(a, "rb") as f:
        assert sum(1 for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)) > 5


def test_controller_values_is_the_controller_message(tmp_path):
    path = tmp_path / "c.mcap"
    w, M, c = [0.25, 0.031], [[1.5, -2.0], [0.125, 3.0]], [4.0, -1.0]
    base = {"u_p": [0.1, 0.02], "c_p": [3.0, 4.5], "c_o": [0.0, -1.25], "c": [2.4, 3.35],
            "wheel_speeds_m_s": [0.019, 0.027]}
    cases = [
        ({**base, "winner": 7, "winner_w": w, "winner_M": M}, (7, w, M, None)),
        ({**base, "winner": 3, "winner_w": w, "winner_c": c}, (3, w, None, c)),
        ({**base, "winner": None}, (None, None, None, None)),
        ({**base, "u_p": [float("nan"), 0.02], "winner": 1, "winner_w": w, "winner_M": M},
         (1, w, M, None)),
    ]
    with Recorder(path) as rec:
        for i, (state, (k, ww, mm, cc)) in enumerate(cases):
            rec.controller_values(2.0 * i, **state)
            rec.controller_values(2.0 * i + 1.0, state["u_p"], k, state["c_p"], state["c_o"],
                                  state["c"], state["wheel_speeds_m_s"], ww, mm, cc)
    msgs = [json.loads(m.data) for _, _, m in make_reader(open(path, "rb")).iter_messages()]
    assert len(msgs) == 2 * len(cases)
    for a, b in zip(msgs[0::2], msgs[1::2], strict=True):
        assert b["timestamp"]["sec"] == a["timestamp"]["sec"] + 1
        a.pop("timestamp"), b.pop("timestamp")
        assert a == b
    assert msgs[6]["u_p"] == [None, 0.02]
    assert validate_file(path) == []


def test_tf_and_controller_checks_each_step_when_it_is_given(tmp_path):
    """Steps are written later, in batches, but a bad one is refused at its call, and the
    good ones before it still reach the file. Optional values as in controller_values;
    winner_M wins over winner_c as in the dict path."""
    path = tmp_path / "s.mcap"
    pair = [0.5, 0.25]
    with Recorder(path) as rec:
        for k in range(10):
            rec.tf_and_controller(0.1 * k, 0.0, 0.0, 0.0, pair, None, pair, pair, pair, pair)
        rec.tf_and_controller(1.0, 0.0, 0.0, 0.0, pair, 3, pair, pair, pair, pair, pair,
                              [pair, pair], [9.0, 9.0])
        with pytest.raises(ValueError, match="2 values"):
            rec.tf_and_controller(2.0, 0.0, 0.0, 0.0, pair, 4, pair, pair, pair, pair, [1.0, 2.0, 3.0])
        with pytest.raises(ValueError, match="2 values"):
            rec.tf_and_controller(2.0, 0.0, 0.0, 0.0, [1.0, 2.0, 3.0], 4, [1.0], pair, pair, pair)
        with pytest.raises(ValueError, match="non-finite"):
            rec.tf_and_controller(2.0, math.nan, 0.0, 0.0, pair, 4, pair, pair, pair, pair)
    msgs = [(topic, m) for topic, _s, _t, m in iter_messages(path)]
    ctrl = [m for topic, m in msgs if topic == "/controller"]
    assert len(msgs) == 22 and len(ctrl) == 11
    assert {topic for topic, _ in msgs} == {"/tf", "/controller"}
    assert ctrl[0]["winner"] is None and "winner_w" not in ctrl[0]
    assert ctrl[-1]["winner"] == 3 and ctrl[-1]["winner_M"] == [pair, pair]
    assert "winner_c" not in ctrl[-1]
    assert validate_file(path) == []


def test_messages_are_written_in_call_order(tmp_path):
    """Steps held for a batch go out before any other message: a /log event between two
    steps is between them in the file, and so is a pose or a controller message."""
    path = tmp_path / "s.mcap"
    pair = [0.5, 0.25]
    with Recorder(path) as rec:
        for k in range(3):
            rec.tf_and_controller(1.0 * k, 0.0, 0.0, 0.0, pair, None, pair, pair, pair, pair)
            rec.log(1.0 * k + 0.5, "WARNING", "contact with wall", name="contact")
        rec.tf_and_controller(3.0, 0.0, 0.0, 0.0, pair, None, pair, pair, pair, pair)
        rec.pose(3.25, 0.0, 0.0, 0.0)
        rec.tf_and_controller(3.5, 0.0, 0.0, 0.0, pair, None, pair, pair, pair, pair)
        rec.controller_values(3.75, pair, None, pair, pair, pair, pair)
        rec.tf_and_controller(4.0, 0.0, 0.0, 0.0, pair, None, pair, pair, pair, pair)
    order = [(ch.topic, m.log_time) for _, ch, m in
             make_reader(open(path, "rb")).iter_messages(log_time_order=False)]
    assert order == [(topic, k * 10**9 + (500_000_000 if topic == "/log" else 0))
                     for k in range(3) for topic in ("/tf", "/controller", "/log")] + [
        ("/tf", 3_000_000_000), ("/controller", 3_000_000_000), ("/robot/pose", 3_250_000_000),
        ("/tf", 3_500_000_000), ("/controller", 3_500_000_000), ("/controller", 3_750_000_000),
        ("/tf", 4_000_000_000), ("/controller", 4_000_000_000)]


def test_channels_schemas_and_encodings(run):
    path, _ = run
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    topics = {}
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        json_topic = ch.topic == "/controller"
        assert ch.message_encoding == ("json" if json_topic else "protobuf")
        assert schema.encoding == ("jsonschema" if json_topic else "protobuf")
        topics[ch.topic] = schema.name
    assert topics == TOPIC_SCHEMAS
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    assert len(summary.chunk_indexes) > 5


def test_crcs_validate_and_times_are_simulated_ns(run):
    path, counts = run
    n = 0
    with open(path, "rb") as f:
        for _schema, _channel, msg in make_reader(f, validate_crcs=True).iter_messages():
            assert msg.publish_time == msg.log_time
            n += 1
    assert n == sum(counts.values())
    for _topic, _schema, t_s, body in iter_messages(path):
        ts = body["timestamp"] if "timestamp" in body else body["entities"][0]["timestamp"]
        assert ts["sec"] * 1_000_000_000 + ts["nsec"] == round(t_s * 1e9)
        assert 0 <= ts["nsec"] < 1_000_000_000
    with open(path, "rb") as f:  # whole-stream CRCs (chunk + data section)
        assert sum(isinstance(r, Message)
                   for r in StreamReader(f, validate_crcs=True).records) == n


def test_counts_match_summary_statistics(run):
    path, counts = run
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    stats = {summary.channels[c].topic: k for c, k in summary.statistics.channel_message_counts.items()}
    assert stats == counts
    s = summarize(path)
    assert s["complete"] and not s["truncated"] and s["status"] == "complete"
    assert s["message_counts"] == counts
    assert s["message_count"] == s["recovered_messages"] == sum(counts.values())
    assert s["schemas"] == TOPIC_SCHEMAS
    assert s["topics"] == sorted(TOPIC_SCHEMAS)
    assert s["start_time_s"] == 0.0
    assert s["end_time_s"] == pytest.approx(3 * STEPS * DT)  # the final /log message


def test_metadata_round_trips(run):
    path, _ = run
    meta = summarize(path)["metadata"]
    hn = meta["hybridnav"]
    assert hn["config"] == CONFIG
    assert hn["seed"] == 1234
    prov = provenance()
    for key in ("hybridnav", "python", "numpy", "pybullet", "foxglove_sdk", "git_revision"):
        assert hn[key] == prov[key]
        assert isinstance(hn[key], str)  # versions like "2.0" stay strings
    assert meta["result"] == {"reached": True, "steps": STEPS, "note": "synthetic"}


def test_provenance_does_not_import_pybullet():
    code = ("import sys; from hybridnav.recording import provenance, Recorder; "
            "p = provenance(); assert 'pybullet' not in sys.modules; "
            "assert set(p) >= {'hybridnav','python','numpy','pybullet','foxglove_sdk','git_revision'}; "
            "assert all(isinstance(v, str) and v for v in p.values())")
    subprocess.run([sys.executable, "-c", code], cwd=REPO, check=True, timeout=60)


# -- the .partial protocol ------------------------------------------------------------------


def test_final_path_appears_only_on_clean_exit(tmp_path):
    path = tmp_path / "r.mcap"
    with Recorder(path, {"seed": 1}) as rec:
        rec.pose(0.0, 0, 0, 0)
        assert not path.exists()
        assert (tmp_path / "r.mcap.partial").exists()
    assert path.exists() and not (tmp_path / "r.mcap.partial").exists()
    assert summarize(path)["message_counts"] == {"/robot/pose": 1}


def test_exception_leaves_finished_partial_and_no_final_path(tmp_path):
    path = tmp_path / "r.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        with Recorder(path, {}) as rec:
            for k in range(50):
                rec.pose(k * 0.1, k, 0, 0)
            raise RuntimeError("boom")
    assert not path.exists()
    partial = tmp_path / "r.mcap.partial"
    s = summarize(partial)
    assert s["complete"] and s["partial_name"]
    assert s["message_counts"] == {"/robot/pose": 50}


def test_killed_process_leaves_recoverable_partial(tmp_path):
    path = tmp_path / "k.mcap"
    code = textwrap.dedent(f"""
        import os, signal
        from hybridnav.recording import Recorder
        rec = Recorder({str(path)!r}, {{"seed": 7}}, chunk_size=2048)
        rec.__enter__()
        for k in range(3000):
            rec.pose(k * 0.01, k * 0.001, 0.0, 0.0)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, timeout=60)
    assert proc.returncode != 0
    assert not path.exists()
    s = summarize(tmp_path / "k.mcap.partial")
    assert s["truncated"] and not s["complete"]
    assert 2000 < s["recovered_messages"] < 3000  # all but the chunk in progress
    assert s["metadata"]["hybridnav"]["seed"] == 7
    df = read_topic(tmp_path / "k.mcap.partial", "/robot/pose")
    assert len(df) == s["recovered_messages"]
    assert df["pose.position.x"].iloc[-1] == pytest.approx((len(df) - 1) * 0.001)


def test_a_kill_loses_at_most_the_held_steps_and_the_open_chunk(tmp_path):
    """Training steps are held for a batch (STEP_BATCH) before they reach the SDK; a kill
    loses those and the chunk in progress, never anything written before."""
    from hybridnav.recording.writer import STEP_BATCH

    path = tmp_path / "k.mcap"
    code = textwrap.dedent(f"""
        import os, signal
        from hybridnav.recording import Recorder
        rec = Recorder({str(path)!r}, {{"seed": 7}}, chunk_size=2048)
        rec.__enter__()
        p = [0.5, 0.25]
        for k in range(3000):
            rec.tf_and_controller(k * 1.024, k * 0.001, 0.0, 0.0, p, k % 225, p, p, p, p)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    assert subprocess.run([sys.executable, "-c", code], cwd=REPO, timeout=60).returncode != 0
    ctrl = read_topic(tmp_path / "k.mcap.partial", "/controller")
    assert 3000 - STEP_BATCH - 20 < len(ctrl) < 3000  # a 2 KiB chunk holds a few steps
    assert ctrl["winner"].tolist() == [k % 225 for k in range(len(ctrl))]


def test_a_log_that_cannot_be_written_is_a_data_error(tmp_path):
    with pytest.raises(DataError, match="nodir/x.mcap.partial: cannot write the log"):
        Recorder(tmp_path / "nodir" / "x.mcap").open()


def test_write_outside_with_is_an_error(tmp_path):
    rec = Recorder(tmp_path / "x.mcap", {})
    with pytest.raises(RuntimeError, match="not open"):
        rec.pose(0.0, 0, 0, 0)


# -- truncated files ------------------------------------------------------------------------


def _messages_in_complete_chunks(path: Path, cut: int) -> int:
    """Messages in the chunks of a complete file that lie entirely before byte ``cut``."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        n = 0
        for ci in summary.chunk_indexes:
            if ci.chunk_start_offset + ci.chunk_length > cut:
                continue
            f.seek(ci.chunk_start_offset)
            chunk = next(iter(StreamReader(f, skip_magic=True, emit_chunks=True).records))
            assert isinstance(chunk, Chunk)
            n += sum(isinstance(r, Message) for r in breakup_chunk(chunk, validate_crc=True))
    return n


@pytest.fixture(scope="module")
def truncated(run, tmp_path_factory) -> tuple[Path, int]:
    path, _ = run
    data = path.read_bytes()
    cut = int(len(data) * 0.6)
    out = tmp_path_factory.mktemp("trunc") / "cut.mcap"
    out.write_bytes(data[:cut])
    return out, _messages_in_complete_chunks(path, cut)


def test_truncated_file_is_recovered_up_to_last_complete_chunk(truncated, run):
    path, expected = truncated
    s = summarize(path)
    assert s["truncated"] and not s["complete"]
    assert expected > 0
    assert s["recovered_messages"] == expected == sum(s["message_counts"].values())
    assert s["recovered_messages"] < sum(run[1].values())
    assert s["status"].startswith(f"truncated: recovered {expected} messages up to t=")
    assert s["metadata"]["hybridnav"]["config"] == CONFIG
    assert s["end_time_s"] > 0
    # the recovered messages are exactly the first ones of the complete file
    full = list(iter_messages(run[0]))
    got = list(iter_messages(path))
    assert len(got) == expected
    key = sorted((t, tt, json.dumps(m, sort_keys=True)) for t, _s, tt, m in got)
    full_keys = {(t, tt, json.dumps(m, sort_keys=True)) for t, _s, tt, m in full}
    assert set(key) <= full_keys


def test_truncated_at_every_point_never_crashes(run, tmp_path):
    data = run[0].read_bytes()
    out = tmp_path / "c.mcap"
    last = -1
    for frac in (0.001, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999):
        out.write_bytes(data[: max(8, int(len(data) * frac))])
        s = summarize(out)
        assert s["truncated"]
        assert s["recovered_messages"] >= last
        last = s["recovered_messages"]
    out.write_bytes(data[:-1])  # footer magic cut
    assert summarize(out)["truncated"]


def test_corrupt_chunk_stops_recovery(run, tmp_path):
    path = run[0]
    with open(path, "rb") as f:
        ci = make_reader(f).get_summary().chunk_indexes[3]
    data = bytearray(path.read_bytes()[: int(path.stat().st_size * 0.8)])
    mid = ci.chunk_start_offset + ci.chunk_length // 2
    data[mid] ^= 0xFF
    out = tmp_path / "corrupt.mcap"
    out.write_bytes(bytes(data))
    s = summarize(out)
    assert s["truncated"]
    assert s["recovered_messages"] == _messages_in_complete_chunks(path, ci.chunk_start_offset)
    assert "corrupt" in s["problem"]


def test_inspect_truncated_exit_codes(truncated, capsys):
    path, expected = truncated
    assert inspect_main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "truncated" in out
    assert f"recovered {expected} messages" in out
    assert inspect_main([str(path), "--strict"]) == 1
    assert "truncated" in capsys.readouterr().out


def test_read_topic_on_truncated_file(truncated):
    path, _ = truncated
    s = summarize(path)
    df = read_topic(path, "/controller")
    assert len(df) == s["message_counts"]["/controller"]


# -- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize("content", [b"", b"hello world, not an mcap file\n" * 10, b"\x89MCAP0"])
def test_non_mcap_file_is_a_data_error(tmp_path, content, capsys):
    p = tmp_path / "bad.mcap"
    p.write_bytes(content)
    with pytest.raises(DataError, match="bad.mcap"):
        summarize(p)
    with pytest.raises(DataError):
        read_topic(p, "/tf")
    assert issubclass(DataError, UserError)
    assert inspect_main([str(p)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hybridnav: error: ") and "bad.mcap" in err
    assert err.count("\n") == 1


def test_missing_file_is_a_data_error(tmp_path, capsys):
    p = tmp_path / "nope.mcap"
    with pytest.raises(DataError, match="nope.mcap"):
        summarize(p)
    assert inspect_main([str(p)]) == 2
    assert "nope.mcap" in capsys.readouterr().err


# -- tables ---------------------------------------------------------------------------------


def test_read_topic_columns_and_rows(run):
    path, counts = run
    df = read_topic(path, "/controller")
    assert len(df) == counts["/controller"]
    assert list(df.columns[:3]) == ["t_s", "timestamp.sec", "timestamp.nsec"]
    for col in ("u_p.0", "u_p.1", "winner", "winner_w.0", "winner_M.1.0", "c_p.0", "c_p.1",
                "c_o.0", "c_o.1", "c.0", "c.1", "wheel_speeds_m_s.0", "wheel_speeds_m_s.1"):
        assert col in df.columns, col
    assert df["t_s"].iloc[5] == pytest.approx(5 * DT)
    assert df["winner"].iloc[20] == 20 % 17
    assert df["c_o.1"].iloc[2] == pytest.approx(-0.02)

    tf = read_topic(path, "/tf")
    assert len(tf) == counts["/tf"]
    assert {"translation.x", "translation.y", "rotation.z", "rotation.w",
            "parent_frame_id", "child_frame_id"} <= set(tf.columns)
    yaw = 2 * tf["rotation.z"].iloc[10] / abs(tf["rotation.z"].iloc[10]) * math.acos(
        tf["rotation.w"].iloc[10])
    assert yaw == pytest.approx(0.02 * 11)

    scene = read_topic(path, "/scene")
    assert len(scene) == 2
    ents = json.loads(scene["entities"].iloc[0])  # lists of dicts stay JSON strings
    assert {e["id"] for e in ents} == {"wall-0", "robot", "goal"}
    assert json.loads(scene["deletions"].iloc[1])[0]["id"] == "wall-0"


def test_unknown_topic_lists_available(run):
    with pytest.raises(DataError, match="topics available: /controller, /log"):
        read_topic(run[0], "/nope")


def test_scene_entities_are_foxglove_primitives(run):
    msgs = [m for t, _s, _tt, m in iter_messages(run[0], ["/scene"])]
    ents = {e["id"]: e for e in msgs[0]["entities"]}
    assert len(ents["wall-0"]["cubes"]) == 1 and not ents["wall-0"]["cylinders"]
    cube = ents["wall-0"]["cubes"][0]
    assert cube["size"] == {"x": 1.0, "y": 0.02, "z": 0.05}
    assert cube["pose"]["position"]["z"] == pytest.approx(0.025)  # default z = height / 2
    assert cube["pose"]["orientation"]["z"] == pytest.approx(math.sin(0.15))
    cyl = ents["robot"]["cylinders"][0]
    assert cyl["bottom_scale"] == cyl["top_scale"] == 1.0
    assert ents["goal"]["spheres"][0]["color"]["a"] == 0.6
    assert ents["goal"]["metadata"] == [{"key": "role", "value": "goal"}]
    assert msgs[1]["deletions"][0]["type"] == 0


def test_laser_scan_places_sensors_on_a_regular_grid(run):
    msg = next(m for _t, _s, _tt, m in iter_messages(run[0], ["/sensors/ir"]))
    ranges, inten = msg["ranges"], msg["intensities"]
    assert len(ranges) == len(inten)
    assert msg["frame_id"] == "robot"
    n = len(ranges)
    step = (msg["end_angle"] - msg["start_angle"]) / (n - 1)
    found = {}
    for b, r in enumerate(ranges):
        if r:
            found[round(math.degrees(msg["start_angle"] + b * step))] = (r, inten[b])
    expected = {round(math.degrees(a)): (0.01 * (i + 1), 100.0 + i)
                for i, a in enumerate(IR_ANGLES)}
    assert found.keys() == expected.keys()
    for k, (r, v) in expected.items():
        assert found[k][0] == pytest.approx(r) and found[k][1] == v


def test_log_levels_and_non_finite_controller_values(tmp_path):
    path = tmp_path / "l.mcap"
    with Recorder(path, {}) as rec:
        for i, lvl in enumerate(["DEBUG", "INFO", "WARNING", "ERROR", "FATAL", "weird"]):
            rec.log(i, lvl, f'msg "{lvl}"\n', name="test")
        rec.controller_values(1.0, u_p=[float("nan"), 1.0], winner=None, c_p=[0, 0],
                              c_o=[float("inf"), 0], c=[0, 0], wheel_speeds_m_s=[0, 0])
        with pytest.raises(ValueError):
            rec.pose(1.0, float("nan"), 0, 0)
        with pytest.raises(ValueError):
            rec.pose(-1.0, 0, 0, 0)
    logs = read_topic(path, "/log")
    assert logs["level"].tolist() == [1, 2, 3, 4, 5, 0]
    assert logs["message"].iloc[2] == 'msg "WARNING"\n'
    ctrl = next(m for _t, _s, _tt, m in iter_messages(path, ["/controller"]))
    assert ctrl["u_p"] == [None, 1.0] and ctrl["c_o"] == [None, 0]
    assert validate_file(path) == []


# -- inspect --------------------------------------------------------------------------------


def test_inspect_prints_summary(run, capsys):
    path, counts = run
    assert inspect_main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "status:     complete" in out
    for topic, schema in TOPIC_SCHEMAS.items():
        line = next(ln for ln in out.splitlines() if ln.startswith(topic + " "))
        assert schema in line and line.split()[-1] == str(counts[topic])
    assert "seed: 1234" in out and "git_revision" in out
    assert "truncated" not in out


def test_inspect_json(run, capsys):
    path, counts = run
    assert inspect_main([str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["message_counts"] == counts and doc["complete"] is True


def test_inspect_csv_export(run, tmp_path, capsys):
    path, counts = run
    out = tmp_path / "ctrl.csv"
    assert inspect_main([str(path), "--topic", "/controller", "--csv", str(out)]) == 0
    assert f"wrote {counts['/controller']} rows" in capsys.readouterr().out
    import pandas as pd

    df = pd.read_csv(out)
    assert len(df) == counts["/controller"]
    assert {"t_s", "c_p.0", "c_p.1", "c_o.0", "c.1", "u_p.0"} <= set(df.columns)
    assert sorted(os.listdir(tmp_path)) == ["ctrl.csv"]  # no temp file left behind
    assert inspect_main([str(path), "--topic", "/nope", "--csv", str(tmp_path / "x.csv")]) == 2
    assert "topics available" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_inspect_validate_and_usage(run, capsys):
    assert inspect_main([str(run[0]), "--validate"]) == 0
    assert "every message matches its schema" in capsys.readouterr().out
    assert inspect_main([]) == 2
    assert inspect_main([str(run[0]), "--csv", "x.csv"]) == 2


def test_module_is_runnable(run, tmp_path):
    cut = tmp_path / "copy.mcap"
    shutil.copy(run[0], cut)
    proc = subprocess.run([sys.executable, "-m", "hybridnav.recording", str(cut)],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "foxglove.SceneUpdate" in proc.stdout
    assert "RuntimeWarning" not in proc.stderr


def test_repair_truncated_file(truncated, tmp_path, capsys):
    path, expected = truncated
    out = tmp_path / "fixed.mcap"
    assert inspect_main([str(path), "--repair", str(out)]) == 0
    assert f"wrote {expected} messages" in capsys.readouterr().out
    s = summarize(out)
    assert s["complete"] and s["message_count"] == expected
    assert s["metadata"]["hybridnav"]["config"] == CONFIG
    assert validate_file(out) == []


def test_layout_refers_to_recorded_topics():
    layout = json.loads((REPO / "workflow/foxglove/hybridnav-layout.json").read_text())
    cfg = layout["configById"]
    three_d = next(v for k, v in cfg.items() if k.startswith("3D!"))
    assert three_d["followTf"] == "world"
    assert set(three_d["topics"]) == {"/scene", "/tf", "/robot/pose", "/sensors/ir"}
    plot = next(v for k, v in cfg.items() if k.startswith("Plot!"))
    assert [p["value"] for p in plot["paths"]] == [
        f"/controller.{f}[{i}]" for f in ("c_p", "c_o", "c") for i in (0, 1)]
    log = next(v for k, v in cfg.items() if k.startswith("RosOut!"))
    assert log["topicToRender"] == "/log"

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(cfg)


def test_every_khepera_sensor_gets_its_own_bin_in_the_ir_scan(tmp_path):
    # The two rear sensors both face 180°: drawn on one bearing, one reading was lost.
    from hybridnav.core.robot import load_robot
    from hybridnav.experiments.logging import scan_angles

    ir = load_robot(REPO / "configs" / "robots" / "khepera.yaml").ir
    angles = scan_angles(ir.directions_deg, ir.positions_deg)
    assert [round(math.degrees(a), 6) for a in angles[:6]] == list(ir.directions_deg[:6])
    rear = [i for i, d in enumerate(ir.directions_deg) if d == 180]
    left, right = sorted(rear, key=lambda i: -ir.positions_deg[i])  # left: position > 0
    assert math.degrees(angles[left]) < 180 < math.degrees(angles[right])
    path = tmp_path / "scan.mcap"
    with Recorder(path) as rec:
        rec.laser_scan(0.0, [0.01 * (i + 1) for i in range(8)], angles, [100.0 + i for i in range(8)])
    msg = next(m for _t, _s, _tt, m in iter_messages(path, ["/sensors/ir"]))
    step = (msg["end_angle"] - msg["start_angle"]) / (len(msg["ranges"]) - 1)
    got = {round(msg["intensities"][b]): msg["start_angle"] + b * step
           for b, r in enumerate(msg["ranges"]) if r}
    assert sorted(got) == [100 + i for i in range(8)]  # all eight readings are in the scan
    for i, a in enumerate(angles):
        assert got[100 + i] == pytest.approx(a, abs=math.radians(0.25))
    assert len(msg["ranges"]) == 57  # a 5° grid from -90° to 190°, not 721 bins


def test_scan_angles_fans_any_shared_bearing_and_leaves_distinct_ones():
    from hybridnav.experiments.logging import SHARED_BEARING_FAN_DEG, scan_angles

    assert scan_angles([0, 90], [0, 90]) == [0.0, math.radians(90)]
    three = [math.degrees(a) for a in scan_angles([0, 0, 0], [-20, 20, 0])]
    f = SHARED_BEARING_FAN_DEG
    assert three == pytest.approx([-f, f, 0.0])  # the one at -20° (right) goes right of 0°
