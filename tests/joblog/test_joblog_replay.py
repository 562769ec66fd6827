"""replay re-runs a tracker on the recorded frames and names every frame whose result changed."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from cell.joblog import LogTamperedError
from cell.joblog.replay import replay
from joblog_builders import FORMATS, flip_payload_byte, from_log, raw_messages, rewrite, write_tracked_log


def test_the_same_tracker_reproduces_every_frame(tmp_path: Path) -> None:
    seen = []
    report = replay(write_tracked_log(tmp_path / "toy.mcap"), from_log, progress=lambda done, total: seen.append((done, total)))
    assert report.ok and report.identical == report.compared == 4
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert "4 of 4 frames identical" in report.format_report()


def test_a_changed_tracker_is_caught_with_its_difference(tmp_path: Path) -> None:
    log = write_tracked_log(tmp_path / "toy.mcap")
    report = replay(log, lambda head: from_log(head, scale=1.0 + 1e-12))
    assert not report.ok and report.identical == 0
    frame = report.frames[1]
    assert frame.outcome == "different"
    assert any(d.startswith("points_base_m: max |difference|") for d in frame.differences)
    assert 0 < frame.max_abs_difference < 1e-9
    assert "NOT reproduced" in report.format_report()


def test_one_changed_frame_is_named(tmp_path: Path) -> None:
    log = write_tracked_log(tmp_path / "toy.mcap")

    def make(head):
        track = from_log(head)
        return lambda frame, reply: (replace(track(frame, reply), status="degraded") if frame.index == 2
                                     else track(frame, reply))

    report = replay(log, make)
    assert [f.outcome for f in report.frames] == ["identical", "identical", "different", "identical"]
    assert report.frames[2].differences == ("status: 'tracked' recorded, 'degraded' replayed",)


def test_a_tracker_that_raises_is_a_result(tmp_path: Path) -> None:
    log = write_tracked_log(tmp_path / "toy.mcap", frames=2)

    def make(head):
        def track(frame, reply):
            raise ValueError("no points")
        return track

    report = replay(log, make)
    assert not report.ok and [f.outcome for f in report.frames] == ["error", "error"]
    assert "ValueError: no points" in report.frames[0].differences[0]


@pytest.mark.parametrize("log_format", FORMATS)
def test_replay_refuses_an_altered_log(tmp_path: Path, log_format: int) -> None:
    log = write_tracked_log(tmp_path / "toy.mcap", frames=2, log_format=log_format)
    messages = raw_messages(log)
    victim = next(m for m in messages if m.topic == "/camera/color")
    rewrite(log, tmp_path / "bad.mcap",
            lambda ms: [flip_payload_byte(m, len(m.payload) - 10) if m.index == victim.index else m for m in ms])
    # the break shows at the next record that stores the chain digest before it (format 2: not the protobuf images)
    told = next(m for m in messages if m.index > victim.index and m.payload.startswith(b'{"seq":'))
    with pytest.raises(LogTamperedError, match=f"record {told.index} "):
        replay(tmp_path / "bad.mcap", from_log)


def test_a_replay_that_differs_says_which_versions_made_the_log(tmp_path: Path, monkeypatch) -> None:
    import cell.joblog.writer as writer
    from cell.joblog.versions import SOURCE_KEY, collect_versions

    here = collect_versions()
    changed = lambda head: from_log(head, scale=1.0 + 1e-12)  # noqa: E731
    same = replay(write_tracked_log(tmp_path / "same.mcap"), changed).format_report()
    assert "NOT reproduced" in same and "the log was made with the versions of this replay" in same
    other = {**here, SOURCE_KEY: "0" * 64, "numpy": "1.26.4"}
    monkeypatch.setattr(writer, "collect_versions", lambda: other)
    log = write_tracked_log(tmp_path / "other.mcap")
    text = replay(log, changed).format_report()
    assert "the log was made with other versions than this replay's" in text
    assert f"{SOURCE_KEY}: {'0' * 12} recorded, {here[SOURCE_KEY][:12]} here" in text
    assert f"numpy: 1.26.4 recorded, {here['numpy']} here" in text
    assert "platform" not in text  # only what differs
    # a replay that reproduces every frame has nothing to explain
    assert "versions" not in replay(log, from_log).format_report()


def test_the_source_digest_changes_with_any_source_file(tmp_path: Path) -> None:
    from cell.joblog.versions import source_digest

    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    first = source_digest.__wrapped__(tmp_path)
    assert first == source_digest.__wrapped__(tmp_path)
    (tmp_path / "pkg" / "a.py").write_text("x = 2\n")
    edited = source_digest.__wrapped__(tmp_path)
    (tmp_path / "pkg" / "a.py").rename(tmp_path / "pkg" / "c.py")
    renamed = source_digest.__wrapped__(tmp_path)
    (tmp_path / "notes.txt").write_text("not a source")
    assert len({first, edited, renamed}) == 3 and source_digest.__wrapped__(tmp_path) == renamed


def test_a_version_the_log_does_not_record_is_named_as_missing() -> None:
    from cell.joblog.versions import SOURCE_KEY, differing_versions

    here = {"cell": "0.1.0", SOURCE_KEY: "ab" * 32, "numpy": "2.4.6"}
    assert differing_versions({"cell": "0.1.0", "numpy": "2.4.6"}, here) == [f"{SOURCE_KEY}: not in the log, {'ab' * 6} here"]
    assert differing_versions(here, here) == []
