# libFuzzer targets of the file parsers, run by `toolchains/canopy fuzz` (build/fuzz): each
# hands one input to a reader as a whole file of its format; the reader must answer with a
# result or a Status, never crash, abort, leak or hang. The libraries are built with
# CANOPY_SANITIZE=address;undefined;fuzzer-no-link (coverage for libFuzzer to steer by); the
# targets link libFuzzer's main. Seed inputs: corpus/<target>/.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CANOPY_BUILD_FUZZERS needs clang (libFuzzer); configure with "
                      "-DCMAKE_CXX_COMPILER=clang++")
endif()

# Build time: the parsers and what they call, not all of canopy::core and canopy::datasets
# (18 of their 48 files: the members the linker takes from the two libraries for these
# targets). A parser that comes to need another file is a link error here: add the file.
add_library(canopy_fuzz_parsers STATIC
  ${PROJECT_SOURCE_DIR}/core/common/check.cc
  ${PROJECT_SOURCE_DIR}/core/common/status.cc
  ${PROJECT_SOURCE_DIR}/core/io/yaml.cc
  ${PROJECT_SOURCE_DIR}/core/manifold/rot3.cc
  ${PROJECT_SOURCE_DIR}/core/manifold/pose3.cc
  ${PROJECT_SOURCE_DIR}/core/manifold/nav_state.cc
  ${PROJECT_SOURCE_DIR}/core/graph/key.cc
  ${PROJECT_SOURCE_DIR}/core/graph/values.cc
  ${PROJECT_SOURCE_DIR}/core/graph/noise_model.cc
  ${PROJECT_SOURCE_DIR}/core/graph/factor.cc
  ${PROJECT_SOURCE_DIR}/core/graph/factor_graph.cc
  ${PROJECT_SOURCE_DIR}/core/linear/jacobian_factor.cc
  ${PROJECT_SOURCE_DIR}/core/linear/hessian_factor.cc
  ${PROJECT_SOURCE_DIR}/datasets/euroc/csv.cc
  ${PROJECT_SOURCE_DIR}/datasets/euroc/euroc_reader.cc
  ${PROJECT_SOURCE_DIR}/datasets/euroc/sensor_yaml.cc
  ${PROJECT_SOURCE_DIR}/datasets/g2o/g2o_reader.cc
  ${PROJECT_SOURCE_DIR}/datasets/evaluation/trajectory_io.cc)
target_compile_features(canopy_fuzz_parsers PUBLIC cxx_std_17)
target_include_directories(canopy_fuzz_parsers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(canopy_fuzz_parsers PUBLIC Eigen3::Eigen PRIVATE canopy_warnings)

add_custom_target(canopy_fuzzers)
function(canopy_add_fuzzer name)
  add_executable(${name} ${name}.cc)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  target_link_libraries(${name} PRIVATE canopy_fuzz_parsers canopy_warnings)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(canopy_fuzzers ${name})
endfunction()

canopy_add_fuzzer(fuzz_euroc_csv)
canopy_add_fuzzer(fuzz_tracks)
canopy_add_fuzzer(fuzz_yaml)
canopy_add_fuzzer(fuzz_sensor_yaml)
canopy_add_fuzzer(fuzz_g2o)
