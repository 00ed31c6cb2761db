trex-tf
color 0 0 0 0
color 10 1 0.5 0 # warm
opacity 0 0
opacity 10 0.8
