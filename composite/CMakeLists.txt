# composite: frames, tiles, visibility order and back-to-front OVER.
trex_add_library(trex_composite
  SOURCES composite.c
  HEADERS trex_composite.h)
target_link_libraries(trex_composite PUBLIC trex_common m)
