"""YUYV colour: the synthetic imager's conversion, and librealsense's back to BGR that live frames and logs share."""

import numpy as np
import pytest

from cell.camera.yuyv import bgr_to_yuyv, yuyv_to_bgr


def test_the_imagers_conversion_is_undone_by_librealsenses_where_a_pixel_pair_shares_its_colour():
    rng = np.random.default_rng(3)
    pairs = rng.integers(0, 256, (48, 32, 3), dtype=np.uint8)
    image = np.repeat(pairs, 2, axis=1)  # each pixel pair one colour: nothing is lost to the shared chroma
    back = yuyv_to_bgr(bgr_to_yuyv(image))
    error = np.abs(back.astype(int) - image)
    assert back.shape == image.shape and back.dtype == np.uint8
    # studio range: 220 levels of Y and 225 of U, V for 256 of B, G, R, and the decoder's fixed point
    assert error.max() <= 5 and error.mean() < 1.5
    grey = np.full((4, 8, 3), 128, np.uint8)
    assert np.abs(yuyv_to_bgr(bgr_to_yuyv(grey)).astype(int) - 128).max() <= 1


def test_the_byte_order_is_y0_u_y1_v_and_a_pair_shares_its_chroma():
    image = np.zeros((2, 8, 3), np.uint8)
    image[:, 0] = (255, 0, 0)  # blue, then black: the pair's U is the mean's, high; its Y differs per pixel
    yuyv = bgr_to_yuyv(image)
    assert yuyv.shape == (2, 8, 2)
    y0, u, y1, v = yuyv[0, 0, 0], yuyv[0, 0, 1], yuyv[0, 1, 0], yuyv[0, 1, 1]
    assert y0 > y1 == 16  # black is Y 16 in studio range
    assert u > 128 > v  # blue: U up, V down
    np.testing.assert_array_equal(yuyv[:, 2:], bgr_to_yuyv(np.zeros((2, 6, 3), np.uint8)))  # the next pairs: black
    decoded = yuyv_to_bgr(yuyv)
    assert decoded[0, 0, 0] > decoded[0, 0, 2] and decoded[0, 1, 0] >= decoded[0, 1, 2]  # both pixels of the pair bluish


def test_decoding_is_the_same_every_time_and_in_any_thread():
    import threading

    yuyv = np.random.default_rng(5).integers(0, 256, (60, 80, 2), dtype=np.uint8)
    first = yuyv_to_bgr(yuyv)
    got = []
    thread = threading.Thread(target=lambda: got.append(yuyv_to_bgr(yuyv)))
    thread.start()
    thread.join()
    np.testing.assert_array_equal(got[0], first)
    np.testing.assert_array_equal(yuyv_to_bgr(yuyv[:30]), first[:30])  # another size, then this one again
    np.testing.assert_array_equal(yuyv_to_bgr(yuyv), first)


@pytest.mark.parametrize("bad, why", [
    (np.zeros((4, 8, 3), np.uint8), "YUYV bytes must be"), (np.zeros((4, 8, 2), np.uint16), "YUYV bytes must be"),
    (np.zeros((0, 8, 2), np.uint8), "YUYV bytes must be"), (np.zeros((4, 5, 2), np.uint8), "even width"),
    # 24 pixels: librealsense would leave the last 8 unconverted, so the image would not decode the same twice
    (np.zeros((3, 8, 2), np.uint8), "groups of 16 pixels")])
def test_what_cannot_be_decoded_exactly_is_refused(bad, why):
    with pytest.raises(ValueError, match=why):
        yuyv_to_bgr(bad)


def test_every_pixel_of_a_decodable_size_is_converted():
    yuyv = np.random.default_rng(0).integers(0, 256, (3, 128, 2), dtype=np.uint8)
    whole = yuyv_to_bgr(yuyv)
    for width in (16, 32, 48, 96):  # 3 x width pixels, a multiple of 16: the decoder's groups cover them all
        np.testing.assert_array_equal(yuyv_to_bgr(np.ascontiguousarray(yuyv[:, :width])), whole[:, :width])


def test_an_odd_width_cannot_be_yuyv():
    with pytest.raises(ValueError, match="even width"):
        bgr_to_yuyv(np.zeros((4, 5, 3), np.uint8))
