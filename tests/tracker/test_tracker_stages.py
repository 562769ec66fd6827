"""Every stage of the fast pipeline against the literal transcription, on the same frames.

The literal path (cell.tracker.literal) runs librealsense's own hole filling and align,
np.where with the orange image, full-frame OpenCV, a per-pixel rs2_deproject loop,
open3d and scikit-learn's Lasso. The pipeline must give the same masks and the same
cloud bit for bit, the same voxel centres and inliers, and fitted points within 0.1 mm.
"""

import numpy as np
import pytest

import tracker_scene as ts
from cell.tracker import Tracker
from cell.tracker.cloud import cloud_pixels, deproject_pixels, remove_outliers, voxel_centres
from cell.tracker.depth import band_image
from cell.tracker.literal import LibrealsenseCameraSide, track_literal
from cell.tracker.segment import segment

SCENES = {
    "DLO7 quadratic 848x480": dict(width=848, height=480, dlo_name="DLO7", kind="quadratic"),
    "DLO1 sinusoid 848x480": dict(width=848, height=480, dlo_name="DLO1", kind="sinusoid", seed=2),
    "DLO4 translucent 848x480": dict(width=848, height=480, dlo_name="DLO4", kind="quadratic", seed=3),
    "DLO3 sinusoid 1280x720": dict(width=1280, height=720, dlo_name="DLO3", kind="sinusoid", seed=4),
}
BANDS = {"DLO7": (0.38, 0.49), "DLO1": (0.40, 0.49), "DLO4": (0.38, 0.45), "DLO3": (0.40, 0.49)}


def _full(roi, sub, shape, dtype=np.uint8):
    out = np.zeros(shape, dtype)
    if not roi.empty:
        out[roi.slices()] = sub
    return out


@pytest.fixture(scope="module", params=sorted(SCENES))
def case(request):
    kw = SCENES[request.param]
    rig, scene, frame, reply = ts.cached(**kw)
    results = {}
    for fit_frame in ("camera", "grippers"):
        params = ts.params_for(kw["dlo_name"], BANDS[kw["dlo_name"]], fit_frame=fit_frame)
        with LibrealsenseCameraSide(frame) as cam:
            literal = track_literal(frame, reply, params, rig.calibration, cam)
        results[fit_frame] = (params, literal, Tracker(params, rig.calibration).track(frame, reply))
    return rig, frame, reply, results


def test_masks_and_cloud_are_the_literal_ones_bit_for_bit(case):
    rig, frame, reply, results = case
    params, lit, _ = results["grippers"]
    shape = frame.color_bgr.shape[:2]
    band = band_image(frame, params.band_raw(frame.depth_scale_m))
    near, far = params.band_raw(frame.depth_scale_m)
    in_band = (lit.aligned_depth >= near) & (lit.aligned_depth <= far)
    assert np.array_equal(_full(band.roi, band.band, shape) > 0, in_band)
    assert np.array_equal(_full(band.roi, band.depth_raw, shape, np.uint16)[in_band], lit.aligned_depth[in_band])
    seg = segment(frame.color_bgr, band, params)
    assert np.array_equal(_full(seg.roi, seg.hsv_mask, shape), lit.hsv_mask)
    assert np.array_equal(_full(seg.roi, seg.closed, shape), lit.closed)
    assert np.array_equal(_full(seg.roi, seg.contour_mask, shape), lit.contour_mask)
    u, v, raw = cloud_pixels(seg, band)
    cloud = deproject_pixels(frame.color_intrinsics, u, v, raw, frame.depth_scale_m)
    assert len(cloud) > 1000
    assert np.array_equal(cloud, lit.cloud)
    centres = voxel_centres(cloud, params)
    inliers = remove_outliers(centres, params)
    assert np.array_equal(_rows(centres), _rows(lit.downsampled))
    assert np.array_equal(_rows(inliers), _rows(lit.inliers))


@pytest.mark.parametrize("fit_frame", ["camera", "grippers"])
def test_fitted_points_within_a_tenth_of_a_millimetre(case, fit_frame):
    rig, frame, reply, results = case
    params, lit, shape = results[fit_frame]
    assert shape.status == "tracked", shape.message
    assert np.abs(shape.points_cam_m - lit.points_cam).max() < 1e-4
    assert np.abs(shape.points_base_m - lit.points_base).max() < 1e-4
    assert np.allclose(shape.fit_to_cam, lit.fit_to_cam)
    assert np.nanmax(np.abs(shape.pixels - lit.pixels)) < 0.2  # 0.1 mm at 0.45 m is < 0.15 px
    assert shape.amse_xy_cm2 == pytest.approx(lit.amse_xy_cm2, rel=1e-3, abs=1e-4)
    assert shape.amse_xz_cm2 == pytest.approx(lit.amse_xz_cm2, rel=1e-3, abs=1e-4)
    assert shape.counts["inlier_pts"] == len(lit.inliers)


