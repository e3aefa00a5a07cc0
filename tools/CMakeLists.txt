add_executable(canopy_demo demo.cc)
target_link_libraries(canopy_demo PRIVATE canopy::core canopy::datasets canopy_warnings)
install(TARGETS canopy_demo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
