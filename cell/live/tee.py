"""The job log with every record also offered to the live view (the supervisor sees one Log)."""

from __future__ import annotations

from cell.live.feed import LiveFeed


class TeeLog:
    """Writes to `log` first (the record of the job), then offers the value to `feed`; the
    live view can only ever be told less than the log, never hold the log up."""

    def __init__(self, log, feed: LiveFeed):
        self._log = log
        self.feed = feed

    def __getattr__(self, name):  # path, write_truth, and whatever else the writer offers
        return getattr(self._log, name)

    def write_calibration(self, calibration) -> None:
        self._log.write_calibration(calibration)
        self.feed.calibration(calibration)

    def write_frame(self, frame) -> None:
        self._log.write_frame(frame)
        self.feed.frame(frame)

    def write_gripper(self, reply, *args, **kwargs) -> None:
        self._log.write_gripper(reply, *args, **kwargs)
        self.feed.grippers(reply)

    def write_shape(self, shape) -> None:
        self._log.write_shape(shape)
        self.feed.shape(shape)

    def write_transition(self, source: str, dest: str, trigger: str) -> None:
        self._log.write_transition(source, dest, trigger)
        self.feed.transition(source, dest, trigger)

    def write_event(self, level: str, text: str) -> None:
        self._log.write_event(level, text)
        self.feed.event(level, text)

    def seal(self, outcome: str, exit_code: int):
        """The live view ends with the job: what it sent and dropped goes into the log, then the seal."""
        self.feed.close()
        try:
            self._log.write_event("info", self.feed.summary())
        except Exception:
            pass  # the log may be what failed; sealing says so
        return self._log.seal(outcome, exit_code)
