"""The log's channels per format version: one topic, one schema; the same tables for writer, reader and audit.

Format 1: every channel JSON (jsonschema), images as base64. Format 2: the
channels Foxglove has a schema for (images, transforms, the tracked line,
events) in Foxglove's protobuf schemas, images as bytes; the project's own
channels JSON as in format 1; and `/cell/chain`, which chains the protobuf
records (they have no room for `seq` and `prev`). Format 2's colour is the
camera's YUYV bytes, a `yuyv` `foxglove.RawImage`, for a camera that delivers
YUYV (a D435i, the synthetic one); a PNG `foxglove.CompressedImage` of the BGR
image for one that delivered BGR (a recording of rgb8); format 2 logs written
before PNG colour carry a `bgr8` `foxglove.RawImage`. The reader takes each
(`ALTERNATIVES` holds the RawImage declaration): the channel's schema and the
image's encoding say which.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from foxglove import messages as fm

from cell.joblog import foxglove_json as foxglove

#: Bumped when a channel's content changes meaning; the reader reads every version listed in FORMATS.
FORMAT_VERSION = 2
SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"


def library_prefix(version: int) -> str:
    """The MCAP header's library field starts with this, so a reader tells a job log (and its format) from other MCAP files."""
    return f"cell.joblog/{version}"

JOB = "/cell/job"
VERSIONS = "/cell/versions"
CALIBRATION = "/cell/calibration"
TF = "/tf"
FRAME = "/cell/frame"
COLOR = "/camera/color"
DEPTH = "/camera/depth"
GRIPPERS = "/cell/grippers"
SHAPE = "/cell/shape"
SHAPE_LINE = "/cell/shape_line"
STATE = "/cell/state"
EVENTS = "/cell/events"
SEAL = "/cell/seal"
#: the simulated cell's ground truth for a frame (absent on a real cell)
TRUTH = "/sim/truth"


CHAIN = "/cell/chain"


@dataclass(frozen=True)
class ChannelSpec:
    topic: str
    schema_name: str
    schema: dict[str, Any] = field(default_factory=dict)
    #: a Foxglove protobuf channel: its payload is the message alone, chained by /cell/chain
    native: bool = False

    @property
    def chained(self) -> bool:
        """The payload carries `seq` and `prev` itself."""
        return not self.native

    @property
    def schema_encoding(self) -> str:
        return "protobuf" if self.native else SCHEMA_ENCODING

    @property
    def message_encoding(self) -> str:
        return "protobuf" if self.native else MESSAGE_ENCODING

    @property
    def schema_bytes(self) -> bytes:
        if self.native:
            return bytes(_NATIVE[self.schema_name].get_schema().data)
        return json.dumps(self.schema, sort_keys=True, separators=(",", ":")).encode()


#: The Foxglove SDK's message classes by schema name (their protobuf descriptors are the channels' schemas).
_NATIVE = {cls.get_schema().name: cls for cls in (fm.RawImage, fm.CompressedImage, fm.FrameTransform, fm.SceneUpdate,
                                                   fm.Log)}


_CHAIN = {
    "seq": {"type": "integer", "minimum": 0, "description": "position of the record in the log, from 0"},
    "prev": {"type": "string", "description": "hex sha256 chain digest of all records before this one"},
}
_ARRAY = {"type": "object", "properties": {"dtype": {"type": "string"}, "shape": {"type": "array"}, "data": {"type": "array"}}}
_NUMBER = {"type": ["number", "string"], "description": "a number; non-finite values as 'inf', '-inf', 'nan[:bits]'"}


def _own(title: str, description: str, **properties: Any) -> dict[str, Any]:
    return {"title": title, "description": description, "type": "object", "properties": {**_CHAIN, **properties}}


def _with_chain(schema: dict[str, Any], **extra: Any) -> dict[str, Any]:
    return {**schema, "properties": {**schema["properties"], **_CHAIN, **extra}}


_FRAME_INDEX = {"type": "integer", "minimum": 0, "description": "index of the camera frame this record belongs to"}

