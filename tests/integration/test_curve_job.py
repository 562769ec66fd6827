"""The main job through `cell run` on the simulated cell, with the default shape model (the
curve): what the curve model knows (its length against the held length, the longest unseen stretch) reaches the
log, the dashboard's lines and `cell report`, and the shape's empty polynomial
coefficients break none of them, nor Foxglove's line. A log written before those fields
existed still decodes (with nan)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from cell.cli import main
from cell.joblog import channels as ch
from cell.joblog import read_log
from cell.joblog.codec import Fields
from cell.joblog.content import SHAPE_LENGTHS, decode_shape, encode_shape
from cell.sim.metrics import point_to_polyline_m

ROOT = Path(__file__).resolve().parents[2]
JOB = ROOT / "jobs" / "quadratic_dlo8.yaml"


def test_a_curve_job_runs_logs_and_reports(tmp_path, job_run):
    assert "shape_model" not in JOB.read_text()  # the default's, the curve
    log, lines = job_run(JOB)  # the main job's run, which test_jobs_on_sim checks against the truth too
    contents = read_log(log)
    assert contents.seal is not None and contents.seal.outcome == "done"
    fitted = [s for s in contents.shapes.values() if s.status != "lost"]
    assert len(fitted) >= 10
    for shape in fitted:
        assert len(shape.points_base_m) == 100 and shape.coeffs_y.size == 0 and shape.coeffs_z.size == 0
        assert abs(shape.length_m - shape.held_length_m) < 0.05 * shape.held_length_m
        assert 0.0 <= shape.unseen_m < shape.length_m
    errors = [point_to_polyline_m(s.points_base_m, contents.truths[i].centreline_base_m).mean() * 1e3
              for i, s in contents.shapes.items() if s.status != "lost" and i in contents.truths]
    assert np.mean(errors) < 3.0, np.mean(errors)
    assert "tracker tracked" in lines or "tracker degraded" in lines
    # Foxglove's line: the 100 points of each shape
    with open(log, "rb") as stream:  # format 2: Foxglove's protobuf SceneUpdate, decoded by a standard reader
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        shape_lines = [m for _, _, _, m in reader.iter_decoded_messages(topics=[ch.SHAPE_LINE])]
    assert len(shape_lines) == len(contents.shapes)
    assert len(shape_lines[-1].entities[0].lines[0].points) == 100
    # cell report
    assert main(["report", str(log), "--out", str(tmp_path / "report")]) == 0
    summary = (tmp_path / "report" / "summary.md").read_text()
    held_mm = fitted[0].held_length_m * 1e3
    assert f"/ {held_mm:.0f} mm" in summary and "longest unseen stretch" in summary


def test_a_shape_record_without_the_length_fields_decodes_with_nan():
    from cell.values import Shape

    shape = Shape(frame_index=3, status="tracked", points_cam_m=np.zeros((100, 3)), points_base_m=np.ones((100, 3)),
                  pixels=np.zeros((100, 2)), coeffs_y=np.zeros(0), coeffs_z=np.zeros(0), fit_to_cam=np.eye(4),
                  amse_xy_cm2=float("nan"), amse_xz_cm2=float("nan"), length_m=0.5, held_length_m=0.52, unseen_m=0.02)
    record = json.loads(json.dumps(encode_shape(shape)))
    again = decode_shape(Fields(record, "shape"))
    assert (again.length_m, again.held_length_m, again.unseen_m) == (0.5, 0.52, 0.02) and again.coeffs_y.size == 0
    for name in SHAPE_LENGTHS:
        del record[name]
    old = decode_shape(Fields(record, "shape"))
    assert all(np.isnan(getattr(old, name)) for name in SHAPE_LENGTHS)
