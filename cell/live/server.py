"""The Foxglove WebSocket server a live view runs on (the Foxglove SDK's own, implemented natively).

Read-only by construction: it advertises no capability at all, so the SDK answers a
viewer's attempt to publish, call a service or set a parameter with an error status and
never hands it to the cell. Each viewer has its own bounded backlog in the SDK: when a
viewer reads slower than the cell sends, the SDK drops that viewer's oldest messages
(never blocking the sender); the other viewers are not affected.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from typing import Any

import foxglove
import foxglove.channels

from cell.live.address import is_loopback

#: Messages the SDK buffers per viewer before it drops that viewer's oldest one. At a
#: camera frame's few messages this is about a second of a 30 frames/s job.
DEFAULT_BACKLOG = 128
#: How long the job waits for the SDK to close its viewers' connections. The SDK's stop waits
#: for every viewer to take what was being sent to it: a viewer that stopped reading (a frozen
#: laptop with its socket open) would hold the job's end for as long as it stays connected.
STOP_WAIT_S = 2.0


class LiveStartError(OSError):
    """The server could not listen where it was asked to (address in use, unknown host)."""

    component = "live view"  # what the operator\'s fault sentence names


class _Viewers:
    """The SDK's server listener: who watches what (subscriptions only; every other
    callback needs a capability this server does not advertise)."""

    def __init__(self):
        self._lock = threading.Lock()
        self.subscriptions: dict[int, set[str]] = {}
        self.seen: set[int] = set()
        self.first = threading.Event()  # set at the first subscription of any viewer

    def on_subscribe(self, client, channel) -> None:
        with self._lock:
            self.seen.add(client.id)
            self.subscriptions.setdefault(client.id, set()).add(channel.topic)
        self.first.set()

    def on_unsubscribe(self, client, channel) -> None:
        with self._lock:
            topics = self.subscriptions.get(client.id)
            if topics is not None:
                topics.discard(channel.topic)
                if not topics:
                    del self.subscriptions[client.id]


class _SdkLog(logging.Handler):
    """Keeps what the SDK reports (viewers whose outbox overflowed, refused requests) for
    the job's events instead of letting it print over the dashboard."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.lines: deque[str] = deque(maxlen=20)

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(record.getMessage())


class LiveServer:
    """A Foxglove WebSocket server on `host:port` (port 0: any free one) with its own context."""

    def __init__(self, host: str, port: int, *, name: str = "cell", backlog: int = DEFAULT_BACKLOG):
        self.viewers = _Viewers()
        self.sdk_log = _SdkLog()
        sdk_logger = logging.getLogger("foxglove")
        self._logger_was = (sdk_logger.level, sdk_logger.propagate)
        sdk_logger.addHandler(self.sdk_log)
        sdk_logger.setLevel(logging.INFO)
        sdk_logger.propagate = False
        self.context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port, capabilities=[], services=None,
                                                 server_listener=self.viewers, context=self.context,
                                                 message_backlog_size=backlog)
        except Exception as exc:  # the SDK raises its own error type for bind failures
            self._restore_logger()
            raise LiveStartError(f"--live {host}:{port}: cannot listen there: {exc}") from None
        self.host = host
        self.port = self._server.port
        self.backlog = backlog
        self._channels: dict[str, Any] = {}
        self.left_open = False  # the SDK was still closing a viewer's connection when stop() gave up

    @property
    def address(self) -> str:
        return f"[{self.host}]:{self.port}" if ":" in self.host else f"{self.host}:{self.port}"

    @property
    def loopback_only(self) -> bool:
        return is_loopback(self.host)

    @property
    def fell_behind(self) -> list[str]:
        """The SDK's notes that a viewer's backlog was full (it says so at most every 30 s)."""
        return [line for line in self.sdk_log.lines if "full" in line]

    def url(self) -> str:
        return f"ws://{self.address}"

    def channel(self, topic: str, message_type: type) -> Any:
        """The SDK's typed channel for `message_type` (a `foxglove.messages` class) on `topic`,
        made on first use and advertised to every viewer from then on."""
        found = self._channels.get(topic)
        if found is None:
            found = getattr(foxglove.channels, message_type.__name__ + "Channel")(topic, context=self.context)
            self._channels[topic] = found
        return found

    def stop(self, wait_s: float = STOP_WAIT_S) -> None:
        """Stop serving: at most `wait_s` for the SDK to close the viewers' connections (it goes on
        closing them in the background past that, in a daemon thread that cannot hold the process)."""
        stopping = threading.Thread(target=self._server.stop, name="live-server-stop", daemon=True)
        stopping.start()
        stopping.join(wait_s)
        self.left_open = stopping.is_alive()
        self._restore_logger()

    def _restore_logger(self) -> None:
        sdk_logger = logging.getLogger("foxglove")
        sdk_logger.removeHandler(self.sdk_log)
        sdk_logger.setLevel(self._logger_was[0])
        sdk_logger.propagate = self._logger_was[1]
