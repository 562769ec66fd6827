"""The loop's side of the live view: hand-offs that never wait, and one thread that builds and sends.

The supervisor's loop only appends a reference to a value it already has to a bounded
queue (drop the oldest when full, counted), so a viewer can never make the tracker wait.
The `cell-live` thread turns the values into Foxglove messages (the log's own builders for
the log's channels, `cell.live.extras` for the live-only ones) and hands them to the SDK,
which sends them to each subscribed viewer from its own threads, with a bounded backlog
per viewer. Nothing is built for a channel no viewer subscribes to.

Images (colour, depth, kept mask) go out at most `image_hz` times a second: the rest of a
frame (line, transforms, grippers, cloud, tube) goes out every frame. Colour goes out as a
`RawImage` of the camera's own bytes, the YUYV the log holds (a frame from a camera that
delivered BGR, or from a log of one: bgr8), so nothing is encoded for a viewer.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from foxglove.messages import FrameTransform, Log, RawImage, SceneUpdate

from cell.joblog import channels as ch
from cell.joblog import foxglove as fx
from cell.live import extras
from cell.live.feed_defaults import DEFAULT_IMAGE_HZ
from cell.live.server import LiveServer
from cell.values import Calibration, Frame, GripperReply, Shape

#: Values waiting for the live thread; past this the oldest is dropped (about two
#: seconds of a 60 frames/s job, a few references each: no image is copied here).
DEFAULT_QUEUE = 512
#: The base -> camera transform is sent again this often, for a viewer that joins late.
TF_PERIOD_S = 1.0

COLOR, DEPTH, TF, SHAPE_LINE, EVENTS = ch.COLOR, ch.DEPTH, ch.TF, ch.SHAPE_LINE, ch.EVENTS
#: the supervisor's state changes as Log lines (the log keeps them in its own cell.Transition schema)
STATE = "/live/state"
#: (topic, message type) of every channel a live view serves; the log's first, same topics and schemas as a log
#: of a YUYV camera's
CHANNELS = ((COLOR, RawImage), (DEPTH, RawImage), (TF, FrameTransform), (SHAPE_LINE, SceneUpdate), (EVENTS, Log),
            (STATE, Log)) + extras.CHANNELS


@dataclass
class LiveCounts:
    """What the live view did; read at the end of the job (the live thread writes it)."""

    offered: int = 0  # values the loop handed over
    dropped: int = 0  # values dropped because the live thread was behind (queue full)
    images_skipped: int = 0  # frames whose images were not sent, to keep to image_hz
    images_sent: int = 0  # frames whose images were sent
    messages: int = 0  # messages handed to the SDK (each goes to every viewer subscribed to it)
    busy_s: float = 0.0  # CPU time of the live thread (building, handing to the SDK): what it can take from the loop
    errors: int = 0
    first_error: str = ""
    topics: dict[str, int] = field(default_factory=dict)


class LiveFeed:
    """Offers the job's values to a LiveServer's viewers; `close()` once at the end."""

    def __init__(self, server: LiveServer, *, image_hz: float = DEFAULT_IMAGE_HZ, queue_size: int = DEFAULT_QUEUE,
                 monotonic: Callable[[], float] = time.monotonic):
        if not image_hz > 0:
            raise ValueError(f"image_hz must be positive, got {image_hz}")
        self.server = server
        self.image_period_s = 1.0 / image_hz
        self.counts = LiveCounts()
        self._monotonic = monotonic
        self._t0_wall_ns, self._t0_mono_ns = time.time_ns(), time.monotonic_ns()
        self._items: deque = deque()
        self._limit = queue_size
        self._wake = threading.Condition()
        self._closing = False
        self._next_image_s = -1.0
        self._image_frame: int | None = None
        self._frame_time: tuple[int | None, int | None] = (None, None)  # the last frame: index, given log time
        self._camera_tf: tuple | None = None  # (parent, child, rotation, translation_m): base -> colour
        self._depth_tf: tuple | None = None  # colour -> depth, and the key it was sent for
        self._next_tf_s = 0.0
        self._channels = {topic: server.channel(topic, kind) for topic, kind in CHANNELS}
        self._thread = threading.Thread(target=self._run, name="cell-live", daemon=True)
        self._thread.start()

    # -- the loop's side: never blocks, never builds ------------------------------------------
    def _now_ns(self) -> int:
        return self._t0_wall_ns + (time.monotonic_ns() - self._t0_mono_ns)

    def _offer(self, kind: str, value: Any, log_time_ns: int | None = None) -> None:
        with self._wake:
            self.counts.offered += 1
            if len(self._items) >= self._limit:
                self._items.popleft()
                self.counts.dropped += 1
            self._items.append((kind, self._now_ns() if log_time_ns is None else log_time_ns, value))
            self._wake.notify()

    def calibration(self, calibration: Calibration, log_time_ns: int | None = None) -> None:
        cam_to_base = np.asarray(calibration.cam_to_base, dtype=np.float64)
        if np.isfinite(cam_to_base).all():  # kept here, not queued: it is sent again every TF_PERIOD_S
            self._camera_tf = (fx.BASE_FRAME, fx.COLOR_FRAME, cam_to_base[:3, :3].copy(), cam_to_base[:3, 3].copy())
            self._offer("transforms", None, log_time_ns)

    def frame(self, frame: Frame, log_time_ns: int | None = None) -> None:
        """A camera frame: its images are sent if one is due (image_hz)."""
        self._frame_time = (frame.index, log_time_ns)
        now = self._monotonic()
        if now >= self._next_image_s:
            # keep the average rate; after a pause (more than a period late) start afresh, no burst
            late = now - self._next_image_s >= self.image_period_s
            self._next_image_s = (now if late else self._next_image_s) + self.image_period_s
            self._image_frame = frame.index
            self.counts.images_sent += 1
            self._offer("frame", frame, log_time_ns)
        else:
            self._image_frame = None
            self.counts.images_skipped += 1
            self._offer("extrinsics", frame, log_time_ns)

    def grippers(self, reply: GripperReply, log_time_ns: int | None = None) -> None:
        self._offer("grippers", reply, log_time_ns)

    def shape(self, shape: Shape, log_time_ns: int | None = None) -> None:
        self._offer("shape", shape, log_time_ns)

    def kept(self, frame_index: int, kept, log_time_ns: int | None = None) -> None:
        """What the tracker kept of a frame (`cell.tracker.Kept`); its mask goes only with that frame's images."""
        with_mask = frame_index == self._image_frame
        if log_time_ns is None and self._frame_time[0] == frame_index:
            log_time_ns = self._frame_time[1]  # a replayed frame's recorded time, None when live
        self._offer("kept", (kept, with_mask), log_time_ns)

    def event(self, level: str, text: str, log_time_ns: int | None = None) -> None:
        self._offer("event", (level, str(text)), log_time_ns)

    def transition(self, source: str, dest: str, trigger: str, log_time_ns: int | None = None) -> None:
        self._offer("transition", (source, dest, trigger), log_time_ns)

    # -- the live thread ------------------------------------------------------------------------
    def _run(self) -> None:
        while True:
            with self._wake:
                while not self._items and not self._closing:
                    self._wake.wait()
                if not self._items:
                    return
                kind, log_time_ns, value = self._items.popleft()
            started = time.thread_time()
            try:
                getattr(self, f"_send_{kind}")(log_time_ns, value)
            except Exception as exc:  # a bad value must not end the live view, nor reach the loop
                self.counts.errors += 1
                self.counts.first_error = self.counts.first_error or f"{kind}: {type(exc).__name__}: {exc}"
            self.counts.busy_s += time.thread_time() - started

    def _send(self, topic: str, build: Callable[[], Any], log_time_ns: int) -> None:
        channel = self._channels[topic]
        if not channel.has_sinks():
            return
        channel.log(build(), log_time=log_time_ns)
        self.counts.messages += 1
        self.counts.topics[topic] = self.counts.topics.get(topic, 0) + 1

    def _send_extrinsics(self, t: int, frame: Frame) -> None:
        rotation = np.asarray(frame.depth_to_color.rotation, dtype=np.float64)
        translation = np.asarray(frame.depth_to_color.translation_m, dtype=np.float64)
        if not (np.isfinite(rotation).all() and np.isfinite(translation).all()):
            return
        if self._depth_tf is None or (rotation.tobytes(), translation.tobytes()) != self._depth_tf[4]:
            self._depth_tf = (fx.COLOR_FRAME, fx.DEPTH_FRAME, rotation, translation,
                              (rotation.tobytes(), translation.tobytes()))
            self._send_transforms(t)
        elif self._monotonic() >= self._next_tf_s:
            self._send_transforms(t)

    def _send_transforms(self, t: int, _value=None) -> None:
        """Both transforms the log has, again every TF_PERIOD_S for a viewer that joins late."""
        self._next_tf_s = self._monotonic() + TF_PERIOD_S
        for known in (self._camera_tf, self._depth_tf):
            if known is not None:
                parent, child, rotation, translation = known[:4]
                self._send(TF, lambda: fx.frame_transform(t, parent, child, rotation, translation), t)

    def _send_frame(self, t: int, frame: Frame) -> None:
        self._send_extrinsics(t, frame)
        depth_frame = fx.COLOR_FRAME if frame.depth_aligned else fx.DEPTH_FRAME
        color = frame.color_yuyv if frame.color_yuyv is not None else frame.color_bgr
        self._send(COLOR, lambda: fx.raw_image(t, fx.COLOR_FRAME, color), t)
        self._send(DEPTH, lambda: fx.raw_image(t, depth_frame, frame.depth_z16), t)

    def _send_grippers(self, t: int, reply: GripperReply) -> None:
        self._send(extras.GRIPPERS, lambda: extras.gripper_points(t, fx.BASE_FRAME, reply.right_base_m,
                                                                  reply.left_base_m), t)

    def _send_shape(self, t: int, shape: Shape) -> None:
        self._send(SHAPE_LINE, lambda: fx.shape_line(t, shape.status, shape.points_base_m), t)

    def _send_kept(self, t: int, value) -> None:
        kept, with_mask = value
        if with_mask:
            self._send(extras.MASK, lambda: extras.mask_image(t, fx.COLOR_FRAME, kept.mask.to_image()), t)
        self._send(extras.CLOUD, lambda: extras.point_cloud(t, fx.COLOR_FRAME, kept.cloud_cam_m), t)
        self._send(extras.TUBE, lambda: extras.tube(t, fx.COLOR_FRAME, kept.tube_cam_m, kept.tube_radius_m), t)

    def _send_event(self, t: int, value: tuple[str, str]) -> None:
        self._send(EVENTS, lambda: fx.log_message(t, *value), t)

    def _send_transition(self, t: int, value: tuple[str, str, str]) -> None:
        source, dest, trigger = value
        self._send(STATE, lambda: fx.log_message(t, "info", f"{dest} (from {source}, {trigger})"), t)

    # -- the end --------------------------------------------------------------------------------
    def close(self, timeout_s: float = 2.0) -> None:
        """Send what is queued (at most `timeout_s`), then stop the server. Idempotent."""
        if self._closing:
            return
        with self._wake:
            self._closing = True
            self._wake.notify()
        self._thread.join(timeout_s)
        self.server.stop()

    def summary(self) -> str:
        """One line for the job's events and the operator: viewers, what was sent and dropped."""
        c, viewers = self.counts, len(self.server.viewers.seen)
        text = (f"live view on {self.server.url()}: {viewers} viewer{'s' if viewers != 1 else ''}; "
                f"{c.messages} messages sent, {c.dropped} dropped (live thread behind), "
                f"images of {c.images_sent} frames sent and {c.images_skipped} skipped "
                f"(at most {1.0 / self.image_period_s:g} a second); live thread "
                f"{1e3 * c.busy_s / max(c.images_sent + c.images_skipped, 1):.2f} ms CPU a frame; "
                f"each viewer's backlog is {self.server.backlog} messages, past which its oldest are dropped")
        if self.server.fell_behind:
            text += f"; a viewer fell behind ({self.server.fell_behind[-1]})"
        if self.server.left_open:
            text += "; a viewer that stopped reading was left to close its connection"
        if c.errors:
            text += f"; {c.errors} messages could not be built ({c.first_error})"
        return text
