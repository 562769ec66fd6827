"""Pick the camera source a job (or the command line) names."""

from __future__ import annotations

from pathlib import Path

from cell.camera.geometry import CameraGeometry, d435i_geometry
from cell.camera.realsense import RealSenseCamera
from cell.camera.recording import RECORDING_SUFFIXES, RecordingCamera
from cell.camera.source import CameraError, CameraSource
from cell.camera.synthetic import Faults, RenderFn, SyntheticCamera
from cell.job import Camera


def open_camera(spec: str, *, job_camera: Camera, render: RenderFn | None = None, processing: str = "raw",
                profile: CameraGeometry | None = None, realtime: bool = True,
                record_to: str | Path | None = None, record_compressed: bool = True,
                faults: Faults | None = None) -> CameraSource:
    """A not yet started source for `spec`: "sim", "realsense", or a path ending in .bag or .db3.

    `job_camera` gives resolution, frame rate and serial. For "sim", `render`
    draws the frames and `profile` is the simulated camera's geometry (default:
    a nominal D435i at the job's resolution); `realtime`, `record_to` and
    `record_compressed` (librealsense's lossless image compression in the
    recording, its default) are the synthetic camera's options, `faults` its
    rehearsed device faults.
    """
    if spec == "sim":
        if render is None:
            raise CameraError("camera source 'sim' needs a render callable (the simulated cell's renderer)")
        geometry = profile or d435i_geometry(job_camera.width_px, job_camera.height_px)
        return SyntheticCamera.from_geometry(geometry, job_camera.fps, render, processing=processing,
                                             record_to=record_to, record_compressed=record_compressed,
                                             realtime=realtime,
                                             faults=faults or Faults())
    if spec == "realsense":
        return RealSenseCamera(job_camera.width_px, job_camera.height_px, job_camera.fps,
                               serial=job_camera.serial, processing=processing)
    if Path(spec).suffix.lower() in RECORDING_SUFFIXES:
        return RecordingCamera(spec, processing=processing)
    raise CameraError(f"camera source {spec!r} is not 'sim', 'realsense', or a recording path ending in "
                      f"{' or '.join(RECORDING_SUFFIXES)}")
