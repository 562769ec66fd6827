"""JobLogWriter: one MCAP file per job, hash-chained, flushed per frame, written off the control loop.

The caller's thread only checks the values, copies the two images (0.15 to
0.5 ms for 848x480, most of it reading the camera's bytes from memory: a camera
may reuse its buffers and a tracker may paint on its input, and the log must
hold what was delivered) and queues them with the
time they were written; a background thread builds the JSON and Foxglove
messages, encodes a BGR colour image as PNG, serializes, extends the hash chain,
compresses and writes. That thread is the only one that touches the MCAP
writer and the file, so records keep the order in which they were submitted.
The other values (shapes, gripper replies, frame metadata) are read there too:
they must not change once handed over (the tracker makes a new shape each
frame). In format 2 (the default) a camera's YUYV colour is logged as those
bytes, a `yuyv` RawImage in the frame's zstd-1 chunk beside the depth (a third
fewer bytes than the BGR image's PNG, and no encoding but zstd's); BGR colour
(a recording of rgb8) as a PNG (fpng). sha256, CRC-32 (ISA-L) and zstd release
the GIL, so the control loop's thread keeps running meanwhile; format 1 (base64 inside JSON, zstd level 3) is kept for comparison
and for tests of the reader's format 1 path.

Crash tolerance: `flush()` closes the current MCAP chunk (one chunk per frame)
and hands it to the operating system; a process killed with SIGKILL leaves
everything the OS has received, and a reader recovers every whole chunk before
the cut. `flush()` returns once the previous flush is on the OS, so at most
the current and the previous frame can be lost. Only `seal()`/`close()` fsync
(a power cut, unlike a killed process, can lose what is not yet fsynced).
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import queue
import shutil
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import orjson
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer

from cell.heap import keep_freed_memory
from cell.joblog import channels as ch
from cell.joblog import foxglove, foxglove_json
from cell.joblog.chain import GENESIS, assemble, link, link_digest
from cell.joblog.content import (Truth, encode_calibration, encode_frame_meta, encode_gripper, encode_shape,
                                 encode_truth)
from cell.joblog.errors import LogWriteError
from cell.joblog.mcapfile import ChunkWriter
from cell.joblog.versions import collect_versions
from cell.values import Calibration, Frame, GripperReply, Shape

#: A chunk is closed at every flush; this bound only matters for a caller that never flushes.
_CHUNK_BYTES = 8 * 2**20
#: Records waiting for the writer thread, at most (about three frames' worth with their images).
_QUEUE_RECORDS = 32
COMPRESSIONS = ("zstd", "none")


@dataclass(frozen=True)
class _Record:
    """One record to write; its content is built on the writer's thread (`build`), not the caller's."""

    channel_id: int
    topic: str
    log_time_ns: int
    content: bytes = b""  # a JSON object without seq/prev/data
    data: bytes | None = None  # raw bytes for a base64 `data` field (images, format 1)
    message: object | None = None  # a foxglove.messages object (Foxglove channels, format 2)
    #: called on the writer's thread: a JSON dict (content), (dict, data) for format 1's images, or a message
    build: Callable[[], Any] | None = None
    compressed: bool = False  # the payload is compressed already (format 2's PNG colour): no zstd over it


@dataclass(frozen=True)
class _Seal:
    log_time_ns: int
    outcome: str
    exit_code: int


@dataclass(frozen=True)
class _Flush:
    number: int


@dataclass(frozen=True)
class _End:
    pass


FORMATS = tuple(ch.FORMATS)
#: zstd level of format 2's chunks: level 3 costs 3x the CPU for 6 % fewer bytes (bench/codecs.py)
ZSTD_LEVEL = 1
#: format 2's colour: "yuyv" (the camera's YUYV bytes, a RawImage), "png" (the BGR image as a
#: foxglove.CompressedImage, lossless) or "raw" (a bgr8 RawImage, as format 2 logs were written before PNG
#: colour); the reader takes all three
COLOR_CODECS = ("yuyv", "png", "raw")


def library(log_format: int = ch.FORMAT_VERSION) -> str:
    """The MCAP header's library field of a log of `log_format`."""
    return f"{ch.library_prefix(log_format)} ({LIBRARY_IDENTIFIER})"


