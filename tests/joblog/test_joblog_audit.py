"""audit passes an intact log and names exactly what was done to an altered one."""

from __future__ import annotations

import json
import re
import struct
from dataclasses import replace
from pathlib import Path

import pytest

from cell.joblog import LogReadError, LogTamperedError, read_log
from cell.joblog import channels as ch
from cell.joblog.audit import audit
from cell.joblog.scan import Scan
from joblog_builders import FORMATS, flip_payload_byte, raw_messages, rewrite, write_log


@pytest.fixture(scope="module", params=FORMATS, ids=lambda v: f"format{v}")
def log(request, tmp_path_factory) -> Path:
    return write_log(tmp_path_factory.mktemp("audit") / "job.mcap", frames=5, log_format=request.param).path


def nth(messages, topic: str, n: int):
    return [m for m in messages if m.topic == topic][n]


def kinds(report) -> list[str]:
    return [f.kind for f in report.findings]


def test_intact_log_passes(log: Path) -> None:
    report = audit(log)
    assert report.ok, report.format_report()
    assert report.frames == 5 and report.seal.outcome == "completed"
    assert report.chain_sha256 == read_log(log).chain_sha256
    assert "intact" in report.format_report()


@pytest.mark.parametrize("topic, n", [(ch.JOB, 0), (ch.TF, 1), (ch.SHAPE_LINE, 0), (ch.COLOR, 2), (ch.DEPTH, 4),
                                      (ch.SHAPE, 3), (ch.EVENTS, 0)])
def test_a_changed_payload_byte_is_named(log: Path, tmp_path: Path, topic: str, n: int) -> None:
    """A tamperer who rewrites valid MCAP (fresh CRCs) but cannot rewrite the chain is caught at the record."""
    assert_flip_is_named(log, tmp_path, nth(raw_messages(log), topic, n))


def test_a_changed_chain_record_is_named_itself(tmp_path: Path) -> None:
    """Format 2: an altered /cell/chain record is the one named, not the images it lists."""
    log = write_log(tmp_path / "job.mcap", frames=5, log_format=2).path
    assert_flip_is_named(log, tmp_path, nth(raw_messages(log), ch.CHAIN, 2))


def assert_flip_is_named(log: Path, tmp_path: Path, original) -> None:
    victim = original.index
    position = len(original.payload) // 2
    rewrite(log, tmp_path / "t.mcap", lambda ms: [flip_payload_byte(m, position) if m.index == victim else m for m in ms])
    report = audit(tmp_path / "t.mcap")
    assert not report.ok
    altered = [f for f in report.findings if f.kind == "altered"]
    assert len(altered) == 1, report.format_report()
    assert (altered[0].record, altered[0].channel, altered[0].log_time_ns) == (victim, original.topic, original.log_time_ns)
    with pytest.raises(LogTamperedError):
        read_log(tmp_path / "t.mcap")


def test_a_byte_flipped_in_an_uncompressed_file_is_named(tmp_path: Path) -> None:
    written = write_log(tmp_path / "plain.mcap", frames=3, compression="none")
    victim = next(m for m in raw_messages(written.path) if m.topic == ch.SHAPE)
    data = bytearray(written.path.read_bytes())
    inside = data.index(victim.payload) + victim.payload.index(b'"amse_xy_cm2":') + len(b'"amse_xy_cm2":') + 2
    data[inside] = ord("7") if data[inside] != ord("7") else ord("8")
    (tmp_path / "flipped.mcap").write_bytes(bytes(data))
    report = audit(tmp_path / "flipped.mcap")
    altered = [f for f in report.findings if f.kind == "altered"]
    assert [(f.record, f.channel) for f in altered] == [(victim.index, ch.SHAPE)], report.format_report()
    assert any(f.kind == "corrupt" and "data section" in f.text for f in report.findings)


