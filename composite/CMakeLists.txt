# composite: frames, tiles, visibility order and back-to-front OVER.
trex_add_library(trex_composite
  SOURCES composite.c
  HEADERS trex_composite.h)
target_link_libraries(trex_composite PUBLIC trex_common m)

# The compositor across MPI ranks, where MPI is found: a library of its
# own, so that only what composites across ranks links MPI.
find_package(MPI COMPONENTS C QUIET)
if(MPI_C_FOUND)
  add_library(trex_composite_mpi STATIC mpi.c)
  target_include_directories(trex_composite_mpi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(trex_composite_mpi PUBLIC trex_composite MPI::MPI_C)
  set(TREX_HAVE_MPI ON PARENT_SCOPE)
else()
  message(STATUS "MPI not found: no compositing across ranks (libopenmpi-dev)")
  set(TREX_HAVE_MPI OFF PARENT_SCOPE)
endif()
