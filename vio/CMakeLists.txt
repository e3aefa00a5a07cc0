# canopy::vio: IMU preintegration and factors (issue 5), the back end (issue 8). The library
# is what a front end links: it must not depend on canopy::datasets (the tools may).
add_library(canopy_vio
  imu/imu_params.cc
  imu/preintegration.cc
  imu/combined_imu_factor.cc
  imu/imu_factor.cc
  backend/backend_params.cc
  backend/backend.cc
  backend/imu_rate.cc
  backend/keyframe_policy.cc
  backend/pipeline.cc
)
add_library(canopy::vio ALIAS canopy_vio)
set_target_properties(canopy_vio PROPERTIES EXPORT_NAME vio)
target_compile_features(canopy_vio PUBLIC cxx_std_17)
target_include_directories(canopy_vio PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/canopy>)
target_link_libraries(canopy_vio PUBLIC canopy::core canopy::smart_factors PRIVATE canopy_warnings)

# The OpenCV stereo front end (issue 9): its own target, canopy::frontend.
if(CANOPY_WITH_OPENCV)
  add_subdirectory(frontend)
endif()

# Replay of EuRoC-layout data (IMU + mav0/tracks0) through the back end. A dataset with images
# but no tracks0 is tracked first by running the canopy_track program: the replay does not link
# OpenCV (its shared libraries alone are about 50 MB of resident memory).
# Built only for what links it (the replay tool, the e2e tests): the unit-test-only builds
# (ARM, sanitizers) have no use for it.
if(TARGET canopy_datasets)
  add_library(canopy_vio_replay STATIC EXCLUDE_FROM_ALL
              tools/replay.cc tools/replay_input.cc tools/subprocess.cc tools/fault_scenarios.cc
              tools/imu_noise.cc)
  target_link_libraries(canopy_vio_replay PUBLIC canopy::vio canopy::datasets
                        PRIVATE canopy_warnings)
  if(CANOPY_BUILD_TOOLS)
    add_executable(canopy_euroc_replay tools/euroc_replay_main.cc)
    target_link_libraries(canopy_euroc_replay PRIVATE canopy_vio_replay canopy_warnings)
    install(TARGETS canopy_euroc_replay RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    # canopy_imu_noise: a recorded IMU's noise densities measured against its ground truth.
    add_executable(canopy_imu_noise tools/imu_noise_main.cc)
    target_link_libraries(canopy_imu_noise PRIVATE canopy_vio_replay canopy_warnings)
    install(TARGETS canopy_imu_noise RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endif()
