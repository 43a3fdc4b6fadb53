"""TreeGrowthProperties: every growth parameter of the seed chapter, plus roots, fronds and wind.

This dataclass is the single source of truth for a parameter: its default, unit, range,
description, the seed's own name and the UI section it belongs to live in the field's
metadata. The Blender PropertyGroup, the operator's redo panel, presets, the CLI and
docs/parameters.md are all generated from it. The machinery that reads the metadata
(kinds, coercion, range and relation checks, the JSON round trip) is core/param_values.py;
its public names are importable from here as well.

Units: the seed works in arbitrary units with a demo tree of root radius 2; we use metres
with 1 seed unit = 0.1 m, and Blender's frame (Z up) where the seed is Y up.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

from . import param_values, textures
from .clip_list import CLIPS, DEFAULT_CLIPS
from .param_values import ParameterError, coerce, field_kind, range_text  # noqa: F401 (re-exported)

# UI sections, in drawing order (the redo panel and the N-panel draw one sub-panel each).
SECTIONS = ("Trunk", "Splitting", "Bending", "Shape", "Mesh & Bones", "Leaves", "Twigs", "Wind",
            "Materials", "Surroundings", "Limits")
OBSTACLE_RESPONSES = ("deflect", "stop")
WIND_MODELS = ("chapter", "layered")

# The Weber-Penn crown envelopes (Creating and Rendering Realistic Trees, 1995), plus "none"
# for the chapter's tree; core/growth/shape.py holds their formulas.
CROWN_SHAPES = ("none", "conical", "spherical", "hemispherical", "cylindrical",
                "tapered_cylindrical", "flame", "inverse_conical", "tend_flame")
BRANCH_PLACEMENTS = ("random", "spiral", "whorl")
LEAF_ORIENTATIONS = ("grown", "hanging", "upward", "along", "radial")
# The material kinds are declared once, by the texture generators' tables (core/textures):
# a kind is offered exactly when it renders.
LEAF_KINDS = tuple(textures.LEAF_KINDS)
LEAF_TINTS = textures.TINTS
BARK_KINDS = tuple(textures.BARK_KINDS)

UP = (0.0, 0.0, 1.0)


def _p(default, doc, *, section, unit="", lo=None, hi=None, seed_name=None, name=None,
       choices=None):
    """A dataclass field with the metadata every derived interface needs. ``choices`` (a
    tuple of lowercase ids, the default among them) makes a string field a choice."""
    meta = {
        "choices": tuple(choices) if choices else None,
        "doc": doc,
        "unit": unit,
        "min": lo,
        "max": hi,
        "seed_name": seed_name,
        "section": section,
        "label": name,
    }
    return field(default=default, metadata=meta)


@dataclass
class TreeGrowthProperties:
    # --- Trunk -------------------------------------------------------------------------
    max_iteration_count: int = _p(
        21, "Depth of the tree: a branch ends when its iteration reaches this count; the "
        "taper is chosen so that a branch would reach zero thickness here",
        section="Trunk", lo=1, hi=400, seed_name="Max_Iteration_Count")
    initial_branch_count: int = _p(
        1, "Number of trunks growing from the origin; with more than one, each trunk is "
        "deviated from the initial direction with the split cone",
        section="Trunk", lo=1, hi=64, seed_name="Initial_Branch_Count")
    root_dimensions: tuple = _p(
        (0.2, 0.2, 0.26), "Trunk base: X and Y are the radii of the first ring's ellipse, Z the "
        "length of the first segment (seed demo: (2, 2, 2.6) units)",
        section="Trunk", unit="m", lo=0.0, hi=100.0, seed_name="vecDimensions (GenerateTree)")
    initial_direction: tuple = _p(
        (0.0, 0.0, 1.0), "Direction the trunk starts growing in (normalized)",
        section="Trunk", lo=-1e6, hi=1e6, seed_name="vecInitialDir (GenerateTree)")
    seed: int = _p(
        1, "Random seed; the same seed and parameters give the same tree. 0 picks a seed "
        "from the clock (the seed used is reported so the tree can be grown again)",
        section="Trunk", lo=0, hi=2**31 - 1, seed_name="BranchSeed (GenerateTree)")

    # --- Splitting ---------------------------------------------------------------------
    min_split_iteration: int = _p(
        2, "First iteration at which a node may spawn new branches",
        section="Splitting", lo=0, hi=400, seed_name="Min_Split_Iteration")
    max_split_iteration: int = _p(
        20, "Last iteration at which a node may spawn new branches",
        section="Splitting", lo=0, hi=400, seed_name="Max_Split_Iteration")
    min_split_size: float = _p(
        0.08, "A node spawns branches only if both its radii are at least this",
        section="Splitting", unit="m", lo=0.0, hi=100.0, seed_name="Min_Split_Size")
    max_split_size: float = _p(
        2.0, "A node spawns branches only if both its radii are at most this",
        section="Splitting", unit="m", lo=0.0, hi=100.0, seed_name="Max_Split_Size")
    two_split_chance: float = _p(
        15.0, "Chance that a node splits in two (one new branch beside the continuation)",
        section="Splitting", unit="%", lo=0.0, hi=100.0, seed_name="Two_Split_Chance")
    three_split_chance: float = _p(
        5.0, "Chance that a node splits in three; tested after the two-split chance and wins "
        "over it", section="Splitting", unit="%", lo=0.0, hi=100.0, seed_name="Three_Split_Chance")
    four_split_chance: float = _p(
        1.0, "Chance that a node splits in four; tested last and wins over the others",
        section="Splitting", unit="%", lo=0.0, hi=100.0, seed_name="Four_Split_Chance")
    split_end_chance: float = _p(
        5.0, "Chance that a splitting branch ends at the split, leaving only the new branches",
        section="Splitting", unit="%", lo=0.0, hi=100.0, seed_name="Split_End_Chance")
    split_deviation_min_cone: float = _p(
        10.0, "Smallest angle a new branch leans away from its parent",
        section="Splitting", unit="deg", lo=0.0, hi=180.0, seed_name="Split_Deviation_Min_Cone")
    split_deviation_max_cone: float = _p(
        70.0, "Largest angle a new branch leans away from its parent",
        section="Splitting", unit="deg", lo=0.0, hi=180.0, seed_name="Split_Deviation_Max_Cone")
    split_deviation_rotate: float = _p(
        360.0, "Range of the new branch's turn about the parent direction (centred on 0)",
        section="Splitting", unit="deg", lo=0.0, hi=360.0, seed_name="Split_Deviation_Rotate")

    # --- Bending -----------------------------------------------------------------------
    segment_deviation_chance: float = _p(
        60.0, "Chance that a segment bends away from the one before it",
        section="Bending", unit="%", lo=0.0, hi=100.0, seed_name="Segment_Deviation_Chance")
    segment_deviation_min_cone: float = _p(
        0.0, "Smallest bend of a segment", section="Bending", unit="deg", lo=0.0, hi=180.0,
        seed_name="Segment_Deviation_Min_Cone")
    segment_deviation_max_cone: float = _p(
        30.0, "Largest bend of a segment", section="Bending", unit="deg", lo=0.0, hi=180.0,
        seed_name="Segment_Deviation_Max_Cone")
    segment_deviation_rotate: float = _p(
        10.0, "Range of a bent segment's turn about the previous direction (centred on 0)",
        section="Bending", unit="deg", lo=0.0, hi=360.0, seed_name="Segment_Deviation_Rotate")
    segdev_parent_weight: float = _p(
        0.0, "How strongly a bent segment is pulled back toward the previous direction",
        section="Bending", lo=0.0, hi=100.0, seed_name="SegDev_Parent_Weight")
    segdev_growth_dir_weight: float = _p(
        0.4, "How strongly a bent segment is pulled toward the growth direction",
        section="Bending", lo=0.0, hi=100.0, seed_name="SegDev_GrowthDir_Weight")
    growth_dir: tuple = _p(
        (0.0, 0.0, 1.0), "Direction bent segments are pulled toward (normalized before use; a "
        "weight of 0 switches it off)", section="Bending", lo=-1e6, hi=1e6, seed_name="Growth_Dir")
    length_falloff_scale: float = _p(
        0.1, "Segment length shrinks this many times slower than branch thickness",
        section="Bending", lo=0.0, hi=1.0, seed_name="Length_Falloff_Scale")

    # --- Shape (beyond the chapter; every default keeps the chapter's tree) -------------
    gravity: float = _p(
        0.0, "Branches bend toward the ground by this angle per metre of growth (negative: "
        "toward the sky), scaled by how thin the wood is (1 - radius / trunk radius); the "
        "trunk is exempt. A bend stops at straight down (or up)",
        section="Shape", unit="deg/m", lo=-90.0, hi=90.0)
    length_ratio_1: float = _p(
        1.0, "Length budget of a branch growing from the trunk: this fraction of the trunk's "
        "remaining iterations, the branch tapering to its tip within it (1: the chapter, "
        "growing until its radius runs out)", section="Shape", lo=0.01, hi=1.0)
    length_ratio_2: float = _p(
        1.0, "Length budget of a second-order branch: this fraction of its parent's "
        "remaining iterations", section="Shape", lo=0.01, hi=1.0)
    length_ratio_3: float = _p(
        1.0, "Length budget of a branch of order 3 or more: this fraction of its parent's "
        "remaining iterations", section="Shape", lo=0.01, hi=1.0)
    split_chance_by_order: float = _p(
        1.0, "The split chances are multiplied by this once per branch order (1: the chapter, "
        "every order alike); lower values keep side branches simpler than the trunk",
        section="Shape", lo=0.0, hi=1.0)
    branch_radius_scale: float = _p(
        1.0, "New branches start this fraction as thick as the chapter makes them (four "
        "taper steps under their parent); thin side branches for conifers and palms",
        section="Shape", lo=0.05, hi=1.0)
    crown_shape: str = _p(
        "none", "Crown envelope: the length budget of a branch from the trunk is scaled by "
        "this function of its start height (Weber-Penn shapes; none: the chapter)",
        section="Shape", choices=CROWN_SHAPES)
    branch_placement: str = _p(
        "random", "Where new branches turn around their parent: random (the chapter), a "
        "spiral at divergence_angle, or whorls evenly spaced around the parent; in spiral "
        "and whorl, split_deviation_rotate is a random jitter about that turn",
        section="Shape", choices=BRANCH_PLACEMENTS)
    divergence_angle: float = _p(
        137.5, "Turn between one new branch and the next along a parent (spiral), or between "
        "one whorl and the next (whorl); 137.5 is the golden angle", section="Shape",
        unit="deg", lo=0.0, hi=360.0)
    whorl_branches: int = _p(
        0, "New branches per split of the trunk in whorl placement (0: as the split chances "
        "say; branches of branches always follow the split chances)",
        section="Shape", lo=0, hi=12)
    base_flare: float = _p(
        0.0, "Trunk swelling at the ground: the radius grows by this fraction at the foot, "
        "fading out over the first metre of the trunk", section="Shape", lo=0.0, hi=5.0)
    dominant_trunk: bool = _p(
        False, "The trunk's continuation never bends at random and never ends at a split, so "
        "it stays straight and leads the tree to its top", section="Shape")
    trunk_fork_iteration: int = _p(
        0, "At this iteration the trunk ends in a fork of trunk_fork_branches limbs: a short "
        "trunk vanishing into scaffold limbs, no leader (an oak, a cherry, a willow); 0: the "
        "chapter, the trunk splits and ends only by chance", section="Shape", lo=0, hi=400)
    trunk_fork_branches: int = _p(
        3, "Limbs the trunk forks into at trunk_fork_iteration", section="Shape", lo=2, hi=8)
    trunk_fork_angle: float = _p(
        35.0, "How far the limbs of a trunk fork lean away from the trunk (the split cone "
        "still turns every other new branch)", section="Shape", unit="deg", lo=0.0, hi=90.0)

    # --- Mesh & Bones ------------------------------------------------------------------
    branch_resolution: int = _p(
        8, "Vertices per ring as the seed counts them (first and last share the seam), so a "
        "ring has this minus one sides", section="Mesh & Bones", lo=4, hi=64,
        seed_name="Branch_Resolution")
    bone_resolution: int = _p(
        3, "A bone every this many segments along a branch (plus one at each branch start)",
        section="Mesh & Bones", lo=1, hi=400, seed_name="Bone_Resolution")
    texture_scale_u: float = _p(
        1.0, "Times the bark texture wraps around a branch", section="Mesh & Bones", lo=0.0,
        hi=1000.0, seed_name="Texture_Scale_U")
    texture_scale_v: float = _p(
        1.0, "Times the bark texture repeats from the root to the deepest iteration",
        section="Mesh & Bones", lo=0.0, hi=1000.0, seed_name="Texture_Scale_V")
    one_object_per_branch: bool = _p(
        False, "Build one mesh object per branch (the seed's layout) instead of one mesh",
        section="Mesh & Bones", seed_name=None)

    max_bones: int = _p(
        0, "Bone budget for games: when the tree would have more bones, the skeleton is "
        "thinned (thin branches first) until it has exactly this many; 0 = no limit",
        section="Mesh & Bones", lo=0, hi=1_000_000, seed_name=None)
    lod: int = _p(
        0, "Extra levels of detail built from the same tree and armature (Tree_LOD0, "
        "Tree_LOD1, ...), each about half the triangles of the one before",
        section="Mesh & Bones", lo=0, hi=6, seed_name=None)
    # Engine data (beyond the chapter): per-vertex data for game engines; the tree's
    # geometry, bones and wind stay as they are.
    shader_wind: bool = _p(
        False, "Write shader-wind vertex data for engines that sway foliage in the vertex "
        "shader, as three UV maps after the bark's (no colour attribute, which viewers "
        "would tint with): WindUV (main bend, movement), WindUV2 (edge flutter, branch "
        "phase), WindUV3 (branch bend, ambient occlusion); see docs/export.md",
        section="Mesh & Bones")
    smooth_joints: float = _p(
        0.0, "Blend length at each joint, as a fraction of the shorter bone: vertices that "
        "near a joint are weighted between the two bones, so a swaying branch bends instead "
        "of hinging (0: rigid, each vertex on one bone, as the chapter)",
        section="Mesh & Bones", lo=0.0, hi=0.5)
    impostor: bool = _p(
        False, "Add an impostor as the last level of detail: crossed cards showing the tree "
        "rendered from impostor_views directions into one atlas (Tree_LOD<n>, on the root "
        "bone, alpha-clipped material Impostor); rendering takes a few seconds",
        section="Mesh & Bones")
    impostor_views: int = _p(
        4, "Directions the impostor is rendered from, spread over half a turn; one card "
        "(two triangles) each", section="Mesh & Bones", lo=2, hi=16)
    impostor_resolution: int = _p(
        256, "Side of each view's square in the impostor atlas", section="Mesh & Bones",
        unit="px", lo=32, hi=2048)
    # Collision (beyond the chapter): capsules for game physics; the tree stays as it is.
    collision: bool = _p(
        False, "Add collision capsules along the bone chains of the trunk and the limbs "
        "thicker than collision_radius (collection Tree_Collision, each parented to its "
        "bone; FBX UCP_ meshes, glTF OMI_physics_shape); see docs/export.md",
        section="Mesh & Bones")
    collision_radius: float = _p(
        0.05, "Thinnest branch radius that gets a collision capsule", section="Mesh & Bones",
        unit="m", lo=0.001, hi=100.0)
    collision_max: int = _p(
        8, "Most collision capsules per tree: the thickest are kept, the trunk's base first",
        section="Mesh & Bones", lo=1, hi=64)

    # --- Leaves ------------------------------------------------------------------------
    include_fronds: bool = _p(
        True, "Grow leaf fronds (crossed two-sided quads)", section="Leaves",
        seed_name="Include_Fronds")
    min_frond_create_iteration: int = _p(
        6, "First iteration at which fronds grow", section="Leaves", lo=0, hi=400,
        seed_name="Min_Frond_Create_Iteration")
    frond_create_chance: float = _p(
        25.0, "Chance of a frond at a node (a branch end always gets one)", section="Leaves",
        unit="%", lo=0.0, hi=100.0, seed_name="Frond_Create_Chance")
    frond_tip_iterations: int = _p(
        0, "Fronds only on the last this many iterations of each branch (a branch end still "
        "always gets one): needles on the last years of each shoot, a bare inner crown, as "
        "a pine's. 0: on every node from min_frond_create_iteration on (the chapter)",
        section="Leaves", lo=0, hi=400)
    end_frond_at_tip: bool = _p(
        False, "The frond a branch end always gets sits at the tip itself instead of one "
        "segment back (the chapter), so no branch ends in bare wood", section="Leaves")
    frond_min_size: tuple = _p(
        (0.75, 0.75, 1.125), "Frond size on the thinnest branches: X, Y half widths of the two "
        "crossed quads, Z their height", section="Leaves", unit="m", lo=0.0, hi=100.0,
        seed_name="Frond_Min_Size")
    frond_max_size: tuple = _p(
        (1.05, 1.05, 1.575), "Frond size at trunk thickness (interpolated by the node's radii "
        "relative to the root's)", section="Leaves", unit="m", lo=0.0, hi=100.0,
        seed_name="Frond_Max_Size")
    leaf_scale: float = _p(
        1.0, "Scales every frond's size", section="Leaves", lo=0.01, hi=10.0)
    leaf_cards: int = _p(
        1, "Leaf cards per frond: the first as grown, the others turned evenly around it "
        "and fanned out by leaf_fan", section="Leaves", lo=1, hi=8)
    leaf_fan: float = _p(
        35.0, "How far the extra leaf cards of a frond tilt away from the first (radial "
        "fronds: how far every card droops below level)",
        section="Leaves", unit="deg", lo=0.0, hi=90.0)
    leaf_orientation: str = _p(
        "grown", "Which way a frond points: as grown (the chapter), hanging toward the "
        "ground, upward (its cards lying flat, facing the sky), along its twig, or radial "
        "(its cards spread evenly all round, leaf_fan below level, as a palm's crown)",
        section="Leaves", choices=LEAF_ORIENTATIONS)
    leaf_card_cutout: bool = _p(
        False, "Cut each leaf card's quad to a convex polygon of at most 8 corners around the "
        "opaque pixels of its generated leaf texture, as game foliage cards are cut: less "
        "transparent area to draw and for Cycles' rays to pass, for a few more vertices; "
        "the UVs stay exact. A leaf_image keeps the whole quad",
        section="Leaves")

    # --- Twigs (core/geometry/twigs.py) ---------------------------------------------------------
    twig_leaves: int = _p(
        0, "Small leaf cards along each twig. 0: no twigs, each frond card is the chapter's "
        "big cluster card. Above 0, each card of a frond becomes a thin twig as long as the "
        "card was tall, carrying this many cards of twig_leaf_size (no bones of its own: it "
        "moves with its branch)", section="Twigs", lo=0, hi=64)
    twig_leaf_size: float = _p(
        0.3, "Height (and width) of each leaf card on a twig (scaled by leaf_scale and by "
        "0.8-1.2 per twig)", section="Twigs", unit="m", lo=0.005, hi=10.0)
    twig_leaf_angle: float = _p(
        50.0, "How far the leaf cards lean away from their twig (the last, at the tip, "
        "points on along it)", section="Twigs", unit="deg", lo=0.0, hi=90.0)
    twig_leaf_start: float = _p(
        0.25, "Where along a twig its leaves begin: 0 at its base, 1 all at the tip (a tuft)",
        section="Twigs", lo=0.0, hi=1.0)
    twig_radius: float = _p(
        0.006, "Radius of a twig at its base (at most its branch's), tapering to a point",
        section="Twigs", unit="m", lo=0.0, hi=1.0)
    twig_droop: float = _p(
        0.1, "How far a twig's tip sags below its straight line, as a share of its length "
        "(negative: it curls up); past 1 the twig arches over and hangs",
        section="Twigs", lo=-2.0, hi=2.0)

    # --- Wind --------------------------------------------------------------------------
    wind_enabled: bool = _p(
        True, "Bake a looping wind sway as an action on the armature", section="Wind",
        seed_name="GenerateAnimation")
    wind_direction: tuple = _p(
        (0.0, 1.0, 0.0), "Direction the wind blows toward (must not be vertical; the seed demo's "
        "(0, 0, 1) in our frame)", section="Wind", lo=-1e6, hi=1e6, seed_name="vecWindDir")
    wind_strength: float = _p(
        30.0, "Sway angle at the deepest iteration", section="Wind", unit="deg", lo=0.0,
        hi=180.0, seed_name="fWindStrength")
    wind_period: float = _p(
        10.0, "Length of one sway loop (the seed: 600 ticks at 60 ticks/s)", section="Wind",
        unit="s", lo=0.01, hi=3600.0, seed_name="600 ticks / 60 ticks per second")
    wind_keys: int = _p(
        20, "Rotation keys per bone over one loop (first and last are equal)", section="Wind",
        lo=3, hi=1000, seed_name="20 keys (BuildNodeAnimation)")
    # Animation clips (issue 22): named wind clips and a Grow clip beside today's loop,
    # which is Breeze (wind_strength, wind_period). core/motion/clips.py builds them.
    animation_clips: str = _p(
        DEFAULT_CLIPS, "Animation clips the tree gets, comma-separated, from "
        + ", ".join(CLIPS) + ": each its own action (the first active, the others on muted "
        "NLA tracks) and its own glTF animation and FBX take. Breeze is the wind above; "
        "wind clips need wind_enabled", section="Wind")
    wind_gustiness: float = _p(
        0.0, "Breeze's gusts: 0 sways evenly; above 0 one loop holds three sways whose "
        "strength surges and settles by this much", section="Wind", lo=0.0, hi=1.0)
    calm_strength: float = _p(
        8.0, "Calm clip: sway angle at the deepest iteration", section="Wind", unit="deg",
        lo=0.0, hi=180.0)
    calm_period: float = _p(
        14.0, "Calm clip: length of one sway", section="Wind", unit="s", lo=0.01, hi=3600.0)
    calm_gustiness: float = _p(
        0.0, "Calm clip: gusts (see wind_gustiness)", section="Wind", lo=0.0, hi=1.0)
    storm_strength: float = _p(
        55.0, "Storm clip: sway angle at the deepest iteration at a gust's peak",
        section="Wind", unit="deg", lo=0.0, hi=180.0)
    storm_period: float = _p(
        4.0, "Storm clip: length of one sway (the loop holds three when gusty)",
        section="Wind", unit="s", lo=0.01, hi=3600.0)
    storm_gustiness: float = _p(
        0.6, "Storm clip: how far the sway's strength falls between gusts (0: even)",
        section="Wind", lo=0.0, hi=1.0)
    # The layered wind (issue 31, core/motion/layered_wind.py); "chapter" keeps the seed's
    # sway, and with it every parameter below is unused.
    wind_model: str = _p(
        "chapter", "How the wind clips move: chapter (the seed's sway, one period for the "
        "whole tree, delayed and scaled by depth) or layered (a lean into the wind that grows "
        "with wind speed, broadband sway in layers - trunk, branches at frequencies that fall "
        "with the length they carry, twigs - and gusts that travel downwind across a grove; "
        "each clip loops over its period, see docs/wind.md)", section="Wind",
        choices=WIND_MODELS)
    wind_speed: float = _p(
        5.0, "Layered wind: Breeze's wind speed (the lean grows as speed^wind_drag_exponent, "
        "the sway as speed; gusts travel at it)", section="Wind", unit="m/s", lo=0.1,
        hi=60.0)
    calm_speed: float = _p(
        2.0, "Layered wind: Calm's wind speed", section="Wind", unit="m/s", lo=0.1, hi=60.0)
    storm_speed: float = _p(
        14.0, "Layered wind: Storm's wind speed", section="Wind", unit="m/s", lo=0.1, hi=60.0)
    wind_lean: float = _p(
        6.0, "Layered wind: the mean downwind lean of the trunk's top at 10 m/s (a branch "
        "leans 0.6 of it against its base); the sway's size follows it", section="Wind",
        unit="deg", lo=0.0, hi=60.0)
    wind_drag_exponent: float = _p(
        1.3, "Layered wind: the lean grows as wind speed to this power (plants: 1 to 1.5, as "
        "leaves and branches streamline; a rigid body: 2)", section="Wind", lo=0.5, hi=2.0)
    wind_gusts: int = _p(
        2, "Layered wind: gusts a loop (each rises fast and falls slowly; a clip's gustiness "
        "sets how far its lean and sway surge)", section="Wind", lo=1, hi=32)
    wind_cross: float = _p(
        0.5, "Layered wind: the cross-wind sway's RMS over the along-wind sway's (trees trace "
        "ellipses, not lines: every other bone of a branch turns across the wind, on a sway of "
        "its own; 0: along the wind only)", section="Wind", lo=0.0, hi=1.0)
    grow_duration: float = _p(
        8.0, "Grow clip: seconds from a seedling at the root to the full tree",
        section="Wind", unit="s", lo=0.1, hi=3600.0)
    grow_keys: int = _p(
        25, "Grow clip: scale keys per bone (the last is the rest pose)", section="Wind",
        lo=2, hi=1000)

    # --- Materials ---------------------------------------------------------------------
    bark_kind: str = _p(
        "furrowed", "Generated bark: furrowed (brown, deep cracks), birch (white with dark "
        "lenticels and bands), smooth (grey, beech) or plated (reddish pine plates); "
        "scots (grey-brown plates low on the tree, flaking orange above: the image runs "
        "once up the tree at texture_scale_v 1), douglas (corky red-brown, deep furrows) or "
        "fir (smooth grey with resin blisters)",
        section="Materials", choices=BARK_KINDS)
    leaf_kind: str = _p(
        "broad", "Generated leaf cards: broad leaves, small oval leaves (birch, aspen), "
        "needle sprays (spruce, fir), brushes of long pine needles, long straps (willow), "
        "a palm frond or blossom; the conifers' own needles: tufts (long needles in "
        "tufts at the shoot ends), spruce (short stiff needles all round each shoot), "
        "douglas (longer soft needles all round), fir (two flat ranks)",
        section="Materials", choices=LEAF_KINDS)
    leaf_tint: str = _p(
        "none", "Leaf colour: the kind's own, spring, summer or autumn colours, or "
        "leaf_color (custom)", section="Materials", choices=LEAF_TINTS)
    leaf_color: tuple = _p(
        textures.DEFAULT_LEAF_COLOR, "Leaf colour (sRGB) when leaf_tint is custom",
        section="Materials", lo=0.0, hi=1.0)
    bark_image: str = _p(
        "", "Image file for the bark (empty: a generated bark texture)", section="Materials",
        seed_name="SetBranchMaterial")
    leaf_image: str = _p(
        "", "RGBA image file for the leaves (empty: a generated leaf cluster)",
        section="Materials", seed_name="SetFrondMaterial")

    # --- Surroundings (beyond the chapter: core/growth/surroundings.py, core/growth/light.py) ------------
    light: bool = _p(
        False, "Grow in light and shade: the tree's (and its neighbours') nodes shade a voxel "
        "grid (Palubicki et al. 2009), shaded nodes stop, shaded branches are shed, growth "
        "bends toward the light", section="Surroundings")
    light_cell_size: float = _p(
        0.5, "Edge of a shade grid cell (coarsened when the grid would exceed its bound of "
        "4 million cells)", section="Surroundings", unit="m", lo=0.01, hi=10.0)
    light_shadow_depth: int = _p(
        8, "Cells below a node its shadow pyramid reaches (q_max)", section="Surroundings",
        lo=0, hi=32)
    light_shadow_strength: float = _p(
        0.01, "Shadow a node that hides a whole cell face adds to its own cell (a; a node "
        "hiding less adds that share); full light is 1",
        section="Surroundings", lo=0.0, hi=10.0)
    light_shadow_falloff: float = _p(
        1.4, "Each cell deeper the shadow is this many times weaker (b)",
        section="Surroundings", lo=1.0, hi=10.0)
    light_stop_exposure: float = _p(
        0.2, "A node with less light than this (0-1) stops growing", section="Surroundings",
        lo=0.0, hi=1.0)
    light_shed_exposure: float = _p(
        0.3, "A branch whose nodes get less light than this on average is shed",
        section="Surroundings", lo=0.0, hi=1.0)
    light_phototropism: float = _p(
        0.6, "Pull of each node toward the least shaded cell it perceives (xi)",
        section="Surroundings", lo=0.0, hi=10.0)
    light_perception_angle: float = _p(
        90.0, "Width of the cone in which a node looks for light", section="Surroundings",
        unit="deg", lo=1.0, hi=360.0)
    light_perception_distance: float = _p(
        1.0, "How far a node looks for light", section="Surroundings", unit="m", lo=0.0,
        hi=50.0)
    light_sky_direction: tuple = _p(
        (0.0, 0.0, 1.0), "Where the open sky is (a tree at a forest edge: tilted to the open "
        "side)", section="Surroundings", lo=-1e6, hi=1e6)
    light_sky_weight: float = _p(
        0.0, "Pull of each node toward the sky direction (eta)", section="Surroundings",
        lo=0.0, hi=10.0)
    light_vigour: bool = _p(
        False, "With light: light is vigour - each year the light the buds receive is "
        "allocated down the tree and back (Borchert-Honda, Palubicki et al. 2009), so shoots "
        "in light grow longer and shaded ones shorter or stall, relative to the chapter's",
        section="Surroundings")
    light_apical_control: float = _p(
        0.5, "With light vigour: a split's share for its continuation per unit of light "
        "(lambda; above 0.5 the main axis is favoured, below it the new branches)",
        section="Surroundings", lo=0.0, hi=1.0)
    light_vigour_contrast: int = _p(
        4, "With light vigour: the power a bud's light is raised to before it is allocated "
        "(1: in proportion to the light, as Palubicki et al.; higher: shade weighs more)",
        section="Surroundings", lo=1, hi=16)
    light_vigour_max: float = _p(
        2.0, "With light vigour: the longest shoot, as a multiple of the chapter's",
        section="Surroundings", lo=0.0, hi=10.0)
    light_vigour_stall: float = _p(
        0.5, "With light vigour: a shoot whose vigour is below this share of the chapter's "
        "stops growing (a new branch is not grown)", section="Surroundings", lo=0.0, hi=1.0)
    light_diffuse: float = _p(
        1.0, "With light vigour: the share of a bud's light taken from the diffuse overcast "
        "sky, seen in 17 directions down to the horizon (a taller neighbour hides its low "
        "sky), instead of the shadow pyramid straight above (0: the pyramid alone)",
        section="Surroundings", lo=0.0, hi=1.0)
    light_diffuse_opacity: float = _p(
        1.0, "With light vigour and diffuse light: the share of a sky direction's light a "
        "cell its ray crosses hides per node hiding the whole cell face (at most all of it; "
        "1: as the covers say)", section="Surroundings", lo=0.0, hi=10.0)
    light_diffuse_reach: float = _p(
        12.0, "With light vigour and diffuse light: how far a bud looks along each sky "
        "direction for what hides it", section="Surroundings", unit="m", lo=0.0, hi=100.0)
    light_diffuse_tropism: float = _p(
        4.0, "With light vigour: pull of each branch node sideways, away from what hides its "
        "sky, times the share of the sky's light hidden (0: none; nothing turns in an open "
        "sky; the trunk stays upright)",
        section="Surroundings", lo=0.0, hi=10.0)
    obstacle_response: str = _p(
        "deflect", "A branch growing into an obstacle turns aside (deflect) or stops there",
        section="Surroundings", choices=OBSTACLE_RESPONSES)
    grove_columns: int = _p(
        1, "Trees grown together in one light grid: columns of the grove (its X)",
        section="Surroundings", lo=1, hi=32)
    grove_rows: int = _p(
        1, "Rows of the grove (its Y)", section="Surroundings", lo=1, hi=32)
    grove_spacing: float = _p(
        3.0, "Distance between neighbouring trees of the grove", section="Surroundings",
        unit="m", lo=0.0, hi=1000.0)
    grove_jitter: float = _p(
        0.0, "Each grove tree moves up to this far from its grid place (drawn from the seed)",
        section="Surroundings", unit="m", lo=0.0, hi=1000.0)
    grove_positions: str = _p(
        "", "Grove tree places instead of the grid: x,y pairs in metres separated by ';' "
        "(\"0,0; 3,0\")", section="Surroundings")
    grove_files: str = _p(
        "one", "Export a grove as one file, or one file per tree (<name>_<i>)",
        section="Surroundings", choices=("one", "per_tree"))
    pruned_branches: str = _p(
        "", "Nodes cut off with what grows from them: the <uid>s of Branch_<uid> bones, "
        "separated by commas (Pose Mode's Prune fills this in)", section="Surroundings")

    # --- Limits ------------------------------------------------------------------------
    max_nodes: int = _p(
        2_000_000, "Growth stops with an error beyond this many nodes (protects memory)",
        section="Limits", lo=1, hi=50_000_000, seed_name=None)

    # -----------------------------------------------------------------------------------
    # -----------------------------------------------------------------------------------
    def validate(self) -> "TreeGrowthProperties":
        """Raise ParameterError listing every invalid value; return self when all are valid."""
        problems = param_values.problems_of(self)
        if problems:
            raise ParameterError(problems)
        return self

    def resolved_seed(self) -> int:
        """The seed a build uses: the field, or one taken from the clock when it is 0."""
        if self.seed:
            return int(self.seed)
        return int(time.time_ns() // 1000) % (2**31 - 1) or 1

    def to_dict(self) -> dict:
        return param_values.json_dict(self)

    @classmethod
    def from_dict(cls, data: Any) -> "TreeGrowthProperties":
        """Parameters from a JSON-like dict: unknown keys and wrong types are errors,
        missing keys take defaults. The result is validated."""
        return cls(**param_values.values_from_json(dataclasses.fields(cls), data)).validate()

    def single_precision(self) -> "TreeGrowthProperties":
        """The same parameters with every real number rounded to 32-bit float.

        The seed's TreeGrowthProperties holds C floats, and Blender properties store
        single precision; rounding here makes a tree grown from JSON, the CLI or the UI
        identical for the same values."""
        return dataclasses.replace(self, **param_values.single_precision_changes(self))

    def replace(self, **changes) -> "TreeGrowthProperties":
        return dataclasses.replace(self, **changes)


def field_infos() -> list[dataclasses.Field]:
    """The parameter fields in declaration order (what UI, CLI and docs iterate)."""
    return list(dataclasses.fields(TreeGrowthProperties))
