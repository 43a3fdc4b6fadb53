"""The Blender lines of the test matrix, for the tests that run the same script under every
line's Python and compare what each prints (determinism across Blender versions).

`make test` creates every line's venv before running the suite and names them in
TREEGEN_LINE_VENVS (the Makefile's LINE_VENVS); run by hand, the venvs are the Makefile's
defaults in the checkout.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_VENVS = ".venv42 .venv45 .venv .venv53"      # the Makefile's LINE_VENVS, oldest first
DIGEST_MARK = "TREEGEN_DIGEST "
TIMEOUT = 300
# What a child keeps of this process's environment: enough to run a program, nothing that
# steers Blender, Python or the libraries bpy loads. A bpy parent sets variables for its own
# wheel that another line's Blender reads as its own: bpy 4.5 and later set
# MATERIALX_SEARCH_PATH and PXR_MTLX_STDLIB_SEARCH_PATHS on import, and an OCIO naming 5.3's
# colour config makes a 4.2 child print an OpenColorIO error on stdout (its OpenColorIO
# 2.3 cannot read a 2.5 config). A child sees only what a user's shell would give it.
KEPT = ("PATH", "HOME", "USER", "LANG", "LC_ALL", "TMPDIR")


def line_pythons() -> list[Path]:
    """Every line's interpreter, oldest line first."""
    venvs = os.environ.get("TREEGEN_LINE_VENVS", DEFAULT_VENVS).split()
    return [(ROOT / v if not Path(v).is_absolute() else Path(v)) / "bin" / "python"
            for v in venvs]


def clean_env() -> dict:
    """The environment a child of another line gets (see KEPT)."""
    return {k: os.environ[k] for k in KEPT if k in os.environ}


def print_digest(h) -> None:
    """In a child: print the mark, this Blender's version and ``h``'s hex digest (h: a
    hashlib object), the line digest_under reads."""
    import bpy
    print(DIGEST_MARK + ".".join(map(str, bpy.app.version)), h.hexdigest(), flush=True)


def digest_under(python: Path, script: str) -> tuple[str, str]:
    """(Blender version, digest) that ``script`` printed with print_digest, run by ``python``
    from the checkout in a clean environment. The child's other output (Blender's warnings,
    say) is ignored; no mark, or more than one, is a failure."""
    proc = subprocess.run([str(python), "-c", script], cwd=ROOT, env=clean_env(),
                          capture_output=True, text=True, timeout=TIMEOUT)
    marked = [ln[len(DIGEST_MARK):].split() for ln in proc.stdout.splitlines()
              if ln.startswith(DIGEST_MARK)]
    assert proc.returncode == 0 and len(marked) == 1 and len(marked[0]) == 2, (
        f"{python} exited {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    version, digest = marked[0]
    return version, digest


def digests_under_every_line(script: str) -> dict[str, str]:
    """Blender version -> the digest ``script`` printed under that line (see digest_under),
    one entry per line; a missing venv, or two venvs of the same Blender version, fail."""
    pythons = line_pythons()
    missing = [str(p) for p in pythons if not p.exists()]
    assert not missing, f"make test creates every line's venv first; missing: {missing}"
    out = dict(digest_under(p, script) for p in pythons)
    assert len(out) == len(pythons), f"expected a different Blender version per venv: {out}"
    return out
