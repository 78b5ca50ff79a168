"""Image files → filtered textures: decoding under a size limit, mip maps, lookups, movie
frames.
"""
