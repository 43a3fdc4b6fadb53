"""Growth: the virtual tree of branch nodes.

Takes the parameters (``core.params``) and a seed, and hands on ``Nodes`` and ``Branches``
(``core.model``): the chapter's growth (``virtual_tree``), the shape controls it calls at
named points (``shape``), and the grown tree settled into its surroundings (``light``: the
shade grid; ``surroundings``: shedding in shade, obstacles, pruning; ``obstacles``: exact
segment tests against obstacle triangles, which the mesh asks too; ``vigour``: light as
vigour, the Borchert-Honda allocation; ``fronds``: the chapter's frond size, which shading
reads). Nothing here knows about bones, meshes or keys.
"""
