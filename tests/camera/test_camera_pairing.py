"""Depth and colour frames paired by timestamp (cell.camera.pairing), whatever order they come in."""

import pyrealsense2 as rs
import pytest

from cell.camera.pairing import StreamPairer, pair_tolerance_ms

D, C = rs.stream.depth, rs.stream.color
PERIOD_MS = 1000.0 / 30


def feed(pairer, arrivals):
    """(stream, number, timestamp_ms) in arrival order -> the (depth, colour) numbers paired."""
    pairs = []
    for stream, number, t_ms in arrivals:
        pairs += [(d, c) for d, c in pairer.add(stream, (stream, number), t_ms)]
    return [(d[1], c[1]) for d, c in pairs]


def test_depth_frames_before_the_first_colour_frame_wait_for_it():
    # what rs.syncer drops: a stream it has not seen yet is not waited for
    pairer = StreamPairer(pair_tolerance_ms(30, 30))
    arrivals = [(D, n, n * PERIOD_MS) for n in range(3)] + [(C, n, n * PERIOD_MS) for n in range(3)]
    assert feed(pairer, arrivals) == [(0, 0), (1, 1), (2, 2)]
    pairer.finish()
    assert pairer.edge_drops == 0


def test_streams_offset_by_less_than_half_a_period_pair_frame_by_frame():
    pairer = StreamPairer(pair_tolerance_ms(30, 30))
    arrivals = []
    for n in range(5):  # colour 14 ms after depth (unsynchronised sensors), arriving in either order
        both = [(D, n, 1000.0 + n * PERIOD_MS), (C, n, 1014.0 + n * PERIOD_MS)]
        arrivals += both if n % 2 else both[::-1]
    assert feed(pairer, arrivals) == [(n, n) for n in range(5)]


def test_a_frame_whose_partner_is_missing_is_dropped_and_counted_at_the_edges():
    pairer = StreamPairer(pair_tolerance_ms(30, 30))
    depth = [(D, n, n * PERIOD_MS) for n in range(6)]
    color = [(C, n, n * PERIOD_MS) for n in range(6) if n not in (0, 2, 5)]  # lost: the first, one, the last
    arrivals = [a for pair in zip(depth, color + [None] * 3) for a in pair if a is not None]
    assert feed(pairer, arrivals) == [(1, 1), (3, 3), (4, 4)]
    assert pairer.edge_drops == 1  # depth 0; depth 2 is a gap in the delivered numbers
    pairer.finish()
    assert pairer.edge_drops == 2  # and depth 5
    assert pairer.unpaired_depth == 3


def test_the_slower_stream_pairs_with_the_nearest_frame_of_the_faster():
    pairer = StreamPairer(pair_tolerance_ms(90, 30))
    depth = [(D, n, n * 1000.0 / 90) for n in range(9)]
    color = [(C, n, 1.0 + n * PERIOD_MS) for n in range(3)]
    assert feed(pairer, depth + color) == [(0, 0), (3, 1), (6, 2)]


@pytest.mark.parametrize("fps, expected_ms", [((30, 30), 500 / 30), ((90, 30), 500 / 90), ((0, 0), 500 / 30)])
def test_the_tolerance_is_half_the_faster_streams_period(fps, expected_ms):
    assert pair_tolerance_ms(*fps) == pytest.approx(expected_ms)
