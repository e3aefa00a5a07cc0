# canopy::vio: IMU preintegration and factors (issue 5), the back end (issue 8). The library
# is what a front end links: it must not depend on canopy::datasets (the tools may).
add_library(canopy_vio
  imu/imu_params.cc
  imu/preintegration.cc
  imu/combined_imu_factor.cc
  imu/imu_factor.cc
)
add_library(canopy::vio ALIAS canopy_vio)
set_target_properties(canopy_vio PROPERTIES EXPORT_NAME vio)
target_compile_features(canopy_vio PUBLIC cxx_std_17)
target_include_directories(canopy_vio PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/canopy>)
target_link_libraries(canopy_vio PUBLIC canopy::core canopy::smart_factors PRIVATE canopy_warnings)
