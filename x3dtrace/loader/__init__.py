"""Files → :class:`~x3dtrace.model.nodes.SceneGraph`: the XML and Classic VRML encodings,
PROTO expansion, Script declarations.  The only stage that imports lxml.
"""
