"""Hits → colour: surface values at hit points, the X3D lighting equation (numpy reference
and compiled kernels), transparency layers and shadow rays, background, line overlay.
"""
