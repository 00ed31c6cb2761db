# bench: measuring tools (not installed, not part of trex)
add_executable(ioprobe ioprobe.c)
target_link_libraries(ioprobe PRIVATE trex_cli)
set_target_properties(ioprobe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# raw steps -> one NetCDF-4 file, for bench_convert_formats.sh
add_executable(rawtonc rawtonc.c)
target_link_libraries(rawtonc PRIVATE PkgConfig::NETCDF)
set_target_properties(rawtonc PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# compositing across MPI ranks, for bench_composite_mpi.sh
# and IceT's beside it where IceT is found: Debian's paraview-dev
# (/usr/include/paraview-5.11/vtkicet), or a tree of its packages unpacked
# at TREX_ICET_ROOT (bench_composite_mpi.sh --icet makes one)
if(TREX_HAVE_MPI)
  add_executable(composite_mpi composite_mpi.c)
  target_link_libraries(composite_mpi PRIVATE trex_composite_mpi m)
  set_target_properties(composite_mpi PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  set(TREX_ICET_ROOT "" CACHE PATH "a root holding IceT 2.2 (usr/include/paraview-5.11, usr/lib)")
  find_path(ICET_INC IceT.h
    PATHS ${TREX_ICET_ROOT}/usr/include/paraview-5.11/vtkicet/src/include
      /usr/include/paraview-5.11/vtkicet/src/include NO_DEFAULT_PATH)
  find_library(ICET_CORE vtkIceTCore-pv5.11
    PATHS ${TREX_ICET_ROOT}/usr/lib/x86_64-linux-gnu /usr/lib/x86_64-linux-gnu NO_DEFAULT_PATH)
  find_library(ICET_MPI vtkIceTMPI-pv5.11
    PATHS ${TREX_ICET_ROOT}/usr/lib/x86_64-linux-gnu /usr/lib/x86_64-linux-gnu NO_DEFAULT_PATH)
  if(ICET_INC AND ICET_CORE AND ICET_MPI)
    target_compile_definitions(composite_mpi PRIVATE TREX_HAVE_ICET)
    target_include_directories(composite_mpi PRIVATE ${ICET_INC})
    target_link_libraries(composite_mpi PRIVATE ${ICET_MPI} ${ICET_CORE})
    message(STATUS "IceT for bench/composite_mpi: ${ICET_CORE}")
  endif()
endif()
# the ray caster's gathers per second, for bench_render_vtk.sh (x86-64)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_executable(gatherprobe gatherprobe.c)
  set_target_properties(gatherprobe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endif()
