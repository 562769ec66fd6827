"""Every Foxglove-schema message of a real `cell run` log validates against Foxglove's own JSON schemas.

The schemas are those of the npm package @foxglove/schemas 2.1.0 (tests/data/foxglove_schemas,
MIT). Format 2's protobuf messages are read as Foxglove reads them: decoded with the schema the file
stores, then mapped to Foxglove's JSON form (times as {sec, nsec}, bytes as base64, enums as
numbers, every field present); the colour, a PNG CompressedImage, is also decoded by libpng. Format 1's JSON messages (the same job converted) are checked as
they are.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import cv2
import jsonschema
import numpy as np
import pytest
from google.protobuf.descriptor import FieldDescriptor
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from cell.cli import main
from cell.joblog import channels as ch
from cell.joblog import read_log
from cell.joblog.convert import convert

ROOT = Path(__file__).resolve().parents[2]
SCHEMAS = ROOT / "tests" / "data" / "foxglove_schemas"
#: format 1's Foxglove channels and their schemas; format 2's colour is a PNG CompressedImage
FOXGLOVE_TOPICS = {ch.TF: "FrameTransform", ch.COLOR: "RawImage", ch.DEPTH: "RawImage",
                   ch.SHAPE_LINE: "SceneUpdate", ch.EVENTS: "Log"}
FOXGLOVE_TOPICS_V2 = {**FOXGLOVE_TOPICS, ch.COLOR: "CompressedImage"}
#: the formats Foxglove's Image panel decodes from a CompressedImage (its schema's description)
FOXGLOVE_IMAGE_FORMATS = ("jpeg", "png", "webp", "avif")
_TIME_TYPES = ("google.protobuf.Timestamp", "google.protobuf.Duration")


def foxglove_json(message) -> dict:
    """A protobuf message in Foxglove's JSON form."""
    if message.DESCRIPTOR.full_name in _TIME_TYPES:
        return {"sec": message.seconds, "nsec": message.nanos}
    out = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        convert_one = (foxglove_json if field.type == FieldDescriptor.TYPE_MESSAGE
                       else (lambda b: base64.b64encode(b).decode()) if field.type == FieldDescriptor.TYPE_BYTES
                       else (lambda v: v))
        out[field.name] = [convert_one(v) for v in value] if field.is_repeated else convert_one(value)
    return out


def validators(topics: dict[str, str] = FOXGLOVE_TOPICS) -> dict:
    return {topic: jsonschema.Draft202012Validator(json.loads((SCHEMAS / f"{name}.json").read_text()))
            for topic, name in topics.items()}


@pytest.fixture(scope="module")
def run_log(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("foxglove")
    code = main(["run", str(ROOT / "jobs" / "quadratic_dlo8.yaml"), "--no-dashboard", "--duration", "1.5",
                 "--log-dir", str(tmp / "logs"), "--calibration", str(tmp / "calibration.yaml")])
    assert code == 0
    (log,) = (tmp / "logs").glob("*.mcap")
    return log


def test_every_foxglove_message_of_a_format_2_log_validates(run_log: Path) -> None:
    checks = validators(FOXGLOVE_TOPICS_V2)
    seen: dict[str, int] = {}
    with open(run_log, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, _, message in reader.iter_decoded_messages(topics=list(FOXGLOVE_TOPICS_V2)):
            assert schema.name == f"foxglove.{FOXGLOVE_TOPICS_V2[channel.topic]}"
            errors = [e.message for e in checks[channel.topic].iter_errors(foxglove_json(message))]
            assert not errors, (channel.topic, errors[:3])
            if channel.topic == ch.COLOR:
                assert message.format == "png" and message.format in FOXGLOVE_IMAGE_FORMATS
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
    frames = len(read_log(run_log).frames)
    assert frames >= 5 and seen[ch.COLOR] == seen[ch.DEPTH] == seen[ch.SHAPE_LINE] == frames
    assert seen[ch.TF] >= 2 and seen[ch.EVENTS] >= 2


def test_the_line_and_images_foxglove_shows_are_the_logged_values(run_log: Path) -> None:
    contents = read_log(run_log)
    with open(run_log, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = [(c.topic, m) for _, c, _, m in reader.iter_decoded_messages(topics=[ch.COLOR, ch.SHAPE_LINE])]
    images = [m for t, m in decoded if t == ch.COLOR]
    lines = [m for t, m in decoded if t == ch.SHAPE_LINE]
    assert len(images) == len(contents.frames) >= 5
    for frame, image in zip(contents.frames, images):  # the PNG as a standard decoder (libpng) reads it
        decoded = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_UNCHANGED)
        assert decoded.shape == frame.color_bgr.shape and decoded.tobytes() == frame.color_bgr.tobytes()
    for index, line in zip(sorted(contents.shapes), lines):
        shape = contents.shapes[index]
        (entity,) = line.entities
        points = np.array([[p.x, p.y, p.z] for primitive in entity.lines for p in primitive.points]).reshape(-1, 3)
        finite = shape.points_base_m[np.isfinite(shape.points_base_m).all(axis=1)]
        assert points.tobytes() == finite.tobytes()  # bit-exact: doubles in, doubles out


def test_every_foxglove_message_of_a_format_1_log_validates(run_log: Path, tmp_path: Path) -> None:
    convert(run_log, tmp_path / "format1.mcap", log_format=1)
    checks = validators()
    seen = 0
    with open(tmp_path / "format1.mcap", "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=list(FOXGLOVE_TOPICS)):
            errors = [e.message for e in checks[channel.topic].iter_errors(json.loads(message.data))]
            assert not errors, (channel.topic, errors[:3])
            seen += 1
    assert seen > 10


def test_the_schemas_refuse_a_scene_entity_without_its_primitive_arrays() -> None:
    """What format 1 wrote before: an entity with `lines` only fails, naming each missing array."""
    entity = {"timestamp": {"sec": 1, "nsec": 0}, "frame_id": "base", "id": "dlo", "lifetime": {"sec": 0, "nsec": 0},
              "frame_locked": False, "lines": []}
    errors = [e.message for e in validators()[ch.SHAPE_LINE].iter_errors({"deletions": [], "entities": [entity]})]
    assert any("'arrows' is a required property" in e for e in errors)
    assert any("'metadata' is a required property" in e for e in errors)
