"""The vocabulary every stage shares: X3D field and node types declared once, errors that
name file/line/node/field, transforms, colour spaces, URL rules.  Imports nothing above it.
"""
