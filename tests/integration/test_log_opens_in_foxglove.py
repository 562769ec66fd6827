"""Every Foxglove-schema message of a real `cell run` log validates against Foxglove's own JSON schemas.

The schemas are those of the npm package @foxglove/schemas 2.1.0 (tests/data/foxglove_schemas,
MIT). Format 2's protobuf messages are read as Foxglove reads them: decoded with the schema the file
stores, then mapped to Foxglove's JSON form (times as {sec, nsec}, bytes as base64, enums as
numbers, every field present). The colour, the camera's YUYV as a RawImage, holds the byte order the
schema documents for `yuyv`; the same job with PNG colour (a BGR camera's) is decoded by libpng too.
Format 1's JSON messages (the same job converted) are checked as they are.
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

from cell.camera.yuyv import yuyv_to_bgr
from cell.cli import main
from cell.joblog import channels as ch
from cell.joblog import read_log
from cell.joblog.convert import convert

ROOT = Path(__file__).resolve().parents[2]
SCHEMAS = ROOT / "tests" / "data" / "foxglove_schemas"
#: the Foxglove channels and their schemas (format 1, and format 2 of a YUYV camera); PNG colour: CompressedImage
FOXGLOVE_TOPICS = {ch.TF: "FrameTransform", ch.COLOR: "RawImage", ch.DEPTH: "RawImage",
                   ch.SHAPE_LINE: "SceneUpdate", ch.EVENTS: "Log"}
FOXGLOVE_TOPICS_PNG = {**FOXGLOVE_TOPICS, ch.COLOR: "CompressedImage"}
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


@pytest.fixture(scope="module")
def png_log(run_log: Path, tmp_path_factory) -> Path:
    """The same job as a camera that delivered BGR would have logged it: PNG colour."""
    path = tmp_path_factory.mktemp("png") / "png.mcap"
    convert(run_log, path, log_format=2, color_codec="png")
    return path


def _validated(log: Path, topics: dict[str, str]) -> dict[str, list]:
    """Every message of the Foxglove channels, each checked against its official schema, by topic."""
    checks = validators(topics)
    seen: dict[str, list] = {}
    with open(log, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, _, message in reader.iter_decoded_messages(topics=list(topics)):
            assert schema.name == f"foxglove.{topics[channel.topic]}"
            errors = [e.message for e in checks[channel.topic].iter_errors(foxglove_json(message))]
            assert not errors, (channel.topic, errors[:3])
            seen.setdefault(channel.topic, []).append(message)
    frames = len(read_log(log).frames)
    assert frames >= 5 and len(seen[ch.COLOR]) == len(seen[ch.DEPTH]) == len(seen[ch.SHAPE_LINE]) == frames
    assert len(seen[ch.TF]) >= 2 and len(seen[ch.EVENTS]) >= 2
    return seen


def test_every_foxglove_message_of_a_format_2_log_validates(run_log: Path) -> None:
    colors = _validated(run_log, FOXGLOVE_TOPICS)[ch.COLOR]
    # the schema's own account of the encoding: YUYV's pixel pairs are [Y1, U, Y2, V], 2 bytes a pixel
    documented = json.loads((SCHEMAS / "RawImage.json").read_text())["properties"]["data"]["description"]
    assert "`yuyv`:" in documented and "encoded as [Y1, U, Y2, V]" in documented.split("`yuyv`:")[1].split("- `")[0]
    for image in colors:
        assert image.encoding == "yuyv" and image.step == 2 * image.width and len(image.data) == image.step * image.height


def test_every_foxglove_message_of_a_png_colour_log_validates(png_log: Path) -> None:
    for image in _validated(png_log, FOXGLOVE_TOPICS_PNG)[ch.COLOR]:
        assert image.format == "png" and image.format in FOXGLOVE_IMAGE_FORMATS


def test_the_line_and_images_foxglove_shows_are_the_logged_values(run_log: Path, png_log: Path) -> None:
    contents = read_log(run_log)
    with open(run_log, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = [(c.topic, m) for _, c, _, m in reader.iter_decoded_messages(topics=[ch.COLOR, ch.SHAPE_LINE])]
    images = [m for t, m in decoded if t == ch.COLOR]
    lines = [m for t, m in decoded if t == ch.SHAPE_LINE]
    assert len(images) == len(contents.frames) >= 5
    for frame, image in zip(contents.frames, images):  # the camera's bytes; the tracker's BGR is librealsense's of them
        assert image.data == frame.color_yuyv.tobytes()
        assert yuyv_to_bgr(frame.color_yuyv).tobytes() == frame.color_bgr.tobytes()
    with open(png_log, "rb") as stream:
        pngs = [m for _, _, _, m in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=[ch.COLOR])]
    for frame, image in zip(contents.frames, pngs):  # the PNG as a standard decoder (libpng) reads it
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
