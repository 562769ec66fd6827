"""The job model: every shipped job loads; a bad job names file, line and field."""

from pathlib import Path

import pytest

from cell.job import JobError, load_job, parse_job

JOBS = sorted(Path(__file__).resolve().parent.parent.joinpath("jobs").glob("*.yaml"))
MAIN = Path(__file__).resolve().parent.parent / "jobs" / "quadratic_dlo8.yaml"


@pytest.mark.parametrize("path", JOBS, ids=lambda p: p.stem)
def test_every_shipped_job_loads(path):
    job = load_job(path)
    assert job.name == path.stem
    near, far = job.tracker.depth_band_m
    assert 0 < near < far


def test_the_experiments_of_chapter_6_are_all_there():
    names = {p.stem for p in JOBS}
    expected = {f"linear_dlo{i}" for i in (1, 7, 4)} | {f"sinusoid_2d_dlo{i}" for i in (1, 2, 3, 7)}
    expected |= {f"quadratic_dlo{i}" for i in range(1, 9)} | {"sinusoid_3d_dlo1"}
    assert expected <= names


def test_thesis_defaults_are_the_defaults():
    job = load_job(MAIN)
    t = job.tracker
    assert (t.closing_kernel_px, t.contour_perimeter_ratio, t.voxel_size_m) == (10, 0.2, 0.01)
    assert (t.outlier_neighbours, t.degree, t.lasso_alpha, t.samples) == (30, 4, 1e-7, 100)
    # beyond the thesis where the scoreboard shows better (docs/results.md): the project preset
    assert (t.fit_frame, t.outlier_std_ratio, t.centreline, t.depth_band, t.gate) == (
        "grippers", 2.0, "axis", "fixed", "tube")
    assert job.grip_offsets.right_mm == (-20.0, -20.0, 10.0)
    assert job.grip_offsets.left_mm == (-10.0, 25.0, 0.0)
    assert job.calibration.marker.position_base_m == (0.205, 0.0, -0.005)
    assert job.tracker.depth_band_m == (0.35, 0.43)
    assert job.hsv_lower == (0, 16, 34) and job.hsv_upper == (20, 84, 255)


@pytest.mark.parametrize("old,new,line,field", [
    ("depth_band_m: [0.35, 0.43]", "depth_band_m: [0.45, 0.43]", 43, "tracker.depth_band_m"),
    ("speed_mm_s: 20.0", "speed_mm_s: -3", 10, "motion.speed_mm_s"),
    ("dlo: DLO8", "dlo: DLO9", 7, "dlo"),
    ("speed_mm_s: 20.0", "speed_mm_s: fast", 10, "motion.speed_mm_s"),
])
def test_bad_field_is_named_with_its_line(old, new, line, field):
    text = MAIN.read_text()
    assert old in text
    with pytest.raises(JobError) as info:
        parse_job(text.replace(old, new), "bad.yaml")
    err = info.value
    assert (err.file, err.line, err.field_path) == ("bad.yaml", line, field)
    assert str(err).startswith(f"bad.yaml:{line}: {field}: ")


def test_a_cut_piece_longer_than_the_dlo_is_refused():
    loop = MAIN.parent / "loop_dlo7.yaml"
    assert load_job(loop).scene.free_length_m == 0.02
    with pytest.raises(JobError) as info:  # DLO7 is 1.53 m long, 0.15 m of it held
        parse_job(loop.read_text().replace("free_length_m: 0.02", "free_length_m: 1.5"), "bad.yaml")
    assert info.value.field_path == "scene" and "exceed the 1.53 m of DLO7" in str(info.value)


@pytest.mark.parametrize("axis,words", [("[1.0, 1.0, 0.0]", "must be a unit vector (norm 1.4142) or null"),
                                        ("[.nan, 0.0, 0.0]", "must be a finite number"),
                                        ("[1.0, 0.0]", "must have exactly 3 items, got 2")])
def test_a_dlo_axis_that_is_no_direction_is_refused(axis, words):
    text = MAIN.read_text()
    old = "  left_mm: [-10.0, 25.0, 0.0]\n"
    assert old in text
    with pytest.raises(JobError) as info:
        parse_job(text.replace(old, old + f"  left_dlo_axis_tool: {axis}\n"), "bad.yaml")
    assert str(info.value).startswith("bad.yaml:17: grip_offsets.left_dlo_axis_tool") and words in str(info.value)


def test_the_dlo_axes_default_to_the_tool_x_axis_and_null_asks_for_none():
    job = load_job(MAIN)
    right, left = job.grip_offsets.dlo_axes_tool()
    assert right.tolist() == left.tolist() == [1.0, 0.0, 0.0]
    text = MAIN.read_text().replace("  left_mm: [-10.0, 25.0, 0.0]\n",
                                    "  left_mm: [-10.0, 25.0, 0.0]\n  right_dlo_axis_tool: null\n")
    assert parse_job(text, "free.yaml").grip_offsets.dlo_axes_tool() is None


def test_the_chain_bends_by_the_dlos_own_stiffness_unless_the_job_says():
    """A job's tracker takes the DLO's bending length (EI / weight)^(1/3) from the catalogue, as
    the rod model's hanging cantilever does; a job that sets it keeps its own."""
    from cell.dlos import CATALOGUE
    from cell.tracker.curve import BENDING_REFERENCE_M, bending_weight

    hose, cable = load_job(MAIN.parent / "quadratic_dlo4.yaml"), load_job(MAIN.parent / "loop_dlo7.yaml")
    dlo4 = CATALOGUE["DLO4"]
    assert hose.tracker.dlo_bending_length_m == dlo4.bending_length_m
    assert dlo4.bending_length_m ** 3 == pytest.approx(dlo4.bending_stiffness_nm2 / (dlo4.linear_density_kg_m * 9.81))
    # the stiff hose bends its chain by the cube of its length over the reference; the cable as tuned
    assert bending_weight(hose.tracker) == pytest.approx(
        hose.tracker.curve_bending * (dlo4.bending_length_m / BENDING_REFERENCE_M) ** 3)
    assert 10.0 < bending_weight(hose.tracker) < 20.0
    assert cable.tracker.dlo_bending_length_m < BENDING_REFERENCE_M
    assert bending_weight(cable.tracker) == cable.tracker.curve_bending == 3.0
    assert bending_weight(cable.tracker.replace(dlo_bending_length_m=None)) == 3.0
    text = (MAIN.parent / "quadratic_dlo4.yaml").read_text()
    own = parse_job(text.replace("tracker:\n", "tracker:\n  dlo_bending_length_m: 0.3\n"), "own.yaml")
    assert own.tracker.dlo_bending_length_m == 0.3 and bending_weight(own.tracker) == 3.0
    with pytest.raises(JobError, match="dlo_bending_length_m"):
        parse_job(text.replace("tracker:\n", "tracker:\n  dlo_bending_length_m: -1\n"), "bad.yaml")
