"""`make demo`: it finds the checkout's tools and node packages (the glTF validator it runs
on the demo tree: a module moved one folder down once pointed inside the package and
silently skipped the validation), grows the tree it says it grew, and refuses bad input."""

import struct
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import cli
from treegen_addon.cli import demo
from treegen_addon.core import TreeGrowthProperties
from treegen_addon.formats import presets

ROOT = Path(__file__).resolve().parents[2]


def test_the_demo_validates_with_the_checkouts_validator():
    assert demo.ROOT == ROOT
    assert demo.VALIDATOR.is_file()
    assert (demo.ROOT / "node_modules" / "gltf-validator").is_dir(), "run `npm ci`"


def _demo(*args, out):
    return subprocess.run([sys.executable, "-m", "treegen_addon.cli.demo", *args,
                           "--out", str(out)], cwd=ROOT, env=cli.env(), capture_output=True,
                          text=True, timeout=cli.TIMEOUT)


def test_the_chapters_tree_the_demo_points_to_is_the_chapters_defaults():
    assert presets.load_preset(demo.CHAPTER_PRESET) == TreeGrowthProperties()


def test_the_demo_writes_the_tree_its_picture_and_names_what_it_grew(tmp_path):
    """Without options the demo grows a tree that shows the product (the oak, seed 1), not
    the chapter's sapling, and says how to grow that one."""
    proc = _demo(out=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "preset oak, seed 1" in proc.stdout
    assert '--preset lab_tree' in proc.stdout               # how to grow the chapter's tree
    assert "glTF validator: 0 errors" in proc.stdout
    for name in ("tree.glb", "tree.blend", "preview.png"):
        assert (tmp_path / name).stat().st_size > 1000, name
    png = (tmp_path / "preview.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", png[16:24]) == demo.RESOLUTION


@pytest.mark.parametrize("args, field", [(["--preset", "no_such_tree"], "no_such_tree"),
                                         (["--seed", "0"], "--seed")])
def test_the_demo_refuses_bad_input_and_writes_nothing(tmp_path, args, field):
    out = tmp_path / "demo"
    proc = _demo(*args, out=out)
    assert proc.returncode == 2
    assert field in proc.stderr
    assert not out.exists()
