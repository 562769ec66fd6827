"""processing="librealsense": librealsense's hole filling (mode 0, fill from left) and align, as thesis 4.1."""

import numpy as np
import pyrealsense2 as rs
from camera_helpers import assert_delivered, synthetic

from cell.camera import CameraGeometry
from cell.camera.geometry import extrinsics_to_rs, intrinsics_to_rs
from cell.values import Extrinsics, Intrinsics

NEAR, FAR = 500, 700  # z16 counts (mm)


def test_aligned_frames_carry_the_colour_geometry(small_geometry, scene):
    with synthetic(small_geometry, scene, processing="librealsense") as camera:
        frame = camera.next_frame()
        assert camera.depth_intrinsics == small_geometry.color_intrinsics
    assert frame.depth_aligned
    assert frame.depth_z16.shape == frame.color_bgr.shape[:2] == (60, 80)
    assert frame.depth_intrinsics == frame.color_intrinsics == small_geometry.color_intrinsics
    np.testing.assert_array_equal(frame.depth_to_color.rotation, np.eye(3))
    np.testing.assert_array_equal(frame.depth_to_color.translation_m, np.zeros(3))
    assert_delivered(frame, scene.images(0)[0])  # colour is untouched by the depth blocks


def test_a_hole_is_filled_from_its_left_neighbour_before_align():
    # a D435i-like pair: the colour lens is longer, so every colour pixel gets a depth pixel
    depth_intrinsics = Intrinsics(64, 48, 31.5, 23.5, 50.0, 50.0, "brown_conrady")
    color_intrinsics = Intrinsics(80, 60, 39.5, 29.5, 70.0, 70.0, "brown_conrady")
    translation_m = np.array([0.0148, 0.0, 0.0], dtype=np.float32).astype(np.float64)
    geometry = CameraGeometry(color_intrinsics, depth_intrinsics, Extrinsics(np.eye(3), translation_m), 0.001)
    depth_z16 = np.full((48, 64), NEAR, np.uint16)
    depth_z16[:, 20:26] = FAR  # a far stripe, left of hole A
    depth_z16[22, 39:45] = FAR  # a far bar, above hole B
    holes = {(24, 26): FAR, (24, 40): NEAR}  # (middle row, first column): the value on the hole's left
    for row, column in holes:
        depth_z16[row - 1:row + 2, column:column + 4] = 0
    # Hole A has FAR on its left and NEAR above, hole B NEAR on its left and FAR above: filling
    # from the farthest neighbour (mode 1) would make B FAR, from the nearest (mode 2) A NEAR.
    # Holes are three rows tall because align keeps the nearest of overlapping depth pixels.
    render = lambda n, t_s: (np.zeros((60, 80, 3), np.uint8), depth_z16)  # noqa: E731
    with synthetic(geometry, render, processing="librealsense") as camera:
        aligned = camera.next_frame().depth_z16
    with synthetic(geometry, render) as camera:
        raw = camera.next_frame().depth_z16
    np.testing.assert_array_equal(raw, depth_z16)
    depth_rs, color_rs = intrinsics_to_rs(depth_intrinsics), intrinsics_to_rs(color_intrinsics)
    to_color = extrinsics_to_rs(geometry.depth_to_color)
    for (row, column), left_value in holes.items():
        for x in range(column, column + 4):
            point = rs.rs2_deproject_pixel_to_point(depth_rs, [x, row], left_value / 1000)
            u, v = rs.rs2_project_point_to_pixel(color_rs, rs.rs2_transform_point_to_point(to_color, point))
            assert aligned[round(v), round(u)] == left_value, (row, x)


def test_the_chain_equals_hole_filling_and_align_applied_by_hand(small_geometry, scene, tmp_path):
    # The recorder sits before the processing blocks, so the recording holds the raw frames;
    # apply the thesis's blocks to them with plain pyrealsense2 and compare, frame number by frame
    # number: the pipeline's syncer drops a frameset that is not taken in time (librealsense
    # issue 1180), so the loop only keeps each one and the blocks run after it. Framesets are
    # lost all the same on a loaded machine (with other test workers beside it, 4 of 5 before
    # the first wait): what is compared is every frame both sides have, at least one
    path = tmp_path / "raw.db3"
    with synthetic(small_geometry, scene, processing="librealsense", record_to=path) as camera:
        delivered = [camera.next_frame() for _ in range(5)]
    pipeline, config = rs.pipeline(), rs.config()
    config.enable_device_from_file(str(path), repeat_playback=False)
    config.resolve(rs.pipeline_wrapper(pipeline)).get_device().as_playback().set_real_time(False)
    pipeline.start(config)
    hole_filling, align = rs.hole_filling_filter(0), rs.align(rs.stream.color)
    by_hand = {}
    try:
        played = []
        while len(played) < len(delivered):
            ok, frameset = pipeline.try_wait_for_frames(2000)
            if not ok:
                break
            frameset.keep()
            played.append(frameset)
        for frameset in played:
            raw = frameset.get_depth_frame()
            number = raw.get_frame_number()
            np.testing.assert_array_equal(np.asanyarray(raw.get_data()), scene.images(number)[1])
            done = align.process(hole_filling.process(frameset).as_frameset()).get_depth_frame()
            by_hand[number] = np.asanyarray(done.get_data()).copy()
    finally:
        pipeline.stop()
    matched = [frame for frame in delivered if frame.index in by_hand]
    assert matched, (sorted(by_hand), [f.index for f in delivered])
    for frame in matched:
        np.testing.assert_array_equal(frame.depth_z16, by_hand[frame.index])
        assert np.count_nonzero(frame.depth_z16) > 0.5 * frame.depth_z16.size
