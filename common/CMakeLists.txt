# common: the error type, the clock, the stage-time account, statistics,
# input files, the parallel-for.  Includes nothing of trex.
trex_add_library(trex_common
  SOURCES err.c clock.c stats.c file.c par.c
  HEADERS trex_common.h)
target_link_libraries(trex_common PUBLIC Threads::Threads m)
