cmake_minimum_required(VERSION 3.21)
project(canopy VERSION 0.1.0 LANGUAGES CXX)

option(CANOPY_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(CANOPY_BUILD_BENCHMARKS "Build the canopy_bench_* programs" ON)
option(CANOPY_WERROR "Treat warnings as errors (CI)" OFF)
option(CANOPY_BUILD_TOOLS "Build the command-line tools (canopy_simulate, canopy_evaluate, ...)" ON)
# The ARM cross builds run only the `unit` tests under qemu: building the rest is wasted time.
option(CANOPY_UNIT_TESTS_ONLY "Build only the test executables labelled unit" OFF)
set(CANOPY_TEST_LABELS "" CACHE STRING
    "When set, build only the test executables carrying one of these labels (a ;-list)")
set(CANOPY_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Third-party test data (see ../shared/data/README.md); realdata tests skip when absent")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/toolchains/cmake")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# SuiteSparse is required: CCOLAMD/COLAMD give the (constrained) orderings, CHOLMOD the batch
# solver. Debian 12 ships 5.12 without a CMake config: toolchains/cmake/FindSuiteSparse.cmake.
find_package(SuiteSparse REQUIRED COMPONENTS CCOLAMD COLAMD CHOLMOD)
# yaml-cpp reads every yaml file (sensor calibration, configs) behind core/io/yaml.h, the only
# file that includes it. The ARM cross builds take it from a sysroot that toolchains/canopy
# stages (its -dev package is not Multi-Arch, so it cannot be installed for a foreign arch).
find_package(yaml-cpp 0.6 REQUIRED)
# OpenCV only for the stereo front end (vio/frontend). On by default natively; the ARM cross
# builds turn it off (no OpenCV for the target is installed).
if(CMAKE_CROSSCOMPILING)
  set(_canopy_opencv_default OFF)
else()
  set(_canopy_opencv_default ON)
endif()
option(CANOPY_WITH_OPENCV "Build the OpenCV stereo front end and image-based replay"
       ${_canopy_opencv_default})
if(CANOPY_WITH_OPENCV)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs video calib3d features2d)
endif()

# Code for the build machine's own CPU (-march=native: AVX2/FMA on current x86-64, which
# doubles the throughput of the dense clique kernels). Off by default so that binaries run
# on any CPU of the target architecture; aarch64's baseline already has NEON and FMA. The
# flag is a PUBLIC option of canopy::core (core/CMakeLists.txt): whatever links Canopy must
# be compiled with it too, since Eigen's fixed-size members change alignment with AVX.
option(CANOPY_NATIVE_ARCH "Compile for the build machine's CPU (-march=native)" OFF)

# Sanitizers for the whole build (every library and test must be instrumented alike, so this is
# the one flag set for all targets), e.g. "address;undefined" for `toolchains/canopy
# test-sanitize`, plus "fuzzer-no-link" for the fuzz targets' libraries. UBSan findings abort
# (-fno-sanitize-recover), so that a test with one fails instead of printing and passing.
set(CANOPY_SANITIZE "" CACHE STRING "Sanitizers for all targets, a ;-list (address;undefined)")
if(CANOPY_SANITIZE)
  list(JOIN CANOPY_SANITIZE "," _canopy_sanitizers)
  add_compile_options(-fsanitize=${_canopy_sanitizers} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${_canopy_sanitizers})
  if("undefined" IN_LIST CANOPY_SANITIZE)
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
endif()
# libFuzzer targets of the file parsers (tests/fuzz); clang only.
option(CANOPY_BUILD_FUZZERS "Build the libFuzzer targets of the parsers (clang)" OFF)

# Per-target warnings; errors only when CANOPY_WERROR is on (CI).
add_library(canopy_warnings INTERFACE)
target_compile_options(canopy_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${CANOPY_WERROR}>:-Werror>)

add_subdirectory(core)
add_subdirectory(smart_factors)
add_subdirectory(datasets)
add_subdirectory(vio)
if(CANOPY_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
# The heap-allocation counter of the allocation tests and canopy_bench_vio.
if(CANOPY_BUILD_BENCHMARKS OR CANOPY_BUILD_TESTS)
  add_subdirectory(tests/support)
endif()
if(CANOPY_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

if(CANOPY_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(CANOPY_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# ---- install / export: find_package(canopy) from a user's project --------------------------
include(CMakePackageConfigHelpers)
set(_canopy_install_targets canopy_core canopy_smart_factors canopy_datasets canopy_vio
    canopy_warnings)
if(TARGET canopy_frontend)
  list(APPEND _canopy_install_targets canopy_frontend)
endif()
install(TARGETS ${_canopy_install_targets} EXPORT canopyTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY core smart_factors datasets vio DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/canopy
        FILES_MATCHING PATTERN "*.h")
install(EXPORT canopyTargets NAMESPACE canopy:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/canopy)
configure_package_config_file(toolchains/cmake/canopyConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/canopyConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/canopy)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/canopyConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/canopyConfig.cmake ${PROJECT_BINARY_DIR}/canopyConfigVersion.cmake
              toolchains/cmake/FindSuiteSparse.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/canopy)

message(STATUS "Canopy ${PROJECT_VERSION}: build type ${CMAKE_BUILD_TYPE}, tests ${CANOPY_BUILD_TESTS}, "
               "benchmarks ${CANOPY_BUILD_BENCHMARKS}, native arch ${CANOPY_NATIVE_ARCH}, OpenCV front end ${CANOPY_WITH_OPENCV}, tools ${CANOPY_BUILD_TOOLS}, unit tests only "
               "${CANOPY_UNIT_TESTS_ONLY}, Werror ${CANOPY_WERROR}, sanitizers '${CANOPY_SANITIZE}', "
               "fuzzers ${CANOPY_BUILD_FUZZERS}, data ${CANOPY_DATA_DIR}")
