add_executable(canopy_simulate ${CMAKE_CURRENT_SOURCE_DIR}/simulator/simulate_main.cc)
target_link_libraries(canopy_simulate PRIVATE canopy::datasets canopy_warnings)
# --render writes PNGs through OpenCV's imgcodecs (found by the top-level CMakeLists.txt when
# CANOPY_WITH_OPENCV is on); without it the option fails with a clear message.
if(CANOPY_WITH_OPENCV)
  target_link_libraries(canopy_simulate PRIVATE opencv_core opencv_imgcodecs)
  target_compile_definitions(canopy_simulate PRIVATE CANOPY_SIMULATE_PNG)
endif()
install(TARGETS canopy_simulate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
