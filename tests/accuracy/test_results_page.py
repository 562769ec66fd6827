"""`bench/accuracy.py --docs PAGE` writes a page of its own: its command block runs it again, its
figures lie beside it (not over docs/results/), and --from-csv writes the same page."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RUN = ["--rate", "1", "--jobs", "loop_dlo7", "--scenarios", "clean", "--methods", "default", "cpd",
       "--methods=-stiffness"]  # a leave-one-out method's name starts with '-': given as --methods=-NAME


def _bench(*args, cwd=ROOT) -> subprocess.CompletedProcess:
    """bench/accuracy.py run as from a terminal, in one process (no Dask cluster)."""
    return subprocess.run([sys.executable, str(ROOT / "bench" / "accuracy.py"), "--no-dask", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def _accuracy(*args, cwd=ROOT):
    done = _bench(*args, cwd=cwd)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_a_page_of_its_own_says_how_it_was_made_and_keeps_its_figures(tmp_path):
    page, csv = tmp_path / "rate.md", tmp_path / "rate.csv"
    figures = sorted(p.stat().st_mtime_ns for p in (ROOT / "docs" / "results").glob("*.png"))
    printed = _accuracy(*RUN, "--docs", str(page), "--csv", str(csv))
    assert "frames at 1 Hz" in printed
    text = page.read_text()
    command = text.split("<!-- scoreboard:command -->\n")[1].split("\n")[0].strip()
    assert command == f"./dev bench accuracy {' '.join(RUN)} --docs {page}"
    # 6 s of run at 1 Hz: 7 frames, both ends included; 3 methods
    assert "21 frame results: 1 jobs x 1 scenarios x 3 methods x frames at 1 Hz." in text
    assert {p.name for p in (tmp_path / "rate").iterdir()} >= {"scenario_errors.png", "frame_errors.png",
                                                                "latency.png", "shapes_tracked.png"}
    assert sorted(p.stat().st_mtime_ns for p in (ROOT / "docs" / "results").glob("*.png")) == figures
    again = tmp_path / "again.md"
    _accuracy("--from-csv", str(csv), *RUN, "--docs", str(again))
    strip = lambda t: t.split("<!-- /scoreboard:command -->")[1]  # noqa: E731
    assert strip(again.read_text()).replace("again", "rate") == strip(text).replace("again", "rate")


def test_a_leave_one_out_method_given_like_an_option_is_named_with_its_spelling():
    done = _bench("--methods", "default", "-farther")
    assert done.returncode == 2
    assert done.stderr.strip().endswith("error: a method whose name starts with '-' is given as --methods=-farther")
