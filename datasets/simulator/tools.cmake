add_executable(canopy_simulate ${CMAKE_CURRENT_SOURCE_DIR}/simulator/simulate_main.cc)
target_link_libraries(canopy_simulate PRIVATE canopy::datasets canopy_warnings)
install(TARGETS canopy_simulate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
