"""TreeGen's engine: the seed's two-phase tree generator as plain Python + numpy.

Nothing below this package imports bpy, so it runs and is tested without Blender.

    from treegen_addon.core import TreeGrowthProperties, build_tree
    model = build_tree(TreeGrowthProperties(seed=7))
"""

from .build import build_tree
from .growth.virtual_tree import TreeTooLargeError
from .model import BEGIN, END, FROND, SEGMENT, TreeModel
from .params import ParameterError, TreeGrowthProperties

__all__ = ["TreeGrowthProperties", "build_tree", "TreeModel", "ParameterError",
           "TreeTooLargeError", "BEGIN", "SEGMENT", "END", "FROND"]
