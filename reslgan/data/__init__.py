"""The data stage: downloads, catalogs, synthetic clips, the 66-value features, windows, HDF5 shards and the
clip store. May import ``mocap`` and ``common``.
"""
