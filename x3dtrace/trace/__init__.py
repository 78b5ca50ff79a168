"""Rays → hits: the one wrapper of embreex (float32 is confined here) and the coplanar
front-face index.
"""
