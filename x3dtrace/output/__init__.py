"""Colour → files: the image encoders, frame sequences and animation containers, and the
dask cluster that renders frames elsewhere.
"""
