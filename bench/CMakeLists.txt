# bench: measuring tools (not installed, not part of trex)
add_executable(ioprobe ioprobe.c)
target_link_libraries(ioprobe PRIVATE trex_cli)
set_target_properties(ioprobe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# raw steps -> one NetCDF-4 file, for bench_convert_formats.sh
add_executable(rawtonc rawtonc.c)
target_link_libraries(rawtonc PRIVATE PkgConfig::NETCDF)
set_target_properties(rawtonc PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# compositing across MPI ranks, for bench_composite_mpi.sh
if(TREX_HAVE_MPI)
  add_executable(composite_mpi composite_mpi.c)
  target_link_libraries(composite_mpi PRIVATE trex_composite_mpi m)
  set_target_properties(composite_mpi PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endif()
