"""A live view of a run (``--live``): the Foxglove SDK's WebSocket server on 127.0.0.1.

A :class:`~hybridnav.recording.Recorder` given a :class:`LiveServer` logs on the server's
context, so every message goes to the MCAP file and to the connected Foxglove app alike.
"""

from __future__ import annotations

import sys
import threading
import time

import foxglove
from foxglove.websocket import Capability

from hybridnav.core.errors import UserError

HOST = "127.0.0.1"  # localhost only, never any other address


class LiveServer:
    """Serve runs on ``ws://127.0.0.1:port`` (``port`` 0: any free one) until :meth:`stop`.

    ``wait_s``: before the first run, wait up to this long (s) for a client to subscribe,
    so the app sees the run from its start. ``speed``: simulated seconds per wall-clock
    second (0: as fast as the run goes). Neither changes a result (time is simulated).
    """

    def __init__(self, port: int = 8765, *, wait_s: float = 60.0, speed: float = 0.0,
                 out=sys.stderr) -> None:
        if not 0 <= port <= 65535:
            raise UserError(f"--live: port {port} (allowed: 0..65535)")
        if wait_s < 0 or speed < 0:
            raise UserError(f"--live-wait {wait_s}, --live-speed {speed} (allowed: >= 0)")
        self.context = foxglove.Context()
        self.wait_s, self.speed, self.out = float(wait_s), float(speed), out
        self._channels: set = set()  # the channel ids some client subscribed to
        self._last_subscribe = 0.0
        self._changed = threading.Condition()  # guards both; notified on each subscription
        self._waited, self._start, self._last = False, (0.0, 0), -1
        try:
            self.server = foxglove.start_server(
                name="hybridnav", host=HOST, port=port, context=self.context,
                capabilities=[Capability.Time], server_listener=self,
                message_backlog_size=1 << 16)  # a slow client loses nothing of a short run
        except Exception as e:  # noqa: BLE001 - the SDK's error, e.g. for a port in use
            raise UserError(f"--live {port}: cannot serve on {HOST}:{port} "
                            f"({str(e).splitlines()[0] if str(e) else type(e).__name__})") from None
        self.port = self.server.port
        self._say(f"serving the run on ws://{HOST}:{self.port} (Foxglove: Open connection, "
                  "Foxglove WebSocket)")

    def on_subscribe(self, client, channel) -> None:  # the SDK's ServerListener
        with self._changed:
            self._channels.add(channel.id)
            self._last_subscribe = time.monotonic()
            self._changed.notify_all()

    def _say(self, what: str) -> None:
        print(f"live: {what}", file=self.out, flush=True)

    def wait_for_client(self, n_channels: int = 0, quiet_s: float = 0.5,
                        settle_s: float = 10.0) -> None:
        """Before the first run only: wait up to ``wait_s`` for a subscription, then for
        the client's other subscriptions: until all ``n_channels`` advertised channels
        are subscribed, or no new subscription came for ``quiet_s`` (an app subscribes
        only to what its panels show), at most ``settle_s`` in all."""
        if self._waited:
            return
        self._waited = True
        with self._changed:
            if self.wait_s > 0 and not self._channels:
                self._say(f"waiting up to {self.wait_s:g} s for a client")
            if not self._changed.wait_for(lambda: self._channels, self.wait_s):
                self._say("no client yet; the run starts")
                return
            end = time.monotonic() + settle_s
            while not (n_channels and len(self._channels) >= n_channels):
                now = time.monotonic()
                left = min(self._last_subscribe + quiet_s, end) - now
                if left <= 0:  # quiet for quiet_s, or settle_s in all
                    return
                self._changed.wait(left)

    def tick(self, ns: int) -> None:
        """Simulated time ``ns`` reached: tell the clients, and keep to ``speed``."""
        self.server.broadcast_time(ns)
        if self.speed > 0:
            now = time.monotonic()
            if ns < self._last or self._last < 0:  # a run starts (again from t = 0)
                self._start = (now, ns)
            self._last = ns
            ahead = (ns - self._start[1]) / 1e9 / self.speed - (now - self._start[0])
            if ahead > 0:
                time.sleep(ahead)

    def stop(self) -> None:
        self.server.stop()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
