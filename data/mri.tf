trex-tf
# A T1-weighted MRI head in 8-bit codes (values 0..255): air and noise
# (below ~40) transparent, skin and fat faint and warm, grey and white
# matter brighter and denser.  Used by bench/bench_render_vtk.sh --nifti.
color     0   0.00 0.00 0.00
color    60   0.55 0.25 0.15
color   110   0.90 0.65 0.45
color   160   1.00 0.95 0.85
color   255   1.00 1.00 1.00
opacity   0   0.00
opacity  40   0.00
opacity  70   0.02
opacity 110   0.06
opacity 160   0.15
opacity 255   0.30
