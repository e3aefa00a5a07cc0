# canopy::frontend (issue 9): the OpenCV stereo front end that turns rectified EuRoC stereo
# images into `mav0/tracks0/` feature tracks, and the canopy_track tool.
add_library(canopy_frontend
  rectification.cc
  feature_tracker.cc
  stereo_matcher.cc
  frontend.cc
  euroc_tracking.cc
)
add_library(canopy::frontend ALIAS canopy_frontend)
set_target_properties(canopy_frontend PROPERTIES EXPORT_NAME frontend)
target_compile_features(canopy_frontend PUBLIC cxx_std_17)
target_include_directories(canopy_frontend PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/canopy>)
target_link_libraries(canopy_frontend PUBLIC canopy::datasets ${OpenCV_LIBS}
                      PRIVATE canopy_warnings)

if(CANOPY_BUILD_TOOLS)
  add_executable(canopy_track track_main.cc)
  target_link_libraries(canopy_track PRIVATE canopy::frontend canopy_warnings)
  install(TARGETS canopy_track RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
