# libFuzzer targets of the file parsers, run by `toolchains/canopy fuzz` (build/sanitize/fuzz):
# each hands one input to a reader as a whole file of its format; the reader must answer with
# a result or a Status, never crash, abort, leak or hang. The targets link libFuzzer's main.
# Seed inputs: corpus/<target>/.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CANOPY_BUILD_FUZZERS needs clang (libFuzzer); configure with "
                      "-DCMAKE_CXX_COMPILER=clang++")
endif()

# The targets link the libraries of the sanitizer build they are part of: `toolchains/canopy
# test-sanitize` and `fuzz` share build/sanitize, so CI compiles the libraries once for both,
# with the coverage instrumentation of fuzzer-no-link that libFuzzer steers by (in the unit
# tests it only counts).
if(NOT "fuzzer-no-link" IN_LIST CANOPY_SANITIZE)
  message(FATAL_ERROR "CANOPY_BUILD_FUZZERS needs CANOPY_SANITIZE to hold fuzzer-no-link "
                      "(coverage for libFuzzer), e.g. address;undefined;fuzzer-no-link")
endif()

add_custom_target(canopy_fuzzers)
function(canopy_add_fuzzer name)
  add_executable(${name} ${name}.cc)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  target_link_libraries(${name} PRIVATE canopy::datasets canopy_warnings)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(canopy_fuzzers ${name})
endfunction()

canopy_add_fuzzer(fuzz_euroc_csv)
canopy_add_fuzzer(fuzz_tracks)
canopy_add_fuzzer(fuzz_yaml)
canopy_add_fuzzer(fuzz_sensor_yaml)
canopy_add_fuzzer(fuzz_g2o)
