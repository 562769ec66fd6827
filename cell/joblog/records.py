"""Decoding one stored record: its JSON or protobuf, its chain fields, its content.

Shared by the reader (which stops at the first fault) and the audit (which
lists them all), through cell.joblog.verify. Every failure is a ContentError
naming the field.
"""

from __future__ import annotations

import base64
import binascii
import json
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from google.protobuf.message import DecodeError
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from cell.camera.yuyv import yuyv_size_problem
from cell.joblog import channels as ch
from cell.joblog import foxglove
from cell.joblog.codec import Fields
from cell.joblog.content import (decode_calibration, decode_frame_meta, decode_gripper, decode_shape,
                                 decode_truth)
from cell.joblog.errors import ContentError, UnsupportedFormat

#: Largest image side a record may claim (the D435 streams at most 1920x1080).
MAX_IMAGE_SIDE_PX = 8192
#: topic -> encoding -> (dtype, channels) of the raw images it may hold: colour the BGR image (format 1, format 2
#: before PNG colour) or the camera's YUYV bytes (format 2), depth z16 little-endian
_IMAGE_ENCODINGS = {ch.COLOR: {"bgr8": (np.uint8, 3), "yuyv": (np.uint8, 2)},
                    ch.DEPTH: {"16UC1": (np.dtype("<u2"), 1)}}


@dataclass(frozen=True)
class Transition:
    log_time_ns: int
    source: str
    dest: str
    trigger: str


@dataclass(frozen=True)
class Event:
    log_time_ns: int
    level: str  # debug, info, warning, error, fatal
    text: str


@dataclass(frozen=True)
class Seal:
    log_time_ns: int
    outcome: str
    exit_code: int
    records: int  # records before the seal
    chain_sha256: str  # chain digest before the seal


