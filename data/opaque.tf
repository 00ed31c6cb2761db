trex-tf
# Dense everywhere in [0, 1]: opacity 0.3 at 0 rising to 0.9 at 1, white.
# For measuring early termination (docs/SLICER.md): rays through a few
# voxels of it are opaque.
color   0   1 1 1
opacity 0   0.3
opacity 1   0.9
