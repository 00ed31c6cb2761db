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
trex_test(test_store io 120 $<TARGET_FILE:trex>)
trex_test(test_roundtrip io 300 $<TARGET_FILE:trex>)
trex_test(test_badinput io 300 $<TARGET_FILE:trex>)
trex_test(test_reader io 300 $<TARGET_FILE:trex>)
trex_test(test_reader_faults io 300 $<TARGET_FILE:trex>)
trex_test(test_render render 300 $<TARGET_FILE:trex>)
target_link_libraries(test_render PRIVATE trex_cli)

# Fuzz targets: libFuzzer needs clang.  Each runs for a bounded time.
if(TREX_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TREX_FUZZ needs clang (CC=clang)")
  endif()
  set(TREX_FUZZ_SECONDS 30 CACHE STRING "seconds each fuzz target runs in the suite")
  foreach(f fuzz_nrrd fuzz_store)
    add_executable(${f} ${f}.c)
    target_link_libraries(${f} PRIVATE trex_io)
    target_compile_options(${f} PRIVATE -fsanitize=fuzzer)
    target_link_options(${f} PRIVATE -fsanitize=fuzzer)
    add_test(NAME ${f} COMMAND ${f} -max_total_time=${TREX_FUZZ_SECONDS} -max_len=8192
      -timeout=10 -rss_limit_mb=2048)
    set_tests_properties(${f} PROPERTIES LABELS "slow" TIMEOUT 300)
  endforeach()
endif()