@dataclass(frozen=True)
class JobRecord:
    job_path: str
    sha256: str
    text: str


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def load_payload(payload: bytes) -> Fields:
    """The record's JSON object, with `seq` and `prev` present and typed."""
    try:
        value = json.loads(payload, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as exc:
        raise ContentError(f"the payload is not valid JSON ({str(exc)[:80]})") from None
    fields = Fields(value, "payload")
    fields.int("seq", minimum=0)
    prev = fields.str("prev")
    if len(prev) != 64 or any(c not in "0123456789abcdef" for c in prev):
        raise ContentError("payload.prev: expected 64 lower-case hex digits")
    return fields


#: Format 2's protobuf schemas and the message class each record is parsed with.
_PROTOBUF = {cls.DESCRIPTOR.full_name: cls for cls in (FrameTransform, RawImage, CompressedImage, SceneUpdate, Log)}


def load_message(schema_name: str, payload: bytes):
    """A format 2 protobuf record of its channel's schema, parsed (protobuf skips unknown fields; nothing is executed)."""
    if schema_name not in _PROTOBUF:
        raise ContentError(f"its channel's schema {schema_name[:60]!r} is not one a job log uses")
    message = _PROTOBUF[schema_name]()
    try:
        message.ParseFromString(payload)
    except DecodeError as exc:
        raise ContentError(f"the payload is not a valid {message.DESCRIPTOR.full_name} ({str(exc)[:80]})") from None
    return message


def frame_index_of(topic: str, fields: Fields) -> int | None:
    """The camera frame a JSON record belongs to, for the per-frame records; None for the others."""
    if topic == ch.FRAME:
        return fields.int("index", minimum=0)
    if topic in (ch.COLOR, ch.DEPTH, ch.GRIPPERS, ch.SHAPE, ch.SHAPE_LINE):
        return fields.int("frame_index", minimum=0)
    return None


#: PNG's signature and the IHDR chunk's head (length 13): every PNG starts with these 16 bytes.
_PNG_HEAD = b"\x89PNG\r\n\x1a\n" + bytes((0, 0, 0, 13)) + b"IHDR"


def decode_png_color(message: CompressedImage) -> np.ndarray:
    """Format 2's /camera/color: an 8-bit RGB PNG, as the (H, W, 3) uint8 BGR image it was made from.

    Its header is checked before anything is decoded, so a record cannot make the
    reader allocate more than a camera image; the decoder checks the PNG's own CRCs.
    """
    if message.format != "png":
        raise ContentError(f"payload.format: expected 'png' on {ch.COLOR}, got {message.format[:20]!r}")
    data = message.data
    if len(data) < 33 or data[:16] != _PNG_HEAD:
        raise ContentError("payload.data: not a PNG")
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    bit_depth, colour_type = data[24], data[25]
    if not (1 <= width <= MAX_IMAGE_SIDE_PX and 1 <= height <= MAX_IMAGE_SIDE_PX):
        raise ContentError(f"payload: a {width}x{height} image is not one a camera streams")
    if (bit_depth, colour_type) != (8, 2):
        raise ContentError(f"payload.data: a PNG of bit depth {bit_depth}, colour type {colour_type}; "
                           f"{ch.COLOR} holds 8-bit RGB (colour type 2)")
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None or image.shape != (height, width, 3) or image.dtype != np.uint8:
        raise ContentError("payload.data: the PNG does not decode (damaged)")
    return image


def decode_image(topic: str, fields: Fields | RawImage | CompressedImage) -> np.ndarray:
    """A /camera/color (H, W, 3) uint8 BGR or (H, W, 2) uint8 YUYV, or /camera/depth (H, W) uint16 image, writable.

    `fields`: format 1's JSON (data in base64), format 2's protobuf RawImage (data as
    bytes) or, for colour, its CompressedImage (a PNG).
    """
    if isinstance(fields, CompressedImage):
        if topic != ch.COLOR:
            raise ContentError(f"a compressed image on {topic}, which holds raw images only")
        return decode_png_color(fields)
    encodings = _IMAGE_ENCODINGS[topic]
    if isinstance(fields, RawImage):
        got, width, height, got_step, raw = fields.encoding, fields.width, fields.height, fields.step, fields.data
    else:
        got, width, height = fields.str("encoding"), fields.int("width", minimum=1), fields.int("height", minimum=1)
        got_step, raw = fields.int("step"), None
    if got not in encodings or (got == "yuyv" and raw is None):  # format 1 never held YUYV
        raise ContentError(f"payload.encoding: {got[:20]!r}, expected one of {sorted(encodings)} on {topic}")
    encoding, (dtype, channels) = got, encodings[got]
    if not (1 <= width <= MAX_IMAGE_SIDE_PX and 1 <= height <= MAX_IMAGE_SIDE_PX):
        raise ContentError(f"payload: a {width}x{height} image is not one a camera streams")
    problem = yuyv_size_problem(width, height) if encoding == "yuyv" else None
    if problem:
        raise ContentError(f"payload: {problem}")
    step = width * channels * np.dtype(dtype).itemsize
    if got_step != step:
        raise ContentError(f"payload.step: expected {step} bytes per row for {width} px of {encoding}")
    if raw is None:
        try:
            raw = base64.b64decode(fields.str("data"), validate=True)
        except (binascii.Error, ValueError):
            raise ContentError("payload.data: not valid base64") from None
    if len(raw) != step * height:
        raise ContentError(f"payload.data: {len(raw)} bytes, a {width}x{height} {encoding} image has {step * height}")
    shape = (height, width, channels) if channels > 1 else (height, width)
    return np.frombuffer(bytearray(raw), dtype=dtype).reshape(shape)


def decode_event(message: Log, log_time_ns: int) -> Event:
    """A format 2 /cell/events record."""
    levels = {number: name for name, number in foxglove.LOG_LEVELS.items()}
    if message.level not in levels:
        raise ContentError(f"payload.level: {message.level} is not a foxglove.Log level")
    return Event(log_time_ns, levels[message.level], message.message)


def decode_value(topic: str, fields: Fields, log_time_ns: int, version: int = 1) -> Any:
    """The value a non-image JSON record of a log of format `version` carries, as the reader hands it out."""
    if topic == ch.JOB:
        if fields.int("format") != version:
            raise UnsupportedFormat(f"payload.format: the log's header says format {version}, its job record "
                                    f"format {fields.value['format']}")
        return JobRecord(fields.str("job_path"), fields.str("sha256"), fields.str("text"))
    if topic == ch.VERSIONS:
        versions = fields.fields("versions")
        return {name: versions.str(name) for name in versions.value}
    if topic == ch.CALIBRATION:
        return decode_calibration(fields)
    if topic == ch.FRAME:
        return decode_frame_meta(fields)
    if topic == ch.GRIPPERS:
        return decode_gripper(fields)
    if topic == ch.SHAPE:
        return decode_shape(fields)
    if topic == ch.STATE:
        return Transition(log_time_ns, fields.str("source"), fields.str("dest"), fields.str("trigger"))
    if topic == ch.EVENTS:
        levels = {number: name for name, number in foxglove.LOG_LEVELS.items()}
        level = fields.int("level")
        if level not in levels:
            raise ContentError(f"payload.level: {level} is not a foxglove.Log level")
        return Event(log_time_ns, levels[level], fields.str("message"))
    if topic == ch.TRUTH:
        return decode_truth(fields)
    if topic == ch.SEAL:
        return Seal(log_time_ns, fields.str("outcome"), fields.int("exit_code"), fields.int("records", minimum=0),
                    fields.str("chain_sha256"))
    if topic == ch.CHAIN:
        return decode_covers(fields)
    return None  # /tf and /cell/shape_line: derived views for Foxglove, checked by the chain only


def decode_covers(fields: Fields) -> list[tuple[int, str]]:
    """A /cell/chain record's (sequence, payload sha256 hex) pairs."""
    covers = []
    for i, item in enumerate(fields.list("covers")):
        if not (isinstance(item, list) and len(item) == 2 and isinstance(item[1], str)):
            raise ContentError(f"payload.covers[{i}]: expected [sequence, sha256]")
        pair = Fields({"seq": item[0], "sha256": item[1]}, f"payload.covers[{i}]")
        covers.append((pair.int("seq", minimum=0), pair.str("sha256")))
    return covers