LIBRARY = library(1)


def register_channels(mcap_writer, log_format: int = 1, raw_color: bool = False) -> dict[str, int]:
    """Declare every channel of the format on a started MCAP writer; returns topic -> channel id.

    `raw_color`: format 2's colour as a RawImage (yuyv, or bgr8 as before PNG colour), not a PNG.
    """
    schema_ids: dict[tuple[str, bytes], int] = {}
    ids = {}
    specs = dict(ch.FORMATS[log_format])
    if raw_color and ch.COLOR in ch.ALTERNATIVES.get(log_format, {}):
        specs[ch.COLOR] = ch.ALTERNATIVES[log_format][ch.COLOR]
    for spec in specs.values():
        key = (spec.schema_name, spec.schema_bytes)
        if key not in schema_ids:
            schema_ids[key] = mcap_writer.register_schema(spec.schema_name, spec.schema_encoding, spec.schema_bytes)
        ids[spec.topic] = mcap_writer.register_channel(spec.topic, spec.message_encoding, schema_ids[key])
    return ids


def _json(content: dict[str, Any]) -> bytes:
    """Compact JSON; floats in their shortest round-trip form (bit-exact through any JSON reader).

    orjson takes a twentieth of the json module's time for a shape's thousand numbers.
    It would write a NaN as null where json refuses it, and it refuses what json
    takes (lone surrogates, non-string keys): such content, and any with a null,
    goes through json, so what json refused is still refused.
    """
    try:
        data = orjson.dumps(content)
    except (TypeError, orjson.JSONEncodeError):
        data = b"null"
    if b"null" in data:
        return json.dumps(content, separators=(",", ":"), allow_nan=False).encode()
    return data


