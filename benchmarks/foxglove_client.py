"""A minimal client of the Foxglove WebSocket protocol (subprotocol ``foxglove.sdk.v1``, as
foxglove-sdk's server speaks it): the channels a server advertises, subscriptions, and the
messages it sends (binary opcode 0x01: subscription id uint32, log time uint64 ns, payload;
little-endian). What the tests and the benchmark use to check the viewer (nodes/viewer.py)
without the Foxglove app; ROS-free (websockets' synchronous client).

    with Client("ws://127.0.0.1:8765") as c:
        c.subscribe("/joint_states", "/learner/best")
        for topic, log_time, cdr in c.messages(): ...
"""
from __future__ import annotations

import json
import struct
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01
TIME = 0x02


class Client:
    """One connection. ``channels``: topic -> the advertised channel (id, topic, encoding,
    schemaName, schema, schemaEncoding), read at connect until ``channels_expected`` came (or
    ``timeout`` s). ``max_queue`` frames are buffered before the connection stops reading from
    its socket: a client that never calls ``messages`` stalls the server's sends to it;
    ``sock``: a socket connected already (one with a small receive buffer, say)."""

    def __init__(self, url: str, channels_expected: int = 1, timeout: float = 10.0,
                 max_queue: int = 16, sock=None):
        # proxy=None: a proxy from the environment is never asked for a loopback server
        # entered as a context manager: websockets 14+ warns of a bare connect()
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], proxy=None, max_size=None,
                          max_queue=max_queue, ping_interval=None, open_timeout=timeout,
                          sock=sock).__enter__()
        self.server_info: dict = {}
        self.channels: dict[str, dict] = {}
        self.by_subscription: dict[int, str] = {}
        self.times: list[int] = []
        deadline = time.monotonic() + timeout
        while len(self.channels) < channels_expected and time.monotonic() < deadline:
            try:
                frame = self.ws.recv(timeout=max(0.01, deadline - time.monotonic()))
            except TimeoutError:
                break
            self._control(frame)

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.ws.close()

    def _control(self, frame) -> None:
        if isinstance(frame, str):
            m = json.loads(frame)
            if m.get("op") == "serverInfo":
                self.server_info = m
            elif m.get("op") == "advertise":
                self.channels.update({c["topic"]: c for c in m["channels"]})

    def subscribe(self, *names: str) -> None:
        """Subscribe to the channels of these topics (KeyError for one not advertised)."""
        subs = []
        for name in names:
            sid = len(self.by_subscription) + 1
            self.by_subscription[sid] = name
            subs.append({"id": sid, "channelId": self.channels[name]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def messages(self, timeout: float = 60.0):
        """(topic, log time ns, payload) of every message until the server closes the
        connection, or until ``timeout`` s without any frame; the server's time messages go
        to ``times``."""
        while True:
            try:
                frame = self.ws.recv(timeout=timeout)
            except (ConnectionClosed, TimeoutError):
                return
            if isinstance(frame, str):
                self._control(frame)
            elif frame[0] == MESSAGE_DATA:
                sid, log_time = struct.unpack_from("<IQ", frame, 1)
                yield self.by_subscription[sid], log_time, bytes(frame[13:])
            elif frame[0] == TIME:
                self.times.append(struct.unpack_from("<Q", frame, 1)[0])