@pytest.mark.parametrize("topic", [ch.DEPTH, ch.COLOR])  # format 2: a zstd chunk, and the PNG's own stored chunk
def test_a_byte_flipped_in_a_compressed_chunk_names_the_chunk_and_its_records(log: Path, tmp_path: Path,
                                                                              topic: str) -> None:
    messages = raw_messages(log)
    victim = nth(messages, topic, 2)
    data = bytearray(log.read_bytes())
    data[victim.offset + 200] ^= 0x40
    (tmp_path / "c.mcap").write_bytes(bytes(data))
    report = audit(tmp_path / "c.mcap")
    corrupt = [f for f in report.findings if f.kind == "corrupt"]
    assert any(f"byte {victim.offset}" in f.text for f in corrupt), report.format_report()
    lost = [f for f in corrupt if "unreadable" in f.text]
    first = messages[[m.offset for m in messages].index(victim.offset)].index
    assert lost and re.search(rf"sequences? {first}\b", lost[0].text), lost
    assert "removed" not in kinds(report)


@pytest.mark.parametrize("topic", [ch.DEPTH, ch.SHAPE])
def test_a_removed_record_is_named(log: Path, tmp_path: Path, topic: str) -> None:
    gone = nth(raw_messages(log), topic, 1).index
    rewrite(log, tmp_path / "r.mcap", lambda ms: [m for m in ms if m.index != gone])
    report = audit(tmp_path / "r.mcap")
    removed = [f for f in report.findings if f.kind == "removed"]
    assert len(removed) == 1 and f"sequence {gone} missing" in removed[0].text and removed[0].record == gone
    assert "altered" not in kinds(report)
    assert any(f.kind == "seal" for f in report.findings)  # the seal counted one more record


def test_a_duplicated_record_is_named(log: Path, tmp_path: Path) -> None:
    rewrite(log, tmp_path / "d.mcap", lambda ms: ms[:11] + [ms[10]] + ms[11:])
    report = audit(tmp_path / "d.mcap")
    duplicated = [f for f in report.findings if f.kind == "duplicated"]
    assert duplicated and duplicated[0].record == 11 and "repeats record 10" in duplicated[0].text
    assert "altered" not in kinds(report) and "removed" not in kinds(report)


def test_reordered_records_are_named(log: Path, tmp_path: Path) -> None:
    rewrite(log, tmp_path / "o.mcap", lambda ms: ms[:14] + [ms[15], ms[14]] + ms[16:])
    report = audit(tmp_path / "o.mcap")
    assert [f.kind for f in report.findings] == ["reordered"], report.format_report()
    assert report.findings[0].record == 15 and "sequence 14 but follows sequence 15" in report.findings[0].text


def test_an_altered_sequence_header_is_named(log: Path, tmp_path: Path) -> None:
    rewrite(log, tmp_path / "h.mcap", lambda ms: [replace(m, sequence=99) if m.index == 6 else m for m in ms])
    report = audit(tmp_path / "h.mcap")
    assert any(f.kind == "altered" and f.record == 6 and "sequence 99" in f.text for f in report.findings)


@pytest.mark.parametrize("log_format", FORMATS)
def test_a_rechained_copy_is_told_by_its_final_digest(tmp_path: Path, log_format: int) -> None:
    """Even a forger who recomputes the chain cannot produce the digest printed when the job ended."""
    written = write_log(tmp_path / "job.mcap", frames=2, log_format=log_format)

    def forge(messages):
        # rebuild every payload with a consistent chain after changing the seal's outcome
        from cell.joblog.chain import GENESIS, assemble, link
        out, digest = [], GENESIS
        for m in messages:
            if ch.FORMATS[log_format][m.topic].native:  # protobuf records stay; their digests are in /cell/chain
                out.append(m)
                digest = link(digest, m.topic, m.sequence, m.log_time_ns, m.publish_time_ns, m.payload, log_format)
                continue
            content = json.loads(m.payload)
            content.pop("seq"), content.pop("prev")
            if m.topic == ch.SEAL:
                content.update(outcome="forged", chain_sha256=digest.hex())
            payload = assemble(m.index, digest, json.dumps(content, separators=(",", ":")).encode())
            out.append(replace(m, payload=payload))
            digest = link(digest, m.topic, m.sequence, m.log_time_ns, m.publish_time_ns, payload, log_format)
        return out

    rewrite(written.path, tmp_path / "forged.mcap", forge)
    report = audit(tmp_path / "forged.mcap")
    assert report.ok and report.seal.outcome == "forged"
    assert report.chain_sha256 != written.digest
    assert audit(written.path).chain_sha256 == written.digest


