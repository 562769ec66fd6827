"""The dependencies in pyproject.toml are what cell/ imports, and their floors are real.

Everything is read from pyproject.toml and from the code, so a dependency added
there (or an import added to cell/) is covered without touching this file. The
slow test builds a fresh environment from the declared minimums (`NAME==FLOOR`
for every runtime dependency, from the package registry) and runs the tests
that exercise what the cell calls of each of them.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
RUNTIME = [Requirement(r) for r in PROJECT["dependencies"]]
EXTRAS = {extra: [Requirement(r) for r in reqs] for extra, reqs in PROJECT["optional-dependencies"].items()}
#: the test tools the floor tests need, installed at their own floors
FLOOR_TEST_TOOLS = ("pytest", "hypothesis", "mcap-protobuf-support")  # the last: the log tests decode with it
#: quick tests that exercise what the cell calls of each dependency (a dependency without an
#: entry gets the tests that import a module of cell/ importing it; see `floor_tests_for`)
FLOOR_TESTS = {
    "numpy": ["tests/test_dashboard.py", "tests/tracker/test_tracker_realframe.py"],
    "scipy": ["tests/test_rotations.py", "tests/sim/test_sim_rod.py"],
    "opencv-python-headless": ["tests/tracker/test_tracker_realframe.py"],
    "open3d-cpu": ["tests/tracker/test_tracker_realframe.py"],  # the thesis's literal pipeline
    "scikit-learn": ["tests/tracker/test_tracker_realframe.py"],
    "pyrealsense2": ["tests/camera/test_camera_processing.py", "tests/tracker/test_tracker_realframe.py"],
    "pyyaml": ["tests/test_job.py"],
    "rich": ["tests/test_dashboard.py"],
    "mcap": ["tests/joblog/test_joblog_roundtrip.py"],
    "zstandard": ["tests/joblog/test_joblog_audit.py"],  # cut and corrupt chunks, decompressed by hand
    "isal": ["tests/joblog/test_joblog_audit.py"],  # the CRCs of chunks and data section, written and checked
    "fpng": ["tests/joblog/test_joblog_png.py"],  # the colour PNG, on a real frame and on bad input
    "orjson": ["tests/joblog/test_joblog_roundtrip.py"],  # the JSON records, every float bit-exact
    "matplotlib": ["tests/joblog/test_joblog_report_cli.py"],
    # format 2 logs: Foxglove's protobuf messages written, read back, audited
    "foxglove-sdk": ["tests/joblog/test_joblog_audit.py"],
    "foxglove-schemas-protobuf": ["tests/joblog/test_joblog_audit.py"],
    "protobuf": ["tests/joblog/test_joblog_audit.py"],
    # the compiled kernels: align's mapping and z-buffer against librealsense's, the EM steps, the tube
    "numba": ["tests/tracker/test_tracker_camera.py", "tests/tracker/test_tracker_curve.py",
              "tests/tracker/test_tracker_beyond.py"],
    # the supervisor's state machine, and every room at once: one whole job on the simulated cell
    "transitions": ["tests/faults/test_fault_matrix.py::test_fault[healthy run (for comparison)]"],
}
#: tests of the files above left out of the floors' run: they call nothing of a dependency that the
#: rest of their file does not (the new shapes: the rod's banded solver along four more jobs' paths,
#: as the other rod tests call it, for a third of the floors' test time)
FLOOR_DESELECTED = ["tests/sim/test_sim_rod.py::test_the_new_shapes_are_what_their_jobs_say"]


def third_party_imports() -> dict[str, list[str]]:
    """Top-level module -> the files of cell/ that import it, for every module outside the standard library."""
    found: dict[str, list[str]] = {}
    for path in sorted((ROOT / "cell").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for top in {name.split(".")[0] for name in names} - set(sys.stdlib_module_names) - {"cell"}:
                found.setdefault(top, []).append(str(path.relative_to(ROOT)))
    return found


def declared(requirements) -> set[str]:
    return {canonicalize_name(r.name) for r in requirements}


def floor(requirement: Requirement) -> str:
    """The version a `>=` requirement names: the oldest it admits."""
    lows = [s.version for s in requirement.specifier if s.operator in (">=", "==")]
    assert len(lows) == 1, f"{requirement}: give one floor (>=X)"
    return lows[0]


def test_every_third_party_import_of_the_package_is_a_declared_dependency():
    distributions = metadata.packages_distributions()  # module -> installed distributions that provide it
    runtime = declared(RUNTIME)
    imports = third_party_imports()
    assert {"numpy", "scipy", "zstandard", "mcap"} <= set(imports)
    missing = {module: files for module, files in imports.items()
               if not {canonicalize_name(d) for d in distributions.get(module, [])} & runtime}
    assert missing == {}, f"imported by cell/ but not in [project].dependencies: {missing}"


def test_each_dependency_is_listed_once_with_a_floor():
    everything = RUNTIME + [r for reqs in EXTRAS.values() for r in reqs]
    names = [canonicalize_name(r.name) for r in everything]
    assert sorted(n for n in set(names) if names.count(n) > 1) == []
    assert [str(r) for r in everything if not any(s.operator == ">=" for s in r.specifier)] == []


def test_the_installed_versions_are_at_or_above_the_floors():
    below = [f"{r.name} {metadata.version(r.name)} < {floor(r)}" for r in RUNTIME + EXTRAS["test"]
             if metadata.version(r.name) not in r.specifier]
    assert below == []


def floor_tests_for(distribution: str) -> list[str]:
    """The curated floor tests, else the test files that import a cell module importing `distribution`."""
    name = canonicalize_name(distribution)
    curated = {canonicalize_name(k): v for k, v in FLOOR_TESTS.items()}
    if name in curated:
        return curated[name]
    modules = {m for m, dists in metadata.packages_distributions().items()
               if name in {canonicalize_name(d) for d in dists}}
    users = {f.removesuffix(".py").replace("/", ".") for m in modules for f in third_party_imports().get(m, [])}
    users |= {u.removesuffix(".__init__") for u in users}
    pattern = re.compile(r"^\s*(?:from|import)\s+(" + "|".join(map(re.escape, sorted(users | modules))) + r")\b", re.M)
    return sorted(str(p.relative_to(ROOT)) for p in (ROOT / "tests").rglob("test_*.py")
                  if users and pattern.search(p.read_text()))


def test_every_dependency_has_tests_for_its_floor():
    assert {r.name: floor_tests_for(r.name) for r in RUNTIME if not floor_tests_for(r.name)} == {}
    assert all((ROOT / t.split("::")[0]).is_file() for r in RUNTIME for t in floor_tests_for(r.name))
    files = {t.split("::")[0] for r in RUNTIME for t in floor_tests_for(r.name)}
    assert [t for t in FLOOR_DESELECTED if t.split("::")[0] not in files] == []


@pytest.mark.slow
def test_a_fresh_environment_of_the_declared_floors_passes_the_tests_of_each_floor(tmp_path):
    """About a minute to install (the registry, or pip's cache), half a minute of tests."""
    venv = tmp_path / "floors"
    # without pip of its own: this environment's pip installs into it (--python), saving ensurepip's install
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = str(venv / "bin" / "python")
    tools = [r for r in EXTRAS["test"] if canonicalize_name(r.name) in FLOOR_TEST_TOOLS]
    pins = [f"{r.name}=={floor(r)}" for r in RUNTIME + tools]
    # --no-compile: byte-compiling every installed module is half the install's CPU; the tests
    # compile what they import, as any fresh environment does
    installed = subprocess.run([sys.executable, "-m", "pip", "--python", python, "install", "-q",
                                "--disable-pip-version-check", "--no-compile", *pins],
                               capture_output=True, text=True, timeout=1200)
    assert installed.returncode == 0, installed.stderr[-4000:]
    versions = subprocess.run([python, "-c", "import sys\nfrom importlib import metadata\n"
                               "for n in sys.argv[1:]: print(metadata.version(n))", *[r.name for r in RUNTIME]],
                              capture_output=True, text=True, check=True).stdout.split()
    assert [Version(v) for v in versions] == [Version(floor(r)) for r in RUNTIME]
    selected = sorted({t for r in RUNTIME for t in floor_tests_for(r.name)})
    # the checkout's code, not an installed copy; Numba's machine code in a cache of its own (the floor's
    # Numba would take the suite's cache next to the code for a stale one, and the suite its)
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    deselected = [arg for t in FLOOR_DESELECTED for arg in ("--deselect", t)]
    ran = subprocess.run([python, "-m", "pytest", "-p", "no:cacheprovider", "-W", "ignore::DeprecationWarning",
                          *deselected, *selected], cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200)
    assert ran.returncode == 0, ran.stdout[-6000:] + _where_it_died(ran.stderr)
    assert " passed" in ran.stdout and " skipped" not in ran.stdout, ran.stdout[-2000:]
    assert f"{len(FLOOR_DESELECTED)} deselected" in ran.stdout, ran.stdout[-2000:]  # each named test exists


def _where_it_died(stderr: str) -> str:
    """The end of a failed run's stderr and, where the process died of a signal, the start of Python's
    fatal-error report (the signal and each thread's stack): its end is only the list of extension modules."""
    start = stderr.find("Fatal Python error")
    return (stderr[start:start + 4000] + "\n...\n" if start >= 0 else "") + stderr[-2000:]
