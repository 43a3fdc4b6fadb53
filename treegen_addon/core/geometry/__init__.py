"""Geometry: grown nodes -> bones and meshes.

Takes ``Nodes`` from growth and the parameters, and hands on the ``Skeleton`` (which nodes
become bones and which bone governs each node: ``skeleton``) and ``MeshArrays``: the
chapter's branch rings and fronds (``mesh``, with its leaf cards ``foliage``, cut-out
outlines ``leaf_outline`` and ``twigs``), the order leaves are drawn in (``leaf_layers``),
smooth joints (``skin``), levels of detail and the impostor (``lod``, ``impostor``),
collision capsules (``colliders``), and the mesh kept out of obstacles (``clearance``);
``rows`` holds the row-wise vector arithmetic they share.
"""
