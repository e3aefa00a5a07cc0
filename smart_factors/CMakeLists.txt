# canopy::smart_factors: rectified stereo camera, triangulation, smart stereo factors
# (issue 6). Depends on canopy::core only.
add_library(canopy_smart_factors
  stereo_camera.cc
  triangulation.cc
  smart_stereo_factor.cc
)
add_library(canopy::smart_factors ALIAS canopy_smart_factors)
set_target_properties(canopy_smart_factors PROPERTIES EXPORT_NAME smart_factors)
target_include_directories(canopy_smart_factors PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/canopy>)
target_link_libraries(canopy_smart_factors PUBLIC canopy::core PRIVATE canopy_warnings)
