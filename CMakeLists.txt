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
  add_compile_definitions(TREX_SANITIZED) # io/guard.c: a sanitizer's exit is trex's bug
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
# users' formats: NIfTI-1/2 through Debian's nifti2 library (and znzlib)
find_library(NIFTI2_LIB nifti2 REQUIRED)
find_library(ZNZ_LIB znz REQUIRED)
find_path(NIFTI_INC nifti2_io.h PATH_SUFFIXES nifti REQUIRED)
# NetCDF (classic and netCDF-4) through libnetcdf
pkg_check_modules(NETCDF REQUIRED IMPORTED_TARGET netcdf)
# HDF5 through libhdf5 (Debian's serial build)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
# VTK XML image data and ParaView collections through expat
pkg_check_modules(EXPAT REQUIRED IMPORTED_TARGET expat)
include(CheckSymbolExists)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(TestBigEndian)
test_big_endian(TREX_BIG_ENDIAN)
if(TREX_BIG_ENDIAN)
  message(FATAL_ERROR "trex stores are little-endian and this code assumes a little-endian host")
endif()

# Headers install into include/trex; a consumer sees only the public ones
# (trex_*.h), through the installed targets or pkg-config (below).
set(TREX_INCLUDE_INSTALL ${CMAKE_INSTALL_INCLUDEDIR}/trex)
# trex_add_library(NAME SOURCES... HEADERS h...): a static library of one
# folder, its public headers installed, exported as trex::NAME.
function(trex_add_library name)
  cmake_parse_arguments(A "" "" "SOURCES;HEADERS" ${ARGN})
  add_library(${name} STATIC ${A_SOURCES})
  add_library(trex::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${TREX_INCLUDE_INSTALL}>)
  set_target_properties(${name} PROPERTIES EXPORT_NAME ${name})
  install(TARGETS ${name} EXPORT trexTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(FILES ${A_HEADERS} DESTINATION ${TREX_INCLUDE_INSTALL})
endfunction()

# One folder, one CMakeLists.txt; the order is the order of dependency.
add_subdirectory(common)
add_subdirectory(io)
add_subdirectory(render)
add_subdirectory(composite)
add_subdirectory(pipeline)
add_subdirectory(tools)
add_subdirectory(bench)

# ---- the package: trexConfig.cmake (find_package(trex)) and trex.pc -------
install(EXPORT trexTargets NAMESPACE trex:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/trex)
configure_package_config_file(cmake/trexConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/trexConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/trex)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/trexConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/trexConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/trexConfigVersion.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/trex)
file(RELATIVE_PATH TREX_PC_TO_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
configure_file(cmake/trex.pc.in ${CMAKE_CURRENT_BINARY_DIR}/trex.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/trex.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

enable_testing()
add_subdirectory(tests)