def test_every_cut_is_reported_after_the_last_whole_record(log: Path, tmp_path: Path) -> None:
    messages = raw_messages(log)
    data = log.read_bytes()
    # a message is whole once the record (or chunk) holding it is: opcode u8, length u64, body
    offsets = sorted({m.offset for m in messages})
    ends = {o: o + 9 + struct.unpack("<Q", data[o + 1 : o + 9])[0] for o in offsets}
    first_end = ends[offsets[0]]
    (tmp_path / "cut.mcap").write_bytes(data[: first_end - 1])
    assert audit(tmp_path / "cut.mcap").records == 0
    with pytest.raises(LogReadError, match="no whole record"):
        read_log(tmp_path / "cut.mcap")
    for cut_at in range(first_end, offsets[-1] + 30, max(1, (offsets[-1] - first_end) // 23)):
        (tmp_path / "cut.mcap").write_bytes(data[:cut_at])
        whole = [m for m in messages if ends[m.offset] <= cut_at]
        report = audit(tmp_path / "cut.mcap")
        cut = [f for f in report.findings if f.kind == "cut" and "the log is cut" in f.text]
        assert len(cut) == 1, report.format_report()
        assert f"after record {whole[-1].index} ({whole[-1].topic}" in cut[0].text
        assert report.records == len(whole)
        assert [f.kind for f in report.findings if f.kind not in ("cut", "seal")] == []
        contents = read_log(tmp_path / "cut.mcap")
        assert contents.truncated and contents.cut.after_record == whole[-1].index


def test_not_a_log(tmp_path: Path) -> None:
    (tmp_path / "x.yaml").write_text("name: not a log\n")
    for path, message in [(tmp_path / "x.yaml", "MCAP magic"), (tmp_path / "none.mcap", "no such file"),
                          (tmp_path, "directory")]:
        with pytest.raises(LogReadError, match=message):
            audit(path)
        with pytest.raises(LogReadError, match=message):
            read_log(path)


def test_an_mcap_file_of_another_program_is_not_a_log(tmp_path: Path) -> None:
    from mcap.writer import Writer
    with open(tmp_path / "other.mcap", "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="someone else")
        channel = writer.register_channel("/x", "json", 0)
        writer.add_message(channel, 1, b"{}", 1)
        writer.finish()
    with pytest.raises(LogReadError, match="not a job log"):
        read_log(tmp_path / "other.mcap")
    with pytest.raises(LogReadError, match="not a job log"):
        audit(tmp_path / "other.mcap")


def test_unsealed_log_fails_audit(tmp_path: Path) -> None:
    written = write_log(tmp_path / "u.mcap", frames=2, seal=False)
    report = audit(written.path)
    assert kinds(report) == ["seal"] and "no seal" in report.format_report()
    assert Scan(written.path).file_size > 0


def test_a_frame_without_its_shape_is_incomplete(tmp_path: Path) -> None:
    from cell.joblog.writer import JobLogWriter
    from joblog_builders import make_frame, make_reply, make_shape
    with JobLogWriter(tmp_path / "i.mcap", "j.yaml", "x", min_free_bytes=0) as writer:
        for index in range(3):
            writer.write_frame(make_frame(index))
            writer.write_gripper(make_reply(index))
            if index != 1:
                writer.write_shape(make_shape(index))
        writer.seal("completed", 0)
        report = audit(tmp_path / "i.mcap")
    assert kinds(report) == ["incomplete"] and "frame 1 has no /cell/shape" in report.findings[0].text
