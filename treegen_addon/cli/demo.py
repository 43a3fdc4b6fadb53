"""``make demo``: grow a tree that shows what TreeGen makes (the oak preset, seed 1) and
write ``out/demo/``.

* ``tree.glb`` - the tree with its wind clip, as ``treegen generate`` writes it, checked
  with the Khronos glTF Validator when node and node_modules are there (``make demo``
  installs them);
* ``tree.blend`` - the scene: the tree in the manual's studio (grey world, sun, shadow
  catcher, framed camera, Cycles settings);
* ``preview.png`` - rendered headless with Cycles on the CPU as the manual's pictures are
  (blender/preview.py's studio; 480 x 640, 16 samples, denoised with OpenImageDenoise when
  Cycles has it).

Then it prints the preset and seed it grew, where the files are, the tree's counts, and how
to grow another preset or the chapter's own tree. Run with a Python that has bpy:
``python -m treegen_addon.cli.demo [--preset ID] [--seed N] [--out DIR]``
(``make demo DEMO_ARGS="--preset lab_tree"``).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import bpy

from ..blender import export, preview
from ..core.params import ParameterError
from ..formats import presets

ROOT = Path(__file__).resolve().parents[2]      # the checkout: treegen_addon/cli/demo.py
VALIDATOR = ROOT / "tools" / "validate_gltf.mjs"
DEMO_PRESET, DEMO_SEED = "oak", 1
CHAPTER_PRESET = "lab_tree"             # every parameter at the chapter's default
RESOLUTION = (480, 640)
SAMPLES = 16
AZIMUTH = -30.0                         # from the front left, as the manual's preset pictures


def studio(scene, image: Path) -> bool:
    """The manual's studio around the tree; returns whether the image is denoised."""
    preview.studio_scene(scene, SAMPLES)
    scene.render.image_settings.color_mode = 'RGB'
    scene.render.filepath = str(image)
    return scene.cycles.use_denoising


def render(scene, image: Path) -> None:
    """Render the still to a temporary name, then rename it into place."""
    tmp = image.with_name(f".{image.stem}.tmp{os.getpid()}{image.suffix}")
    scene.render.filepath = str(tmp)
    try:
        bpy.ops.render.render(write_still=True)
        os.replace(tmp, image)
    finally:
        scene.render.filepath = str(image)
        if tmp.exists():
            tmp.unlink()


# --- validator ----------------------------------------------------------------------------------

def run_validator(path: Path) -> dict | None:
    """The validator's report for ``path``, or None when node or node_modules is missing."""
    node = shutil.which("node")
    if node is None or not (ROOT / "node_modules" / "gltf-validator").is_dir():
        return None
    proc = subprocess.run([node, str(VALIDATOR), str(path)], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"validator failed: {proc.stderr.strip()}")
    return json.loads(proc.stdout)["files"][0]


# --- main ---------------------------------------------------------------------------------------

def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m treegen_addon.cli.demo",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default=DEMO_PRESET,
                        help=f"built-in preset id or preset file (default {DEMO_PRESET}; "
                             f"{CHAPTER_PRESET} is the chapter's own tree)")
    parser.add_argument("--seed", type=int, default=DEMO_SEED,
                        help=f"random seed, 1 or more (default {DEMO_SEED})")
    parser.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    parser.add_argument("--verbose", action="store_true", help="show Blender's messages")
    args = parser.parse_args(argv)
    try:
        if args.seed < 1:
            raise ParameterError(f"--seed: {args.seed} is not a seed (1 or more)")
        params = presets.load_preset(args.preset).replace(seed=args.seed)
    except ParameterError as err:        # a PresetError is one too
        parser.error(str(err))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    glb, blend, image = out / "tree.glb", out / "tree.blend", out / "preview.png"

    started = time.perf_counter()
    with export.captured_output(not args.verbose) as log:
        try:
            arm_ob, model = export.build(params)
            counts = export.tree_counts(arm_ob, model)
            # The glTF first: it holds only the tree (camera, light and ground come after).
            export.write_output("glb", glb, arm_ob, force=True)
            scene = bpy.context.scene
            meshes = [ob for ob in scene.objects if ob.type == 'MESH']
            denoised = studio(scene, image)
            preview.frame_tree(scene, preview.evaluated_points(meshes), RESOLUTION,
                               azimuth_deg=AZIMUTH)
            export.write_output("blend", blend, arm_ob, force=True)
            render_started = time.perf_counter()
            render(scene, image)
            render_seconds = time.perf_counter() - render_started
        except Exception:
            text = log()
            raise RuntimeError("demo failed; Blender said:\n" + text[-4000:]) from None

    report = run_validator(glb)
    print(f"TreeGen demo ({bpy.app.version_string}), {time.perf_counter() - started:.1f} s: "
          f"preset {args.preset}, seed {args.seed}")
    for path in (glb, blend, image):
        print(f"  {path}  ({path.stat().st_size / 1024:.0f} KiB)")
    print(f"  preview: Cycles CPU {RESOLUTION[0]}x{RESOLUTION[1]}, {SAMPLES} samples, "
          f"{'denoised (OpenImageDenoise)' if denoised else 'not denoised (no OIDN)'}, "
          f"{render_seconds:.1f} s")
    print("  tree: " + ", ".join(f"{counts[k]} {k}" for k in
                                 ("nodes", "branches", "bones", "fronds", "vertices",
                                  "triangles")))
    if model.wind is not None:
        print(f"  wind: clip 'Wind', {model.params.wind_period:g} s loop, "
              f"{len(model.wind.times)} keys per bone")
    if report is None:
        print("  glTF validator: not run (needs node and node_modules: `make demo` installs "
              "them)")
    else:
        codes = sorted({m["code"] for m in report["messages"] if m["severity"] <= 1})
        print(f"  glTF validator: {report['errors']} errors, {report['warnings']} warnings"
              + (f" ({', '.join(codes)})" if codes else ""))
    print("  another tree: make demo DEMO_ARGS=\"--preset maple --seed 3\" (treegen presets "
          f"lists them); the chapter's own tree: make demo DEMO_ARGS=\"--preset "
          f"{CHAPTER_PRESET}\"")
    return 1 if report is not None and report["errors"] else 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    export.exit_now(code)  # the bpy module can crash while exiting (see export.exit_now)
