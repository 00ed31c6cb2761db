trex-tf
# the demo's transfer function: density 1 (light) .. 3 (heavy).
# The mixing layer (around 2) is opaque and warm; the pure fluids are
# nearly transparent.
color   1.0   0.10 0.20 0.80
color   1.6   0.20 0.60 1.00
color   2.0   1.00 1.00 0.90
color   2.4   1.00 0.60 0.10
color   3.0   0.80 0.10 0.05
opacity 1.0   0.00
opacity 1.3   0.00
opacity 1.7   0.15
opacity 2.0   0.40
opacity 2.3   0.15
opacity 2.7   0.00
opacity 3.0   0.00
