cmake_minimum_required(VERSION 3.20)
project(trex VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(TREX_SANITIZE "" CACHE STRING "Build with sanitizers: address (ASan+UBSan) or thread")
option(TREX_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(TREX_WERROR "Treat warnings as errors" OFF)

add_compile_definitions(_GNU_SOURCE)
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
if(TREX_WERROR)
  add_compile_options(-Werror)
endif()
if(TREX_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(TREX_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# Fuzzing sees the code it reaches: every library (and the trex binary) is
# built with libFuzzer's coverage instrumentation, and the targets in
# tests/ link libFuzzer itself.  Other programs of such a build get the
# sanitizer runtime's no-op coverage hooks.
if(TREX_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TREX_FUZZ needs clang (CC=clang)")
  endif()
  if(NOT TREX_SANITIZE)
    message(FATAL_ERROR "TREX_FUZZ needs TREX_SANITIZE=address (the coverage hooks' runtime)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(URING REQUIRED IMPORTED_TARGET liburing)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
find_library(AIO_LIB aio REQUIRED)
find_library(NUMA_LIB numa REQUIRED)
find_path(AIO_INC libaio.h REQUIRED)
find_path(NUMA_INC numa.h REQUIRED)
include(CheckSymbolExists)
include(TestBigEndian)
test_big_endian(TREX_BIG_ENDIAN)
if(TREX_BIG_ENDIAN)
  message(FATAL_ERROR "trex stores are little-endian and this code assumes a little-endian host")
endif()

# ---- common: the error type, the clock, statistics, input files -----------
add_library(trex_common STATIC common/err.c common/clock.c common/stats.c common/file.c
  common/par.c)
target_include_directories(trex_common PUBLIC common)
target_link_libraries(trex_common PUBLIC Threads::Threads m)

# ---- io: the brick store -------------------------------------------------
add_library(trex_io STATIC
  io/util.c io/quant.c io/geom.c io/format.c io/store.c io/txn.c io/writer.c
  io/nrrd.c io/source.c io/reader.c io/backend_uring.c io/backend_aio.c io/backend_sync.c
  io/hash.c io/hash_avx2.c io/convert.c)
target_include_directories(trex_io PUBLIC io)
# The quantization loops are the hot path of convert; let them vectorize
# (select-by-compare needs -fno-trapping-math; trex never reads FP flags).
set_source_files_properties(io/quant.c PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
# Payload checksums: an AVX2 build of XXH3 beside libxxhash's baseline one,
# picked at run time (io/hash.c)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(io/hash_avx2.c PROPERTIES COMPILE_OPTIONS "-O3;-mavx2")
endif()
target_include_directories(trex_io PRIVATE ${AIO_INC} ${NUMA_INC})
target_link_libraries(trex_io PUBLIC trex_common PkgConfig::XXHASH PkgConfig::URING ${AIO_LIB}
  ${NUMA_LIB} ZLIB::ZLIB Threads::Threads m)

# ---- render and composite --------------------------------------------------
add_library(trex_render STATIC render/tf.c render/camera.c render/footprint.c render/cells.c
  render/raycast.c render/march_scalar.c render/reference.c render/preint.c render/renderer.c
  render/raycaster.c)
target_include_directories(trex_render PUBLIC render)
target_link_libraries(trex_render PUBLIC PkgConfig::CJSON m)
# The ray caster's hot loops; the SIMD ones in files of their own, built
# for their instruction set and called only where the CPU has it.
set_source_files_properties(render/raycast.c render/march_scalar.c render/cells.c
  PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_sources(trex_render PRIVATE render/march_avx2.c render/march_avx512.c)
  set_source_files_properties(render/march_avx2.c PROPERTIES COMPILE_OPTIONS
    "-O3;-fno-trapping-math;-mavx2")
  set_source_files_properties(render/march_avx512.c PROPERTIES COMPILE_OPTIONS
    "-O3;-fno-trapping-math;-mavx512f")
endif()

add_library(trex_composite STATIC composite/composite.c)
target_include_directories(trex_composite PUBLIC composite)
target_link_libraries(trex_composite PUBLIC Threads::Threads m)

# ---- pipeline: the four stages ------------------------------------------------
add_library(trex_pipeline STATIC pipeline/pipeline.c pipeline/plan.c pipeline/stages.c
  pipeline/report.c pipeline/trace.c pipeline/still.c pipeline/reference.c pipeline/frames.c)
target_include_directories(trex_pipeline PUBLIC pipeline)
target_link_libraries(trex_pipeline PUBLIC trex_io trex_render trex_composite Threads::Threads m)

find_package(PNG REQUIRED)

# ---- tools: the trex command ---------------------------------------------
add_library(trex_cli STATIC tools/cli.c tools/store_cli.c tools/fields.c tools/scene.c
  tools/pngout.c tools/playfiles.c)
target_include_directories(trex_cli PUBLIC tools)
target_link_libraries(trex_cli PUBLIC trex_io trex_render trex_composite trex_pipeline PNG::PNG)

add_executable(trex tools/trex.c tools/cmd_gen.c tools/cmd_convert.c tools/cmd_info.c
  tools/cmd_verify.c tools/cmd_export.c tools/cmd_render.c tools/cmd_accuracy.c tools/cmd_iobench.c
  tools/cmd_play.c)
target_link_libraries(trex PRIVATE trex_cli)

# ---- bench: measuring tools (not installed, not part of trex) ---------------
add_executable(ioprobe bench/ioprobe.c)
target_link_libraries(ioprobe PRIVATE trex_cli)

enable_testing()
add_subdirectory(tests)
