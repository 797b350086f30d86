"""Benchmark the MCAP recorder: messages/s and bytes/message.

Writes N simulated control steps, each with one /controller, one /robot/pose and one /tf
message (3 N messages; default N = 100,000 as in a training run), optionally plus an IR
/sensors/ir scan every step (--scan), and reports wall time, messages/s, microseconds per
message and compressed bytes per message. ``--step-api`` writes each step as a training
log does instead: ``Recorder.tf_and_controller`` (/tf and /controller, 2 N messages).

    python benchmarks/perf/bench_recording.py [--steps 100000] [--scan] [--step-api] [--out FILE]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from hybridnav.recording import Recorder, provenance  # noqa: E402

IR_ANGLES = [math.radians(a) for a in (-90, -45, -10, 10, 45, 90, 170, -170)]


def run(steps: int, out: Path, scan: bool, dt: float = 0.01, step_api: bool = False) -> dict[str, float]:
    x = y = th = 0.0
    n_msgs = 0
    t0 = time.perf_counter()
    with Recorder(out, {"benchmark": "bench_recording", "steps": steps, **provenance()}) as rec:
        t_open = time.perf_counter()
        for k in range(steps):
            t = k * dt
            vl = 0.05 + 0.01 * math.sin(0.001 * k)
            vr = 0.05 + 0.01 * math.cos(0.0013 * k)
            v, w = 0.5 * (vl + vr), (vr - vl) / 0.053
            x += v * math.cos(th) * dt
            y += v * math.sin(th) * dt
            th += w * dt
            alpha = math.atan2(1.0 - y, 1.0 - x) - th
            d = math.hypot(1.0 - x, 1.0 - y)
            if step_api:  # what a logged training step calls (written in batches)
                rec.tf_and_controller(t, x, y, th, (alpha, d), k % 97, [vl, vr],
                                      [0.0, 0.001 * (k % 7)], [vl, vr + 0.001 * (k % 7)],
                                      (vl, vr), [alpha + 0.01, d - 0.02],
                                      [[0.1, 0.2], [0.3, 0.4]], None)
                n_msgs += 2
            else:
                rec.controller_values(t, u_p=[alpha, d], winner=k % 97, winner_w=[alpha + 0.01, d - 0.02],
                                      winner_M=[[0.1, 0.2], [0.3, 0.4]], c_p=[vl, vr],
                                      c_o=[0.0, 0.001 * (k % 7)], c=[vl, vr + 0.001 * (k % 7)],
                                      wheel_speeds_m_s=[vl, vr])
                rec.pose(t, x, y, th)
                rec.frame_transform(t, x, y, th)
                n_msgs += 3
            if scan:
                rec.laser_scan(t, [0.01 * (i + 1) for i in range(8)], IR_ANGLES,
                               [100.0 + i + (k % 13) for i in range(8)])
                n_msgs += 1
        t_loop = time.perf_counter()
    t1 = time.perf_counter()
    size = out.stat().st_size
    return {
        "steps": steps,
        "messages": n_msgs,
        "seconds": t1 - t0,
        "loop_seconds": t_loop - t_open,
        "messages_per_s": n_msgs / (t1 - t0),
        "us_per_message": (t1 - t0) / n_msgs * 1e6,
        "bytes": size,
        "bytes_per_message": size / n_msgs,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--scan", action="store_true", help="also write one IR scan per step")
    ap.add_argument("--out", type=Path, default=None, help="keep the file here")
    ap.add_argument("--step-api", action="store_true",
                    help="write each step with Recorder.tf_and_controller (as a training log)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "bench.mcap"
        # a short run first: the one-off costs of a process's first log (the SDK's set-up,
        # numba's cache load for the compiled encoder) stay out of the figures, as in a
        # DAG job, where the simulator's kernels have loaded numba before the log starts
        run(200, Path(tmp) / "warm.mcap", args.scan, step_api=args.step_api)
        r = run(args.steps, out, args.scan, step_api=args.step_api)
        what = ("tf + controller" if args.step_api else "controller + pose + tf") + (
            " + ir scan" if args.scan else "")
        what += ", tf_and_controller" if args.step_api else ", one call per message"
        print(f"{r['messages']:,} messages ({what}, {r['steps']:,} steps) in "
              f"{r['seconds']:.2f} s (loop {r['loop_seconds']:.2f} s)")
        print(f"  {r['messages_per_s']:,.0f} messages/s, {r['us_per_message']:.2f} us/message")
        print(f"  {r['bytes'] / 1e6:.2f} MB, {r['bytes_per_message']:.1f} bytes/message")
        if args.out is None:
            os.unlink(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
