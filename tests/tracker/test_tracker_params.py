"""TrackerParams: one declaration per field, the presets, validation in one place, the job's values."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from cell.dlos import CATALOGUE
from cell.job import JobError, load_job, parse_job
from cell.tracker import PRESETS, Tracker, TrackerError, TrackerParams

JOBS = Path(__file__).resolve().parents[2] / "jobs"
MAIN = JOBS / "quadratic_dlo8.yaml"


def test_the_thesis_preset_is_the_thesis():
    p = TrackerParams(preset="thesis")
    assert (p.closing_kernel_px, p.contour_perimeter_ratio, p.voxel_size_m) == (10, 0.2, 0.01)
    assert (p.outlier_neighbours, p.outlier_std_ratio, p.degree, p.lasso_alpha, p.samples) == (30, 0.1, 4, 1e-7, 100)
    assert (p.fit_frame, p.centreline, p.gate, p.depth_band, p.shape_model) == (
        "camera", "surface", "none", "fixed", "polynomial")


def test_the_project_preset_is_the_default_and_a_given_field_wins():
    p = TrackerParams()
    assert p.preset == "project"
    assert all(getattr(p, name) == value for name, value in PRESETS["project"].items())
    # a field given with a preset overrides it, even where it equals the other preset's value
    q = TrackerParams(preset="thesis", gate="tube", fit_frame="grippers")
    assert (q.gate, q.fit_frame, q.centreline, q.outlier_std_ratio) == ("tube", "grippers", "surface", 0.1)
    assert set(PRESETS["thesis"]) == set(PRESETS["project"])


def test_the_hole_filling_is_the_shape_models_unless_named():
    assert TrackerParams().hole_filling_used == "farther"  # the curve model's
    assert TrackerParams(preset="thesis").hole_filling_used == "left"  # the polynomials', librealsense's
    assert TrackerParams(shape_model="polynomial").hole_filling_used == "left"
    assert TrackerParams(preset="thesis", shape_model="curve").hole_filling_used == "farther"
    # resolved where it is used: a copy with another shape model gets that model's
    assert TrackerParams().replace(shape_model="polynomial").hole_filling_used == "left"
    # a named one wins, and a copy keeps it
    named = TrackerParams(hole_filling="left")
    assert named.hole_filling_used == named.replace(shape_model="curve").hole_filling_used == "left"
    text = MAIN.read_text().replace("tracker:\n", "tracker:\n  shape_model: polynomial\n  hole_filling: farther\n", 1)
    assert parse_job(text, "farther.yaml").tracker.hole_filling_used == "farther"


def test_the_job_section_is_the_tracker_parameters():
    job = load_job(MAIN)
    p = job.tracker
    assert isinstance(p, TrackerParams)
    assert p.depth_band_m == (0.35, 0.43)
    assert p.hsv_lower == (0, 16, 34) and p.hsv_upper == (20, 84, 255)
    assert p.dlo_diameter_m == CATALOGUE["DLO8"].diameter_m
    assert p.held_length_m == job.scene.held_length_m
    Tracker(p, _identity_calibration())  # nothing left unset


def test_a_job_takes_the_thesis_preset_by_name_plus_overrides():
    text = MAIN.read_text().replace("tracker:\n", "tracker:\n  preset: thesis\n  gate: tube\n", 1)
    p = parse_job(text, "thesis.yaml").tracker
    assert (p.preset, p.fit_frame, p.outlier_std_ratio, p.centreline, p.gate) == ("thesis", "camera", 0.1,
                                                                                  "surface", "tube")
    assert p.depth_band_m == (0.35, 0.43)


@pytest.mark.parametrize("field,value,message", [
    ("preset", "mine", "must be one of thesis, project"),
    ("shape_model", "spline", "must be one of polynomial, curve"),
    ("curve_nodes", 3, "must be >= 8"),
])
def test_a_bad_tracker_field_in_a_job_names_its_line(field, value, message):
    text = MAIN.read_text().replace("tracker:\n", f"tracker:\n  {field}: {value}\n", 1)
    line = text.splitlines().index(f"  {field}: {value}") + 1
    with pytest.raises(JobError) as info:
        parse_job(text, "bad.yaml")
    assert (info.value.line, info.value.field_path) == (line, f"tracker.{field}")
    assert message in str(info.value)


def test_a_cross_field_problem_in_a_job_names_the_field():
    text = MAIN.read_text().replace("hsv_upper: [20, 84, 255]", "hsv_upper: [10, 84, 255]")
    text = text.replace("hsv_lower: [0, 16, 34]", "hsv_lower: [15, 16, 34]")
    with pytest.raises(JobError) as info:
        parse_job(text, "bad.yaml")
    assert info.value.field_path == "tracker.hsv_upper"
    assert text.splitlines()[info.value.line - 1].strip().startswith("hsv_upper")


@pytest.mark.parametrize("path", sorted(JOBS.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_job_gives_complete_parameters(path):
    job = load_job(path)
    assert not job.tracker.missing()
    assert job.tracker.hsv_lower == (job.tracker.hsv_lower or job.dlo_spec.hsv_lower)


def test_a_tracker_refuses_parameters_left_to_the_dlo():
    with pytest.raises(TrackerError, match="hsv_lower, hsv_upper, dlo_diameter_m not set"):
        Tracker(TrackerParams(), _identity_calibration())


@pytest.mark.parametrize("change,field", [
    (dict(depth_band_m=(0.5, 0.4)), "depth_band_m"),
    (dict(depth_band_m=(0.0, 0.4)), "depth_band_m"),
    (dict(depth_band_m=(0.3, float("nan"))), "depth_band_m"),
    (dict(depth_band_m=(0.3,)), "depth_band_m"),
    (dict(hsv_lower=(180, 0, 0), hsv_upper=(180, 255, 255)), "hsv_lower"),
    (dict(hsv_lower=(10, 0, 0), hsv_upper=(5, 255, 255)), "hsv_upper"),
    (dict(hsv_lower=(0, 0, 0), hsv_upper=(179, 256, 255)), "hsv_upper"),
    (dict(hsv_lower=(1.5, 0, 0), hsv_upper=(5, 255, 255)), "hsv_lower"),
    (dict(hsv_lower=(1, 0, 0)), "hsv_upper"),
    (dict(closing_kernel_px=0), "closing_kernel_px"),
    (dict(closing_kernel_px=2.5), "closing_kernel_px"),
    (dict(contour_perimeter_ratio=0.0), "contour_perimeter_ratio"),
    (dict(voxel_size_m=-0.01), "voxel_size_m"),
    (dict(outlier_neighbours=0), "outlier_neighbours"),
    (dict(outlier_std_ratio=float("inf")), "outlier_std_ratio"),
    (dict(degree=0), "degree"),
    (dict(lasso_alpha=-1e-7), "lasso_alpha"),
    (dict(samples=1), "samples"),
    (dict(fit_frame="world"), "fit_frame"),
    (dict(min_cloud_points=True), "min_cloud_points"),
    (dict(shape_model="spline"), "shape_model"),
    (dict(held_length_m=0.0), "held_length_m"),
    (dict(grip_sigma_m=-1.0), "grip_sigma_m"),
    (dict(preset="mine"), "preset"),
])
def test_bad_values_name_the_field(change, field):
    with pytest.raises(TrackerError) as err:
        TrackerParams(**change)
    assert str(err.value).startswith(field)
    assert err.value.problem[0] == field


def test_values_are_coerced_to_their_declared_types():
    p = TrackerParams(depth_band_m=[np.float32(0.3), 1], closing_kernel_px=np.int64(7), voxel_size_m=1 / 100,
                      hsv_lower=np.array([1, 2, 3]), hsv_upper=[4.0, 5, 6])
    assert p.depth_band_m == (float(np.float32(0.3)), 1.0) and type(p.depth_band_m[1]) is float
    assert type(p.closing_kernel_px) is int and p.hsv_lower == (1, 2, 3) and p.hsv_upper == (4, 5, 6)


def test_parameters_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        TrackerParams().degree = 3
    assert TrackerParams().replace(degree=3).degree == 3


@pytest.mark.parametrize("scale", [0.001, float(np.float32(0.001)), 0.000125, float(np.float32(0.0001))])
@pytest.mark.parametrize("band", [(0.38, 0.49), (0.35, 0.43), (0.4, 0.4000001), (0.123456, 0.654321)])
def test_band_in_raw_units_is_the_thesis_float_comparison(scale, band):
    near_raw, far_raw = TrackerParams(depth_band_m=band).band_raw(scale)
    d = np.arange(0, 65536)
    thesis = (d >= band[0] / scale) & (d <= band[1] / scale)
    ours = (d >= near_raw) & (d <= far_raw)
    assert np.array_equal(thesis, ours)
    assert near_raw == max(1, math.ceil(band[0] / scale))


def test_band_raw_takes_numpy_scalars_and_refuses_nonsense():
    p = TrackerParams(depth_band_m=(0.38, 0.49))
    assert p.band_raw(np.float32(0.001)) == p.band_raw(float(np.float32(0.001)))
    for bad in (0.0, -0.001, float("nan"), None, "0.001", True):
        with pytest.raises(TrackerError, match="depth_scale_m"):
            p.band_raw(bad)


def _identity_calibration():
    from cell.values import Calibration

    return Calibration(cam_to_base=np.eye(4))