#: Format 1: every channel JSON.
CHANNELS: tuple[ChannelSpec, ...] = (
    ChannelSpec(JOB, "cell.Job", _own("cell.Job", "The job file verbatim and its sha256",
                                      job_path={"type": "string"}, sha256={"type": "string"}, text={"type": "string"},
                                      format={"type": "integer"})),
    ChannelSpec(VERSIONS, "cell.Versions", _own("cell.Versions", "Versions of the software that wrote the log",
                                                versions={"type": "object"})),
    ChannelSpec(CALIBRATION, "cell.Calibration", _own("cell.Calibration", "A_c^b: p_base = cam_to_base @ p_cam",
                                                      cam_to_base=_ARRAY, marker_to_cam=_ARRAY,
                                                      reprojection_px=_NUMBER, frames_used={"type": "integer"})),
    ChannelSpec(TF, "foxglove.FrameTransform", _with_chain(foxglove.FRAME_TRANSFORM_SCHEMA)),
    ChannelSpec(FRAME, "cell.FrameMeta", _own("cell.FrameMeta", "A camera frame's metadata; its images are on /camera/*",
                                              index={"type": "integer"}, timestamp_ms=_NUMBER, depth_scale_m=_NUMBER,
                                              color_intrinsics={"type": "object"}, depth_intrinsics={"type": "object"},
                                              depth_to_color={"type": "object"}, depth_aligned={"type": "boolean"})),
    ChannelSpec(COLOR, "foxglove.RawImage", _with_chain(foxglove.RAW_IMAGE_SCHEMA, frame_index=_FRAME_INDEX)),
    ChannelSpec(DEPTH, "foxglove.RawImage", _with_chain(foxglove.RAW_IMAGE_SCHEMA, frame_index=_FRAME_INDEX)),
    ChannelSpec(GRIPPERS, "cell.GripperReply", _own("cell.GripperReply", "Both grip points in the base frame (m)",
                                                    frame_index=_FRAME_INDEX, right_base_m=_ARRAY, left_base_m=_ARRAY,
                                                    phase={"type": "integer"}, status={"type": "integer"},
                                                    rtt_ms=_NUMBER, t_monotonic_s=_NUMBER,
                                                    right_tangent_base=_ARRAY, left_tangent_base=_ARRAY)),
    ChannelSpec(SHAPE, "cell.Shape", _own("cell.Shape", "The tracker's output for one frame, with diagnostics",
                                          frame_index=_FRAME_INDEX, status={"type": "string"},
                                          points_cam_m=_ARRAY, points_base_m=_ARRAY, pixels=_ARRAY,
                                          coeffs_y=_ARRAY, coeffs_z=_ARRAY, fit_to_cam=_ARRAY,
                                          amse_xy_cm2=_NUMBER, amse_xz_cm2=_NUMBER, counts={"type": "object"},
                                          latency_ms={"type": "object"}, message={"type": "string"})),
    ChannelSpec(SHAPE_LINE, "foxglove.SceneUpdate", _with_chain(foxglove.SCENE_UPDATE_SCHEMA, frame_index=_FRAME_INDEX)),
    ChannelSpec(STATE, "cell.Transition", _own("cell.Transition", "A supervisor state change",
                                               source={"type": "string"}, dest={"type": "string"},
                                               trigger={"type": "string"})),
    ChannelSpec(EVENTS, "foxglove.Log", _with_chain(foxglove.LOG_SCHEMA)),
    ChannelSpec(TRUTH, "cell.GroundTruth", _own("cell.GroundTruth", "The simulated DLO's true centreline between "
                                                "the grippers (base and camera frames, m)",
                                                frame_index=_FRAME_INDEX, centreline_base_m=_ARRAY,
                                                centreline_cam_m=_ARRAY)),
    ChannelSpec(SEAL, "cell.Seal", _own("cell.Seal", "The last record: outcome, record count and chain digest",
                                        outcome={"type": "string"}, exit_code={"type": "integer"},
                                        records={"type": "integer"}, chain_sha256={"type": "string"})),
)

_COVERS = {"type": "array", "description": "[sequence, hex sha256 of the payload] of each protobuf record since the "
                                        "last chained record",
           "items": {"type": "array", "prefixItems": [{"type": "integer"}, {"type": "string"}]}}
#: Format 2: the Foxglove channels in Foxglove's protobuf schemas, the project's own ones as in format 1.
_NATIVE_TOPICS = {TF, COLOR, DEPTH, SHAPE_LINE, EVENTS}
_SCHEMAS_V2 = {COLOR: "foxglove.CompressedImage"}
CHANNELS_V2: tuple[ChannelSpec, ...] = tuple(
    ChannelSpec(spec.topic, _SCHEMAS_V2.get(spec.topic, spec.schema_name), native=True)
    if spec.topic in _NATIVE_TOPICS else spec
    for spec in CHANNELS if spec.topic != SEAL
) + (
    ChannelSpec(CHAIN, "cell.Chain", _own("cell.Chain", "Chains the protobuf records before it, which carry no "
                                          "seq or prev", covers=_COVERS)),
    next(spec for spec in CHANNELS if spec.topic == SEAL),
)

#: Format version -> its channels by topic.
FORMATS: dict[int, dict[str, ChannelSpec]] = {1: {s.topic: s for s in CHANNELS}, 2: {s.topic: s for s in CHANNELS_V2}}
#: Format version -> topic -> the other declaration a format allows there, read as well: format 2's colour as a
#: RawImage (the camera's yuyv bytes; bgr8 in logs written before PNG colour) instead of a PNG.
ALTERNATIVES: dict[int, dict[str, ChannelSpec]] = {2: {COLOR: ChannelSpec(COLOR, "foxglove.RawImage", native=True)}}


def accepted(version: int, topic: str) -> tuple[ChannelSpec, ...]:
    """The declarations a reader of format `version` takes for `topic`: the format's own first."""
    found = [spec for spec in (FORMATS[version].get(topic), ALTERNATIVES.get(version, {}).get(topic)) if spec]
    return tuple(found)
