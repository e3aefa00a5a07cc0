include(GoogleTest)

# Shared test helpers (numerical Jacobians, data paths).
add_library(canopy_test_support INTERFACE)
target_include_directories(canopy_test_support INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(canopy_test_support INTERFACE canopy::core GTest::gtest GTest::gtest_main)
target_compile_definitions(canopy_test_support INTERFACE
  CANOPY_DATA_DIR="${CANOPY_DATA_DIR}")

# Build time (CI builds the tests four times: native, arm64, armhf, sanitizers): test code is
# compiled at -O1 (what it runs is mostly the libraries, which keep the release flags), and the
# headers most tests include are precompiled once and reused by every test: GoogleTest, Eigen,
# and the core headers whose inline code costs 2-4 s to parse per file (a fifth of a typical
# test file's compile time, measured with g++ 12 -O1).
set(CANOPY_TEST_OPT -O1)
add_executable(canopy_test_pch pch_host.cc)
target_link_libraries(canopy_test_pch PRIVATE canopy_test_support canopy_warnings)
target_compile_options(canopy_test_pch PRIVATE ${CANOPY_TEST_OPT})
target_precompile_headers(canopy_test_pch PRIVATE <gtest/gtest.h> <Eigen/Core> <Eigen/Dense>
                          <map> <memory> <random> <string> <vector>
                          "${PROJECT_SOURCE_DIR}/core/graph/between_factor.h"
                          "${PROJECT_SOURCE_DIR}/core/graph/prior_factor.h"
                          "${PROJECT_SOURCE_DIR}/core/batch/batch_solver.h"
                          "${PROJECT_SOURCE_DIR}/core/isam2/isam2.h"
                          "${PROJECT_SOURCE_DIR}/core/smoother/fixed_lag_smoother.h"
                          "${PROJECT_SOURCE_DIR}/tests/support/random.h"
                          "${PROJECT_SOURCE_DIR}/tests/support/numerical_jacobian.h")

# canopy_add_test(<name> SOURCES <files...> LABELS <labels...> [LIBS <targets...>] [TIMEOUT s]
#                 [NO_PCH])
# One executable per call; every test case it holds is registered with ctest, labelled and
# given a timeout (a hang, e.g. under qemu, must fail rather than stall CI). NO_PCH for a test
# that must see its own definitions before Eigen is included (EIGEN_RUNTIME_NO_MALLOC).
function(canopy_add_test name)
  cmake_parse_arguments(T "NO_PCH" "TIMEOUT" "SOURCES;LABELS;LIBS" ${ARGN})
  if(CANOPY_UNIT_TESTS_ONLY AND NOT "unit" IN_LIST T_LABELS)
    return()
  endif()
  if(CANOPY_TEST_LABELS)  # only executables carrying one of these labels
    set(_keep FALSE)
    foreach(label IN LISTS T_LABELS)
      if(label IN_LIST CANOPY_TEST_LABELS)
        set(_keep TRUE)
      endif()
    endforeach()
    if(NOT _keep)
      return()
    endif()
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_executable(${name} ${T_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_link_libraries(${name} PRIVATE canopy_test_support canopy_warnings ${T_LIBS})
  target_compile_options(${name} PRIVATE ${CANOPY_TEST_OPT})
  if(NOT T_NO_PCH)
    target_precompile_headers(${name} REUSE_FROM canopy_test_pch)
  endif()
  if(CMAKE_CROSSCOMPILING)
    math(EXPR T_TIMEOUT "${T_TIMEOUT} * 3")  # emulated
  endif()
  # gtest_discover_tests flattens a list passed in PROPERTIES (CMake 3.25), so the labels are
  # set by an include file that ctest runs after discovery.
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120
                       TEST_LIST ${name}_TESTS PROPERTIES TIMEOUT ${T_TIMEOUT})
  set(labels_file "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
  file(WRITE "${labels_file}"
       "foreach(t IN LISTS ${name}_TESTS)\n"
       "  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${T_LABELS}\")\n"
       "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_file}")
endfunction()

set(_canopy_test_dirs core isam2 smoother smart_factors imu datasets evaluation vio install)
if(CANOPY_WITH_OPENCV)
  list(APPEND _canopy_test_dirs frontend)
endif()
foreach(dir ${_canopy_test_dirs})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
