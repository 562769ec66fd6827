"""Depth and colour frames paired by timestamp, and a frameset made of a pair.

A recording's playback hands each stream's frames over one by one. `rs.pipeline`
pairs them with its syncer, which learns of a stream from its stream's first
frame: depth frames that come before the first colour frame go on without one,
and the pipeline drops them (on a loaded machine, a recording played from its
third frame). Here the camera knows from the stream profiles that both streams
will come, so a frame waits for its partner: a depth and a colour frame pair
when their timestamps differ by at most half the faster stream's frame period
(a D435's streams at one rate are captured together; at two rates, each frame
of the slower stream pairs with the nearest of the faster). A frame whose
partner cannot come any more (the other stream is already past it) is dropped.
"""

from __future__ import annotations

from collections import deque

import pyrealsense2 as rs

_DEPTH, _COLOR = rs.stream.depth, rs.stream.color
#: the frame rate assumed where a profile reports none
_DEFAULT_FPS = 30


def pair_tolerance_ms(depth_fps: int, color_fps: int) -> float:
    """Half the faster stream's frame period (ms)."""
    fastest = max(int(depth_fps), int(color_fps)) or _DEFAULT_FPS
    return 500.0 / fastest


class StreamPairer:
    """Pairs the frames of two streams by timestamp, each stream's frames given in its own order.

    `add` takes one frame (any object) with its stream and timestamp and returns the
    (depth, colour) pairs it completes, oldest first. Not thread-safe: one caller at a time.

    `edge_drops` counts the depth frames without a partner before the first pair and, once
    `finish` is called, after the last one: those between two pairs show as gaps in the
    delivered frames' numbers, which is how a source counts its dropped frames."""

    def __init__(self, tolerance_ms: float):
        self.tolerance_ms = float(tolerance_ms)
        self._waiting = {_DEPTH: deque(), _COLOR: deque()}
        self.pairs = 0
        self.edge_drops = 0
        self.unpaired_depth = 0  # depth frames dropped without a colour frame, wherever they were
        self._depth_since_pair = 0  # depth frames dropped since the last pair

    def add(self, stream: rs.stream, frame, timestamp_ms: float) -> list[tuple]:
        if stream not in self._waiting:
            return []
        self._waiting[stream].append((float(timestamp_ms), frame))
        depth, color = self._waiting[_DEPTH], self._waiting[_COLOR]
        pairs = []
        while depth and color:
            t_depth, t_color = depth[0][0], color[0][0]
            if abs(t_depth - t_color) <= self.tolerance_ms:
                pairs.append((depth.popleft()[1], color.popleft()[1]))
                self.pairs += 1
                self._depth_since_pair = 0
            elif t_depth < t_color:  # its colour frame would have come before the colour stream's head
                depth.popleft()
                self.unpaired_depth += 1
                self._depth_since_pair += 1
                self.edge_drops += self.pairs == 0
            else:
                color.popleft()
        return pairs

    def finish(self) -> None:
        """The streams have ended: the frames still waiting will have no partner."""
        trailing = len(self._waiting[_DEPTH]) + (self._depth_since_pair if self.pairs else 0)
        self.edge_drops += trailing
        self.unpaired_depth += len(self._waiting[_DEPTH])
        self._depth_since_pair = 0
        for frames in self._waiting.values():
            frames.clear()


class FramesetJoiner:
    """One librealsense frameset made of a depth and a colour frame, as the pipeline's own
    aggregator makes them: the processing blocks (`rs.align`, the hole filling) take framesets."""

    def __init__(self):
        self._pair: list = []
        self._block = rs.processing_block(self._compose)
        self._joined = rs.frame_queue(1)
        self._block.start(self._joined)

    def _compose(self, _trigger: rs.frame, source: rs.frame_source) -> None:
        source.frame_ready(source.allocate_composite_frame(self._pair))

    def join(self, depth: rs.frame, color: rs.frame, timeout_ms: int = 1000) -> rs.composite_frame:
        self._pair[:] = (depth, color)
        try:
            self._block.invoke(depth)  # runs _compose on this thread
        finally:
            self._pair.clear()
        return self._joined.wait_for_frame(timeout_ms).as_frameset()