class JobLogWriter:
    """Writes the log of one job to `path` (a new file; an existing one is never overwritten).

    `job_path` and `job_text` are the job file's path and verbatim text. Opening
    checks that the directory is writable and has `min_free_bytes` free, and
    writes the job and version records, so a log that cannot be written fails
    before the job starts. Every method raises LogWriteError (path and OS reason)
    when the file cannot be written; an error met by the writer thread is raised
    by the next call.

    `compression`: "zstd" (default) compresses each frame's chunk losslessly;
    "none" writes records unchunked. `log_format`: 2 (default: Foxglove's protobuf
    messages, depth a RawImage; docs/log-format.md) or 1 (images as base64 in JSON).
    `color_codec` (format 2): "png" (default: the BGR image, a PNG CompressedImage),
    "yuyv" (the camera's YUYV bytes, `Frame.color_yuyv`, a RawImage: for a camera whose
    `delivers_yuyv`) or "raw" (bgr8 RawImage). `cpu_s` is the CPU time the writer's
    thread has spent so far.
    """

    def __init__(self, path: str | Path, job_path: str | Path, job_text: str, *,
                 compression: str = "zstd", min_free_bytes: int = 64 * 2**20, log_format: int = ch.FORMAT_VERSION,
                 color_codec: str = "png"):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {COMPRESSIONS}, not {compression!r}")
        if log_format not in FORMATS:
            raise ValueError(f"log_format must be one of {FORMATS}, not {log_format!r}")
        if color_codec not in COLOR_CODECS:
            raise ValueError(f"color_codec must be one of {COLOR_CODECS}, not {color_codec!r}")
        self.path = Path(path)
        self.log_format = log_format
        self.color_codec = color_codec if log_format == 2 else "raw"
        self.cpu_s = 0.0
        keep_freed_memory()  # a frame's megabyte buffers would fault their pages in again every frame (cell/heap.py)
        self._file = self._open(min_free_bytes)
        self._t0_wall_ns, self._t0_mono_ns = time.time_ns(), time.monotonic_ns()
        try:
            if log_format == 1:
                self._mcap = Writer(
                    self._file,
                    chunk_size=_CHUNK_BYTES,
                    compression=CompressionType.ZSTD if compression == "zstd" else CompressionType.NONE,
                    use_chunking=compression == "zstd",
                    index_types=IndexType.ALL,
                    enable_crcs=True,
                    enable_data_crcs=True,
                )
                self._mcap.start(profile="", library=library(1))
            else:
                self._mcap = ChunkWriter(self._file, library(log_format), zstd_level=ZSTD_LEVEL,
                                         chunked=compression == "zstd")
            self._channel_ids = register_channels(self._mcap, log_format, raw_color=self.color_codec != "png")
        except OSError as exc:
            self._file.close()
            raise LogWriteError(self.path, exc.strerror or str(exc)) from None
        # Writer-thread state: the chain, the next sequence number, the first failure.
        self._chain, self._seq = GENESIS, 0
        self._failure: LogWriteError | None = None
        self._flushed = 0
        self._flush_requests = 0
        self._cond = threading.Condition()
        self._queue: queue.Queue = queue.Queue(maxsize=_QUEUE_RECORDS)
        self._closed = False
        self._final_digest: bytes | None = None
        self._last_frame_index: int | None = None
        self._depth_to_color: tuple[bytes, bytes] | None = None
        self._covers: list[list] = []  # format 2: [sequence, payload sha256] of the protobuf records not yet chained
        self._last_log_time_ns = 0
        self._thread = threading.Thread(target=self._drain, name=f"joblog {self.path.name}", daemon=True)
        self._thread.start()
        text = str(job_text)
        try:
            self._submit(ch.JOB, {"format": log_format, "job_path": str(job_path),
                                  "sha256": hashlib.sha256(text.encode("utf-8")).hexdigest(), "text": text})
            self._submit(ch.VERSIONS, {"versions": collect_versions()})
            self.flush(wait=True)
        except LogWriteError:
            try:
                self._finish()  # stop the thread and close the file; the first failure is the one to report
            except LogWriteError:
                pass
            raise

    # -- opening -----------------------------------------------------------------------------
    def _open(self, min_free_bytes: int):
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            blocker = next((p for p in (self.path.parent, *self.path.parent.parents) if p.exists() and not p.is_dir()),
                           self.path.parent)
            raise LogWriteError(self.path, f"Not a directory: {blocker} is a file") from None
        except OSError as exc:
            raise LogWriteError(self.path, f"cannot create its directory: {exc.strerror or exc}") from None
        try:
            free = shutil.disk_usage(self.path.parent).free
            if free < min_free_bytes:
                raise LogWriteError(self.path, f"only {free / 2**20:.0f} MiB free on its disk, a job log needs "
                                               f"at least {min_free_bytes / 2**20:.0f} MiB")
            return open(self.path, "xb")
        except FileExistsError:
            raise LogWriteError(self.path, "a file already exists there (a job log is never overwritten)") from None
        except LogWriteError:
            raise
        except OSError as exc:
            raise LogWriteError(self.path, exc.strerror or str(exc)) from None

    # -- the caller's side -------------------------------------------------------------------
    def _now_ns(self) -> int:
        """Nanoseconds since the epoch, advancing with the monotonic clock (never backwards)."""
        return self._t0_wall_ns + (time.monotonic_ns() - self._t0_mono_ns)

    def _check(self) -> None:
        if self._failure is not None:
            raise self._failure
        if self._closed:
            raise LogWriteError(self.path, "the log is already sealed or closed")

    def _put(self, item: object) -> None:
        self._check()
        self._queue.put(item)

    def _submit(self, topic: str, content: dict[str, Any], log_time_ns: int | None = None) -> None:
        """A JSON record whose content is ready (small, made on the caller's thread)."""
        log_time_ns = self._now_ns() if log_time_ns is None else log_time_ns
        self._put(_Record(self._channel_ids[topic], topic, log_time_ns, _json(content)))

    def _later(self, topic: str, log_time_ns: int, build: Callable[[], Any], compressed: bool = False) -> None:
        """A record built on the writer's thread by `build()` (see _Record.build)."""
        self._put(_Record(self._channel_ids[topic], topic, log_time_ns, build=build, compressed=compressed))

    def _view(self, topic: str, log_time_ns: int, native, as_json) -> None:
        """A record of a Foxglove channel: `native()` (a foxglove message) in format 2, `as_json()` in format 1."""
        self._later(topic, log_time_ns, as_json if self.log_format == 1 else native)

    def _transform(self, now: int, parent: str, child: str, rotation: np.ndarray, translation: np.ndarray) -> None:
        self._view(ch.TF, now, lambda: foxglove.frame_transform(now, parent, child, rotation, translation),
                   lambda: foxglove_json.frame_transform(now, parent, child, rotation, translation))

    def write_calibration(self, calibration: Calibration) -> None:
        """A_c^b, and the same pose as a Foxglove transform base -> colour camera."""
        now = self._now_ns()
        self._submit(ch.CALIBRATION, encode_calibration(calibration), log_time_ns=now)
        cam_to_base = np.asarray(calibration.cam_to_base, dtype=np.float64)
        if np.isfinite(cam_to_base).all():  # a transform with NaN means nothing to Foxglove (and is not JSON)
            self._transform(now, foxglove.BASE_FRAME, foxglove.COLOR_FRAME, cam_to_base[:3, :3], cam_to_base[:3, 3])

    def write_frame(self, frame: Frame) -> None:
        """The frame's metadata and both images, lossless (format 2: colour YUYV or PNG, depth 16UC1; format 1:
        raw BGR and depth).

        The images are copied (the caller may reuse or paint on them once this
        returns); they are encoded on the writer's thread.
        """
        if self.color_codec == "yuyv" and frame.color_yuyv is None:
            raise ValueError(f"frame {frame.index}: a log of the camera's YUYV colour needs the frame's color_yuyv "
                             f"(this frame's camera delivered BGR)")
        color = np.asarray(frame.color_bgr if self.color_codec != "yuyv" else frame.color_yuyv)
        depth = np.asarray(frame.depth_z16)
        channels = 2 if self.color_codec == "yuyv" else 3
        if color.dtype != np.uint8 or color.ndim != 3 or color.shape[2] != channels or color.size == 0:
            raise ValueError(f"frame {frame.index}: the colour must be a non-empty (H, W, {channels}) uint8 image, "
                             f"got {color.shape} {color.dtype}")
        if depth.dtype != np.uint16 or depth.ndim != 2:
            raise ValueError(f"frame {frame.index}: depth_z16 must be (h, w) uint16, got {depth.shape} {depth.dtype}")
        color, depth = color.copy(order="C"), depth.copy(order="C")  # read later, on the writer's thread
        now = self._now_ns()
        self._later(ch.FRAME, now, lambda: encode_frame_meta(frame))
        rotation = np.asarray(frame.depth_to_color.rotation, dtype=np.float64)
        translation = np.asarray(frame.depth_to_color.translation_m, dtype=np.float64)
        key = (rotation.tobytes(), translation.tobytes())
        if key != self._depth_to_color and np.isfinite(rotation).all() and np.isfinite(translation).all():
            self._transform(now, foxglove.COLOR_FRAME, foxglove.DEPTH_FRAME, rotation, translation)
            self._depth_to_color = key
        depth_frame = foxglove.COLOR_FRAME if frame.depth_aligned else foxglove.DEPTH_FRAME
        index = int(frame.index)
        raw_images = [(ch.DEPTH, depth_frame, depth)]
        if self.color_codec == "png":
            self._later(ch.COLOR, now, lambda: foxglove.png_image(now, foxglove.COLOR_FRAME, foxglove.png_bgr8(color)),
                        compressed=True)
        else:
            raw_images.insert(0, (ch.COLOR, foxglove.COLOR_FRAME, color))
        for topic, frame_id, image in raw_images:
            if self.log_format == 1:
                self._later(topic, now, lambda f=frame_id, i=image: (
                    foxglove_json.raw_image(now, f, i, index),
                    np.ascontiguousarray(i, dtype=i.dtype.newbyteorder("<")).tobytes()))
            else:
                self._later(topic, now, lambda f=frame_id, i=image: foxglove.raw_image(now, f, i))
        self._last_frame_index = index

    def write_gripper(self, reply: GripperReply, frame_index: int | None = None) -> None:
        """A GRIPPERS reply; it belongs to `frame_index`, by default the last frame written."""
        index = self._last_frame_index if frame_index is None else int(frame_index)
        if index is None:
            raise ValueError("write_gripper: no frame written yet, so the reply needs an explicit frame_index")
        self._later(ch.GRIPPERS, self._now_ns(), lambda: encode_gripper(reply, index))

    def write_shape(self, shape: Shape) -> None:
        """The tracker's output (every field, exactly) and its centreline for Foxglove's 3D panel."""
        now = self._now_ns()
        self._later(ch.SHAPE, now, lambda: encode_shape(shape))
        self._view(ch.SHAPE_LINE, now, lambda: foxglove.shape_line(now, shape.status, shape.points_base_m),
                   lambda: foxglove_json.shape_line(now, shape.status, shape.points_base_m, shape.frame_index))

    def write_truth(self, frame_index: int, centreline_base_m, centreline_cam_m) -> None:
        """The simulated cell's true centreline for a frame (base and camera frames, m)."""
        truth = Truth(int(frame_index), np.array(centreline_base_m, dtype=np.float64),
                      np.array(centreline_cam_m, dtype=np.float64))
        self._later(ch.TRUTH, self._now_ns(), lambda: encode_truth(truth))

    def write_transition(self, source: str, dest: str, trigger: str) -> None:
        """A supervisor state change; flushed at once, so the last state survives a crash."""
        self._submit(ch.STATE, {"source": str(source), "dest": str(dest), "trigger": str(trigger)})
        self.flush()

    def write_event(self, level: str, text: str) -> None:
        """An event (`level` one of debug, info, warning, error, fatal); flushed at once."""
        if level not in foxglove.LOG_LEVELS:
            raise ValueError(f"event level must be one of {tuple(foxglove.LOG_LEVELS)}, not {level!r}")
        now = self._now_ns()
        self._view(ch.EVENTS, now, lambda: foxglove.log_message(now, level, str(text)),
                   lambda: foxglove_json.log_message(now, level, str(text)))
        self.flush()

    def flush(self, wait: bool = False) -> None:
        """End the current chunk and hand it to the OS; call once per frame.

        Returns when the previous flush has reached the OS (`wait=True`: this one),
        so the writer thread works on one frame while the caller prepares the next.
        """
        self._flush_requests += 1
        number = self._flush_requests
        self._put(_Flush(number))
        self._wait_for(lambda: self._flushed >= (number if wait else number - 1))

    def seal(self, outcome: str, exit_code: int) -> str:
        """Write the final record (outcome, exit code, record count, chain digest), close and fsync.

        Returns the hex digest of the whole chain, seal included: printed at the end
        of a job, it lets `audit` prove later that not even a re-chained copy was made.
        """
        self._put(_Seal(self._now_ns(), str(outcome), int(exit_code)))
        self._finish()
        assert self._final_digest is not None
        return self._final_digest.hex()

    def close(self) -> None:
        """Finish the file without a seal (a log closed this way fails audit); idempotent."""
        if not self._closed:
            self._finish()

    def __enter__(self) -> "JobLogWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            self.close()
        except LogWriteError:
            if exc_type is None:
                raise

    def _finish(self) -> None:
        self._queue.put(_End())
        self._closed = True
        self._thread.join()
        if self._failure is not None:
            raise self._failure

    def _wait_for(self, condition) -> None:
        with self._cond:
            while not condition() and self._failure is None and self._thread.is_alive():
                self._cond.wait(timeout=1.0)
        if self._failure is not None:
            raise self._failure

    # -- the writer thread -------------------------------------------------------------------
    def _drain(self) -> None:
        while True:
            item = self._queue.get()
            if self._failure is None:
                try:
                    started = time.thread_time()
                    self._handle(item)
                    self.cpu_s += time.thread_time() - started
                except OSError as exc:
                    self._fail(exc.strerror or str(exc))
                except Exception as exc:  # the thread must report, not die silently
                    self._fail(f"{type(exc).__name__}: {exc}")
            if isinstance(item, _Flush):
                with self._cond:
                    self._flushed = item.number
                    self._cond.notify_all()
            if isinstance(item, _End):
                if not self._file.closed:
                    try:
                        self._file.close()
                    except OSError:
                        pass  # the first failure has been recorded already
                return

    def _fail(self, reason: str) -> None:
        with self._cond:
            self._failure = LogWriteError(self.path, reason)
            self._cond.notify_all()

    def _handle(self, item: object) -> None:
        if isinstance(item, _Record):
            self._append(item)
        elif isinstance(item, _Seal):
            self._chain_covers(item.log_time_ns)
            content = {"outcome": item.outcome, "exit_code": item.exit_code, "records": self._seq,
                       "chain_sha256": self._chain.hex()}
            self._append(_Record(self._channel_ids[ch.SEAL], ch.SEAL, item.log_time_ns, _json(content)))
            self._final_digest = self._chain
        elif isinstance(item, _Flush):
            self._chain_covers(self._last_log_time_ns)
            self._mcap.flush()
        elif isinstance(item, _End):
            self._chain_covers(self._last_log_time_ns)
            self._mcap.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()

    def _chain_covers(self, log_time_ns: int) -> None:
        """Format 2: a /cell/chain record listing the protobuf records since the last one (none: nothing).

        Its log time is the last record's (or the seal's), so log times never go back in file order.
        """
        if self._covers:
            covers, self._covers = self._covers, []
            self._append(_Record(self._channel_ids[ch.CHAIN], ch.CHAIN, log_time_ns, _json({"covers": covers})))

    def _append(self, record: _Record) -> None:
        if record.build is not None:
            record = _built(record)
        if record.message is not None:
            payload = record.message.encode()
        else:
            data_b64 = None if record.data is None else base64.b64encode(record.data)
            payload = assemble(self._seq, self._chain, record.content, data_b64)
        # format 1 is written by mcap's own Writer, which compresses every chunk; ours takes `compress`
        options = {} if self.log_format == 1 else {"compress": not record.compressed}
        self._mcap.add_message(record.channel_id, log_time=record.log_time_ns, data=payload,
                               publish_time=record.log_time_ns, sequence=self._seq, **options)
        self._last_log_time_ns = record.log_time_ns
        if self.log_format == 1:
            self._chain = link(self._chain, record.topic, self._seq, record.log_time_ns, record.log_time_ns, payload)
        else:
            digest = hashlib.sha256(payload).digest()
            self._chain = link_digest(self._chain, record.topic, self._seq, record.log_time_ns, record.log_time_ns, digest)
            if record.message is not None:
                self._covers.append([self._seq, digest.hex()])
        self._seq += 1


def _built(record: _Record) -> _Record:
    """The record with its content built (on the writer's thread)."""
    value = record.build()
    if isinstance(value, dict):
        return _Record(record.channel_id, record.topic, record.log_time_ns, _json(value), compressed=record.compressed)
    if isinstance(value, tuple):  # format 1's image: its JSON and the bytes that go into it as base64
        return _Record(record.channel_id, record.topic, record.log_time_ns, _json(value[0]), data=value[1])
    return _Record(record.channel_id, record.topic, record.log_time_ns, message=value, compressed=record.compressed)

