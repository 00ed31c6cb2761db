# One small program per test; exit 0 pass, 1 fail, 77 skip.
# trex_test(NAME LABEL TIMEOUT [ARGS...]) builds tests/NAME.c and registers it.
function(trex_test name label timeout)
  add_executable(${name} ${name}.c)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE trex_io ZLIB::ZLIB Threads::Threads m)
  add_test(NAME ${name} COMMAND ${name} ${ARGN})
  set_tests_properties(${name} PROPERTIES LABELS "${label}" TIMEOUT ${timeout}
    SKIP_RETURN_CODE 77)
endfunction()

trex_test(test_nrrd quick 30)
trex_test(test_quant quick 30)
trex_test(test_format quick 30)
trex_test(test_guard quick 30)
trex_test(test_store io 120 $<TARGET_FILE:trex>)
trex_test(test_roundtrip io 300 $<TARGET_FILE:trex>)
# NetCDF and HDF5 storage trex reads itself, against the libraries' writers
trex_test(test_direct io 60)
target_link_libraries(test_direct PRIVATE PkgConfig::NETCDF PkgConfig::HDF5)
# orientation: flipped, permuted and oblique grids in both renderers
find_package(PNG REQUIRED)
trex_test(test_orient render 300 $<TARGET_FILE:trex>)
target_link_libraries(test_orient PRIVATE PNG::PNG)
# tests that draw with the slicer: OSMesa's own allocations are not leaks,
# (tests/lsan.supp)
set(TREX_LSAN_ENV "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
# Under TSan they draw with the ray caster only: llvmpipe's JIT (LLVM,
# libgcc's frame registration) is not instrumented and its own locking is
# reported as races and double locks inside Mesa; the slicer is checked in
# the other builds (and test_slicer, label gl, is not in the TSan run)
if(TREX_SANITIZE STREQUAL "thread")
  list(APPEND TREX_LSAN_ENV "TREX_TEST_NO_SLICER=1")
endif()
set_tests_properties(test_orient PROPERTIES ENVIRONMENT "${TREX_LSAN_ENV}")
# bad input, one program per concern (tests/badinput.h holds their helpers)
foreach(c raw nrrd store stripes full signals existing export)
  trex_test(test_bad_${c} io 300 $<TARGET_FILE:trex>)
endforeach()
trex_test(test_outputs io 300 $<TARGET_FILE:trex>)
trex_test(test_reader io 300 $<TARGET_FILE:trex>)
trex_test(test_reader_faults io 300 $<TARGET_FILE:trex>)
trex_test(test_par quick 60)
trex_test(test_composite composite 30)
target_link_libraries(test_composite PRIVATE trex_composite)
trex_test(test_tf quick 30)
target_link_libraries(test_tf PRIVATE trex_render)
trex_test(test_render render 300 $<TARGET_FILE:trex>)
trex_test(test_render_cli render 300 $<TARGET_FILE:trex>)
target_link_libraries(test_render PRIVATE trex_cli)
# placing the camera: views, framing, relative moves, empty frames
trex_test(test_camera render 120 $<TARGET_FILE:trex>)
target_link_libraries(test_camera PRIVATE trex_cli)
# colour maps and opacity presets, ParaView JSON rescaled and picked
trex_test(test_presets render 120 $<TARGET_FILE:trex>)
target_link_libraries(test_presets PRIVATE trex_cli PNG::PNG)
# clip planes and cut faces: closed forms, the reference, both renderers, unread bricks
trex_test(test_clip render 300 $<TARGET_FILE:trex>)
target_link_libraries(test_clip PRIVATE trex_cli)
# blend modes: mip, minip, average against closed forms and the reference
trex_test(test_blend render 300 $<TARGET_FILE:trex>)
target_link_libraries(test_blend PRIVATE trex_cli)
# sample jitter: the offsets, a sharp edge, reproducible and seamless frames
trex_test(test_jitter render 120 $<TARGET_FILE:trex>)
target_link_libraries(test_jitter PRIVATE trex_cli)
# lighting controls and gradient opacity against Blinn-Phong's closed form
trex_test(test_light render 120 $<TARGET_FILE:trex>)
target_link_libraries(test_light PRIVATE trex_cli)
# embedded geometry: the mesh parsers, a plane through box against its closed form
trex_test(test_geometry render 300 $<TARGET_FILE:trex>)
target_link_libraries(test_geometry PRIVATE trex_cli)
# they draw with the slicer too (OSMesa's allocations; not under TSan)
set_tests_properties(test_clip test_blend test_jitter test_light test_geometry
  PROPERTIES ENVIRONMENT "${TREX_LSAN_ENV}")
trex_test(test_stop io 300 $<TARGET_FILE:trex>)
trex_test(test_messages io 120 $<TARGET_FILE:trex>)
target_link_libraries(test_messages PRIVATE PkgConfig::CJSON)
trex_test(test_codes render 120 $<TARGET_FILE:trex>)
trex_test(test_play render 300 $<TARGET_FILE:trex>)
# the pipeline library from C, with its own renderer behind the table
trex_test(test_pipeline render 120 $<TARGET_FILE:trex>)
trex_test(test_slicer gl 300 $<TARGET_FILE:trex>)
target_link_libraries(test_pipeline PRIVATE trex_pipeline)
target_link_libraries(test_slicer PRIVATE trex_pipeline)
set_tests_properties(test_slicer PROPERTIES ENVIRONMENT "${TREX_LSAN_ENV}")
# the read benchmark's tools (bench/ioprobe, iobench --no-verify)
add_test(NAME test_bench_tools COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_tools.sh
  $<TARGET_FILE:trex> $<TARGET_FILE:ioprobe>)
set_tests_properties(test_bench_tools PROPERTIES LABELS io TIMEOUT 120 SKIP_RETURN_CODE 77)

# The libraries as others link them: installed into a temporary prefix, a
# small program built against them (find_package and pkg-config) plays
# three frames (tests/consumer/run.sh).  Not in sanitizer builds: the
# consumer would need their runtimes.
if(NOT TREX_SANITIZE)
  add_test(NAME test_consumer COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh
    ${CMAKE_BINARY_DIR} $<TARGET_FILE:trex> ${CMAKE_C_COMPILER})
  set_tests_properties(test_consumer PROPERTIES LABELS render TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()

# The golden frames: render and play outputs byte-identical to the sums
# made before the renderer table (issue 11); gcc builds only
add_test(NAME test_golden COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/golden/frames.sh
  $<TARGET_FILE:trex> --check-compiler ${CMAKE_C_COMPILER_ID})
set_tests_properties(test_golden PROPERTIES LABELS render TIMEOUT 120 SKIP_RETURN_CODE 77)

# Users' formats against their reference writers (nibabel, h5py, libnetcdf's
# ncgen, VTK): Debian's python3 with numpy and the writer; skipped (77)
# when a writer is not installed
find_program(TREX_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(TREX_PYTHON3)
  foreach(f nifti netcdf hdf5 vti export)
    add_test(NAME test_fmt_${f} COMMAND ${TREX_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_fmt_${f}.py
      $<TARGET_FILE:trex>)
    set_tests_properties(test_fmt_${f} PROPERTIES LABELS io TIMEOUT 300 SKIP_RETURN_CODE 77
      ENVIRONMENT "${TREX_LSAN_ENV}")
  endforeach()
  # missing values: a synthetic coastline in every renderer and the reference
  add_test(NAME test_missing COMMAND ${TREX_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_missing.py
    $<TARGET_FILE:trex>)
  set_tests_properties(test_missing PROPERTIES LABELS render TIMEOUT 300 SKIP_RETURN_CODE 77
    ENVIRONMENT "${TREX_LSAN_ENV}")
  # trex probe: exact at centres, trilinear between, bounds, missing data
  add_test(NAME test_probe COMMAND ${TREX_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_probe.py
    $<TARGET_FILE:trex>)
  set_tests_properties(test_probe PROPERTIES LABELS io TIMEOUT 120 SKIP_RETURN_CODE 77
    ENVIRONMENT "${TREX_LSAN_ENV}")
endif()

# Debian 12's own kernel (6.1) in a qemu guest: tmpfs without O_DIRECT, the
# io_uring of 6.1, two NUMA nodes (tests/kernel/guest.sh; skipped, 77,
# without qemu, the kernel image or a static busybox)
add_test(NAME test_kernel COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/kernel/guest.sh
  $<TARGET_FILE:trex>)
set_tests_properties(test_kernel PROPERTIES LABELS kernel TIMEOUT 900 SKIP_RETURN_CODE 77)
# NUMA placement on a two-node guest (the same qemu guest): every brick's
# ring memory on its node (move_pages), both nodes reading and rendering
# their bricks, frames equal to --numa off's (tests/kernel/numa.sh)
add_test(NAME test_numa COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/kernel/numa.sh
  $<TARGET_FILE:trex>)
set_tests_properties(test_numa PROPERTIES LABELS numa TIMEOUT 600 SKIP_RETURN_CODE 77)

# regions across ranks on one process: the decomposition, and its
# regions' partial frames composited in its order equal the whole frame
trex_test(test_decomp render 300 $<TARGET_FILE:trex>)
target_link_libraries(test_decomp PRIVATE trex_cli)
# the report over ranks: min / median / max per stage, the limiting rank
# and stage, imbalance (from synthetic per-rank reports)
trex_test(test_ranks_report quick 30)
target_link_libraries(test_ranks_report PRIVATE trex_pipeline)

# Across MPI ranks (label mpi): the compositor under mpirun with P ranks,
# P = 1..6 (binary swap for 2 and 4, radix-k rounds of 3 and 5, mixed for 6)
if(TREX_HAVE_MPI)
  add_executable(test_mpi_composite test_mpi_composite.c)
  target_link_libraries(test_mpi_composite PRIVATE trex_composite_mpi)
  foreach(p 1 2 3 4 5 6)
    add_test(NAME test_mpi_composite_${p}
      COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/mpi_run.sh ${p} $<TARGET_FILE:test_mpi_composite>)
    # (Open MPI's plugins, unloaded at MPI_Finalize, leave allocations
    # LeakSanitizer cannot name: leaks are not checked under mpirun; memory
    # errors are)
    set_tests_properties(test_mpi_composite_${p} PROPERTIES LABELS mpi TIMEOUT 120
      SKIP_RETURN_CODE 77 ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endforeach()
  # trex render under mpirun: frames equal one process's, each rank reads
  # only its region, a damaged brick stops every rank with one line
  add_test(NAME test_mpi_render COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi_render.sh
    $<TARGET_FILE:trex>)
  set_tests_properties(test_mpi_render PROPERTIES LABELS mpi TIMEOUT 600 SKIP_RETURN_CODE 77
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1;TREX_PYTHON3=${TREX_PYTHON3}")
endif()

# Fuzz targets (libFuzzer; the libraries they reach are instrumented, see
# the top CMakeLists.txt).  Each starts from its committed seed corpus in
# tests/corpus/NAME/ and writes what it finds to the build directory, never
# to the source tree, and runs for a bounded time.
if(TREX_FUZZ)
  set(TREX_FUZZ_SECONDS 30 CACHE STRING "seconds each fuzz target runs in the suite")
  foreach(f fuzz_nrrd fuzz_store fuzz_tf fuzz_playfiles fuzz_sources fuzz_mesh)
    add_executable(${f} ${f}.c)
    target_link_libraries(${f} PRIVATE trex_io trex_render)
    target_link_options(${f} PRIVATE -fsanitize=fuzzer)
    set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus/${f})
    file(MAKE_DIRECTORY ${work})
    # netCDF-4 and HDF5 seeds are larger than the other formats' headers
    set(max_len 8192)
    if(f STREQUAL "fuzz_sources")
      set(max_len 20480)
    endif()
    add_test(NAME ${f} COMMAND ${f} -max_total_time=${TREX_FUZZ_SECONDS} -max_len=${max_len}
      -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 ${work}
      ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${f})
    set_tests_properties(${f} PROPERTIES LABELS "slow" TIMEOUT 300)
  endforeach()
  target_link_libraries(fuzz_playfiles PRIVATE trex_cli)
  set_tests_properties(fuzz_sources PROPERTIES ENVIRONMENT "${TREX_LSAN_ENV}")
endif()
