"""The versions of everything that shapes a job's numbers, for the log's /cell/versions record."""

from __future__ import annotations

import functools
import hashlib
import platform
import sys
from importlib import metadata
from pathlib import Path

import cell

#: Distribution names as pip knows them; the first one installed is reported.
_DISTRIBUTIONS = {
    "numpy": ("numpy",),
    "opencv": ("opencv-python-headless", "opencv-python", "opencv-contrib-python"),
    "open3d": ("open3d-cpu", "open3d"),
    "sklearn": ("scikit-learn",),
    "pyrealsense2": ("pyrealsense2",),
    # the tracker's compiled kernels (the curve model's EM steps): its code generator shapes their last bits
    "numba": ("numba",),
    "mcap": ("mcap",),
}
#: the key of the digest of cell's own Python sources: the package's version number names a release,
#: not the code between two releases, and a replay reproduces a shape only with the code that made it
SOURCE_KEY = "cell_source_sha256"


def collect_versions() -> dict[str, str]:
    """Read from package metadata, so nothing heavy (open3d, pyrealsense2) is imported."""
    versions = {"cell": cell.__version__, SOURCE_KEY: source_digest(), "python": sys.version.split()[0],
                "platform": platform.platform()}
    for name, distributions in _DISTRIBUTIONS.items():
        versions[name] = "not installed"
        for distribution in distributions:
            try:
                versions[name] = metadata.version(distribution)
                break
            except metadata.PackageNotFoundError:
                continue
    return versions


@functools.lru_cache(maxsize=None)
def source_digest(root: Path = Path(cell.__file__).parent) -> str:
    """SHA-256 over the package's .py files under `root`: each one's path relative to it and its bytes,
    in path order (read once per process: about a hundred small files)."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        relative = path.relative_to(root).as_posix().encode()
        content = path.read_bytes()
        digest.update(len(relative).to_bytes(4, "little") + relative + len(content).to_bytes(8, "little") + content)
    return digest.hexdigest()


def differing_versions(recorded: dict[str, str], here: dict[str, str]) -> list[str]:
    """'name: RECORDED recorded, HERE here' for each version the log records otherwise than `here`
    has it, 'name: not in the log, HERE here' for one it does not record (a log of an older writer)."""
    def shown(name: str, value: str) -> str:
        return value[:12] if name == SOURCE_KEY else value  # a digest's first twelve digits tell two apart

    lines = []
    for name, now in here.items():
        was = recorded.get(name)
        if was != now:
            then = "not in the log" if was is None else f"{shown(name, was)} recorded"
            lines.append(f"{name}: {then}, {shown(name, now)} here")
    return lines
