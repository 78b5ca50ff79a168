"""Graph and field values at one instant → a world-space :class:`~x3dtrace.frame.types.FrameScene`
(one concatenated mesh, materials, lights, the bound camera, background and fog).
"""