def _rows(points):
    return points[np.lexsort(points.T[::-1])]


def test_an_already_aligned_frame_is_taken_as_it_is(case):
    """A frame whose depth librealsense already hole-filled and aligned gives the same masks,
    cloud and shape as the raw frame the pipeline maps itself."""
    import dataclasses

    rig, frame, reply, results = case
    params, lit, shape = results["grippers"]
    aligned = dataclasses.replace(frame, depth_z16=lit.aligned_depth, depth_aligned=True)
    again = Tracker(params, rig.calibration).track(aligned, reply)
    for key in ("band_px", "hsv_px", "contour_px", "cloud_pts", "inlier_pts"):
        assert again.counts[key] == shape.counts[key], key
    assert np.array_equal(again.points_cam_m, shape.points_cam_m)


def test_an_hsv_band_that_takes_the_orange_too(case):
    """If the painted orange passes the colour mask, everything outside the depth band is
    mask: the region of interest is then the whole image, as in the thesis."""
    rig, frame, reply, results = case
    params = results["grippers"][0].replace(hsv_lower=(5, 150, 150), hsv_upper=(25, 255, 255))
    with LibrealsenseCameraSide(frame) as cam:
        lit = track_literal(frame, reply, params, rig.calibration, cam)
    band = band_image(frame, params.band_raw(frame.depth_scale_m))
    seg = segment(frame.color_bgr, band, params)
    assert seg.roi.shape == frame.color_bgr.shape[:2]
    assert np.array_equal(seg.contour_mask, lit.contour_mask) and seg.contour_px > frame.color_bgr.shape[0] * 100


def test_hsv_of_pixels_in_one_row_is_that_of_the_whole_image():
    """segment converts only the band's pixels, gathered into one row: OpenCV's BGR to HSV
    must work pixel by pixel, whatever the image's shape (every 24-bit colour, at offsets)."""
    import cv2

    every = np.arange(1 << 24, dtype=np.uint32)
    bgr = np.stack([(every >> 16) & 255, (every >> 8) & 255, every & 255], axis=-1).astype(np.uint8)
    whole = cv2.cvtColor(bgr.reshape(4096, 4096, 3), cv2.COLOR_BGR2HSV).reshape(-1, 3)
    for offset in (0, 1, 7):
        row = cv2.cvtColor(np.ascontiguousarray(bgr[offset:])[None], cv2.COLOR_BGR2HSV)[0]
        assert np.array_equal(row, whole[offset:])
    picked = np.random.default_rng(5).integers(0, 1 << 24, 9000)
    assert np.array_equal(cv2.cvtColor(bgr[picked][None], cv2.COLOR_BGR2HSV)[0], whole[picked])


@pytest.mark.parametrize("shape", [(480, 848), (291, 848), (224, 601), (3, 2), (1, 5)])
def test_the_half_resolution_colour_mask_is_every_second_pixel_of_the_full_one(case, shape):
    """The blob check's colour mask (cell.tracker.blobs) at half resolution: exactly every
    second pixel of every second row of the full-resolution mask, odd sizes included, and
    `doubled` lays each back over its 2 x 2 square."""
    from cell.tracker.roi import Roi, doubled, halved
    from cell.tracker.segment import colour_mask

    _, frame, _, results = case
    params = results["grippers"][0]
    h, w = shape
    x0, y0 = min(3, frame.color_bgr.shape[1] - w), min(5, frame.color_bgr.shape[0] - h)
    roi = Roi(x0, y0, x0 + w, y0 + h)
    full = colour_mask(frame.color_bgr, roi, params)
    half = colour_mask(frame.color_bgr, roi, params, half=True)
    assert half.shape == (h // 2, w // 2)
    assert np.array_equal(half, full[:2 * (h // 2):2, :2 * (w // 2):2])
    assert np.array_equal(halved(full), half)
    back = doubled(half, full.shape)
    assert back.shape == full.shape
    assert np.array_equal(back[:2 * (h // 2), :2 * (w // 2)], np.repeat(np.repeat(half, 2, 0), 2, 1))
    assert not back[2 * (h // 2):].any() and not back[:, 2 * (w // 2):].any()
