# tools: the trex command -- option parsing, messages and calls into the
# libraries (not installed as a library; the binary is).
find_package(PNG REQUIRED)
# annotations' text: FreeType (libfreetype-dev) with Debian's DejaVu fonts
find_package(Freetype REQUIRED)
add_library(trex_cli STATIC cli.c store_cli.c fields.c scene.c pngout.c playfiles.c annotate.c
  ranks.c)
target_include_directories(trex_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(trex_cli PUBLIC trex_io trex_render trex_composite trex_pipeline PNG::PNG
  PkgConfig::CJSON Freetype::Freetype)
# under mpirun: a rank's region, frames composited across ranks (ranks.c)
if(TREX_HAVE_MPI)
  target_compile_definitions(trex_cli PRIVATE TREX_HAVE_MPI)
  target_link_libraries(trex_cli PUBLIC trex_composite_mpi)
endif()

add_executable(trex trex.c cmd_gen.c cmd_convert.c cmd_info.c cmd_verify.c cmd_export.c cmd_probe.c
  cmd_render.c cmd_accuracy.c cmd_iobench.c cmd_play.c)
target_link_libraries(trex PRIVATE trex_cli)
# build/trex, where the README, the scripts and the benchmarks look for it
set_target_properties(trex PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
install(TARGETS trex RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
