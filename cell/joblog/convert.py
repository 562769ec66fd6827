"""A log written again in another format: the same records in the same order, a new chain.

What a job recorded (job text, calibration, frames bit for bit, gripper replies,
shapes, truths, state changes, events, the seal's outcome) is carried over; the
log times and the versions record are the new writer's, so the copy has its own
chain digest. Used to turn format 1 logs into format 2, and by the benchmarks
to compare both formats on the same frames.
"""

from __future__ import annotations

from pathlib import Path

from cell.joblog.reader import LogReader
from cell.joblog.writer import JobLogWriter


def convert(source: str | Path, target: str | Path, log_format: int, *, compression: str = "zstd",
            color_codec: str | None = None) -> JobLogWriter:
    """Write `source`'s records to the new file `target` in `log_format`; returns the closed writer (its `cpu_s`).

    `color_codec` (format 2): the writer's; by default "yuyv" where the source's frames hold the camera's
    YUYV bytes, else "png". Raises LogReadError (or LogTamperedError) for a source that does not verify.
    """
    if color_codec is None:
        color_codec = "yuyv" if _first_frame_has_yuyv(source) else "png"
    writer: JobLogWriter | None = None
    sealed = False
    for entry in LogReader(source):
        kind, value = entry.kind, entry.value
        if kind == "job":
            writer = JobLogWriter(target, value.job_path, value.text, compression=compression, min_free_bytes=0,
                                  log_format=log_format, color_codec=color_codec)
        elif writer is None or kind == "versions":
            continue  # the first record is the job's (the reader checks); the versions are the writer's own
        elif kind == "calibration":
            writer.write_calibration(value)
        elif kind == "frame":
            writer.write_frame(value)
        elif kind == "grippers":
            writer.write_gripper(value[1], frame_index=value[0])
        elif kind == "shape":
            writer.write_shape(value)
            writer.flush()
        elif kind == "truth":
            writer.write_truth(value.frame_index, value.centreline_base_m, value.centreline_cam_m)
        elif kind == "transition":
            writer.write_transition(value.source, value.dest, value.trigger)
        elif kind == "event":
            writer.write_event(value.level, value.text)
        elif kind == "seal":
            writer.seal(value.outcome, value.exit_code)
            sealed = True
    if writer is not None and not sealed:
        writer.close()
    return writer


def _first_frame_has_yuyv(source: str | Path) -> bool:
    for entry in LogReader(source):
        if entry.kind == "frame":
            return entry.value.color_yuyv is not None
    return False
