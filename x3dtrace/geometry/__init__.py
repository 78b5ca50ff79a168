"""One geometry node and its field values → a local triangle mesh or line mesh, in the
node's own coordinates (primitives, indexed meshes, extrusion, elevation grids, 2D, text).
"""
