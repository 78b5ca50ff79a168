"""SceneGraph × t → field values: TimeSensors in closed form, interpolators, the event
cascade along ROUTEs and the Script runtime (the only importer of quickjs).  It never
changes the graph: every frame is derived from its time alone.
"""
