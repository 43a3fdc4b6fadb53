"""The animation clips a tree can carry, and the ``animation_clips`` text that names them.

One declaration for the list: the parameter's check (``param_values``), the builder
(``core/motion/clips.py``), the Blender writer and the exporters read the names from here. The
text is comma-separated, in the order the clips are made; the first is the armature's
active action in Blender."""

from __future__ import annotations

# Wind clips sway the bones (rotation); Grow scales them (core/motion/grow_clip.py).
WIND_CLIPS = ("calm", "breeze", "storm")
CLIPS = WIND_CLIPS + ("grow",)
DEFAULT_CLIPS = "breeze"


def parse_clip_list(text) -> tuple:
    """``"breeze, storm"`` -> ``("breeze", "storm")``. Raises ValueError naming the bad
    entry: an unknown name, a repeated one, or no clip at all."""
    if not isinstance(text, str):
        raise ValueError(f"expected comma-separated clip names, got {text!r}")
    names = tuple(part.strip().lower() for part in text.split(","))
    if names == ("",):
        raise ValueError(f"names no clip; choose from {', '.join(CLIPS)}")
    for name in names:
        if name not in CLIPS:
            raise ValueError(f"{name!r} is not a clip; choose from {', '.join(CLIPS)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{', '.join(repeated)} named more than once")
    return names


def clip_title(name: str) -> str:
    """The name a clip goes by in Blender and in exported files: ``storm`` -> ``Storm``."""
    return name.capitalize()


def export_names(names) -> list:
    """The animation (glTF) and take (FBX) name of each clip: its title, except a tree
    whose one clip is Breeze, whose animation keeps the name it always had, ``Wind``."""
    names = list(names)
    if names == ["breeze"]:
        return ["Wind"]
    return [clip_title(n) for n in names]
