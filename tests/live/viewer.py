"""A minimal Foxglove WebSocket viewer for the tests: the protocol as the Foxglove app speaks it.

It offers the SDK's subprotocol (`foxglove.sdk.v1`) and the original spec's
(`foxglove.websocket.v1`, https://github.com/foxglove/ws-protocol/blob/main/docs/spec.md): the
server sends `serverInfo` and `advertise` (JSON text), the viewer sends `subscribe`, the
server sends each message as binary `messageData`: opcode 1, u32 subscription id, u64
log time (ns), payload, little-endian. Payloads are decoded with the schema the server
advertised (a protobuf FileDescriptorSet, base64), as the app does: nothing of the
cell's own code is used to read them.
"""

from __future__ import annotations

import base64
import json
import struct
from dataclasses import dataclass, field

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
OP_MESSAGE_DATA = 1


@dataclass
class Received:
    topic: str
    log_time_ns: int
    message: object  # the decoded protobuf message
    size: int  # payload bytes


@dataclass
class Viewer:
    url: str
    max_queue: int = 16  # frames the client buffers before it stops reading the socket (1: a stalled viewer)
    keepalive: bool = True  # pings the server; False: a stalled viewer stays connected however long it stalls
    server_info: dict = field(default_factory=dict)
    channels: dict[int, dict] = field(default_factory=dict)  # channel id -> advertised channel
    statuses: list[dict] = field(default_factory=list)

    def __post_init__(self):
        self._connection = connect(self.url, subprotocols=SUBPROTOCOLS, max_size=None, open_timeout=10,
                                   max_queue=self.max_queue, **({} if self.keepalive else {"ping_interval": None}))
        self.ws = self._connection.__enter__()
        self.server_info = self._json()
        assert self.server_info["op"] == "serverInfo", self.server_info
        self._classes: dict[int, type] = {}
        self._subscriptions: dict[int, int] = {}  # subscription id -> channel id

    def _json(self, timeout: float = 10.0) -> dict:
        text = self.ws.recv(timeout=timeout)
        assert isinstance(text, str), "expected a JSON text message"
        return json.loads(text)

    def _note(self, message: dict) -> None:
        if message["op"] == "advertise":
            for channel in message["channels"]:
                self.channels[channel["id"]] = channel
        elif message["op"] == "status":
            self.statuses.append(message)

    def wait_for_topics(self, topics, timeout: float = 10.0) -> None:
        """Read advertisements until every topic in `topics` is advertised."""
        while not set(topics) <= {c["topic"] for c in self.channels.values()}:
            self._note(self._json(timeout))

    def subscribe_all(self) -> None:
        subscriptions = []
        for channel_id in self.channels:
            sub_id = len(self._subscriptions) + 1
            self._subscriptions[sub_id] = channel_id
            subscriptions.append({"id": sub_id, "channelId": channel_id})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def _decoder(self, channel: dict) -> type:
        assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf", channel
        files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
        pool = descriptor_pool.DescriptorPool()
        for proto in files.file:
            pool.Add(proto)
        return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))

    def decode(self, data: bytes) -> Received:
        assert data[0] == OP_MESSAGE_DATA, f"opcode {data[0]}"
        sub_id, log_time_ns = struct.unpack_from("<IQ", data, 1)
        channel = self.channels[self._subscriptions[sub_id]]
        cls = self._classes.get(channel["id"])
        if cls is None:
            cls = self._classes[channel["id"]] = self._decoder(channel)
        payload = data[13:]
        return Received(channel["topic"], log_time_ns, cls.FromString(payload), len(payload))

    def receive(self, timeout: float) -> Received | dict | None:
        """The next message: decoded data, a JSON control message, or None after `timeout` s of silence."""
        try:
            raw = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return None
        if isinstance(raw, bytes):
            return self.decode(raw)
        message = json.loads(raw)
        self._note(message)
        return message

    def drain(self, idle_s: float = 1.0, limit: int = 100_000) -> list[Received]:
        """Everything until the server is silent for `idle_s` or closes the connection."""
        from websockets.exceptions import ConnectionClosed

        out = []
        try:
            while len(out) < limit:
                item = self.receive(idle_s)
                if item is None:
                    break
                if isinstance(item, Received):
                    out.append(item)
        except ConnectionClosed:
            pass
        return out

    def close(self) -> None:
        self._connection.__exit__(None, None, None)


def main(argv: list[str]) -> int:
    """`python tests/live/viewer.py URL`: subscribe to every channel, read until the server closes,
    print what came per topic (JSON). A bench's viewer, in a process of its own."""
    import sys
    import time

    from websockets.exceptions import ConnectionClosed

    for _ in range(200):
        try:
            viewer = Viewer(argv[0])
            break
        except OSError:
            time.sleep(0.05)
    else:
        print(f"no server at {argv[0]}", file=sys.stderr)
        return 2
    message = viewer._json()
    viewer._note(message)
    viewer.subscribe_all()
    counts: dict[str, list[int]] = {}
    try:
        while True:
            raw = viewer.ws.recv()
            if isinstance(raw, bytes):
                sub_id = struct.unpack_from("<I", raw, 1)[0]
                topic = viewer.channels[viewer._subscriptions[sub_id]]["topic"]
                entry = counts.setdefault(topic, [0, 0])
                entry[0] += 1
                entry[1] += len(raw)
    except ConnectionClosed:
        pass
    print(json.dumps({topic: {"messages": n, "bytes": b} for topic, (n, b) in sorted(counts.items())}))
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main(sys.argv[1:]))
