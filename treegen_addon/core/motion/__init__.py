"""Motion: the animation clips' keys and the shader-wind vertex data.

Takes the ``Skeleton`` and ``Nodes`` (and the ``MeshArrays`` for the vertex data) and hands
on key arrays: the wind sway per bone (``wind``: the chapter's, or the layered wind of
``layered_wind``; their curve maths in ``sway_keys`` and ``sway_handles``), the Grow clip (``grow_clip``), the clips a tree
carries (``clips``) and the per-vertex wind data engines sway in the shader
(``vertex_wind``). Writing them into Blender or a file is the job of ``formats`` and
``blender``.
"""
