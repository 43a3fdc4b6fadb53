"""The supported Blender range is the tested one, named the same everywhere: the lines of
the Makefile's test matrix (one pinned requirements file each), the cross-line tests' list
of venvs, blender_manifest.toml's blender_version_min/max, pyproject.toml's bpy
requirement, and the manual."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from tests.helpers.lines import DEFAULT_VENVS

ROOT = Path(__file__).resolve().parents[2]


def _makefile_lines() -> list[tuple[str, str]]:
    """(venv, requirements file) of each line named in the Makefile's LINE_VENVS, in order."""
    text = (ROOT / "Makefile").read_text()
    default = dict(re.findall(r"^(\w+) \?= (\S+)$", text, re.M))
    (names,) = re.findall(r"^LINE_VENVS = (.+)$", text, re.M)
    keys = re.findall(r"\$\(VENV(\d+)\)", names)
    assert keys and " ".join(f"$(VENV{k})" for k in keys) == names.strip(), names
    return [(default[f"VENV{k}"], default[f"REQ{k}"]) for k in keys]


def _bpy_pin(requirements: str) -> tuple[int, ...]:
    (pin,) = re.findall(r"^bpy==(\S+)$", (ROOT / requirements).read_text(), re.M)
    return tuple(int(x) for x in pin.split("."))


def test_every_pinned_line_is_tested_and_compared():
    lines = _makefile_lines()
    assert sorted(r for _, r in lines) == sorted(
        str(p.relative_to(ROOT)) for p in (ROOT / "requirements").glob("bpy-*.txt"))
    assert DEFAULT_VENVS.split() == [v for v, _ in lines]
    pins = [_bpy_pin(r) for _, r in lines]
    assert pins == sorted(pins), f"LINE_VENVS runs oldest first: {pins}"
    for _, req in lines:                        # each file is named for its line
        major, minor = _bpy_pin(req)[:2]
        assert req == f"requirements/bpy-{major}.{minor}.txt"


def test_manifest_pyproject_and_manual_name_the_tested_range():
    pins = [_bpy_pin(r) for _, r in _makefile_lines()]
    (lo_major, lo_minor), (hi_major, hi_minor) = pins[0][:2], pins[-1][:2]
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    assert manifest["blender_version_min"] == f"{lo_major}.{lo_minor}.0"
    # exclusive: the first release after the newest tested line
    assert manifest["blender_version_max"] == f"{hi_major}.{hi_minor + 1}.0"
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert f"bpy>={lo_major}.{lo_minor},<{hi_major}.{hi_minor + 1}" in project["dependencies"]
    named = f"Blender {lo_major}.{lo_minor} LTS to {hi_major}.{hi_minor}"
    for page in ("README.md", "docs/install.md", "docs/index.md"):
        text = " ".join((ROOT / page).read_text().split())
        assert named in text, page
