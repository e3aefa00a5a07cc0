# canopy_evaluate: ATE / RPE of an estimated trajectory against ground truth, JSON on stdout.
add_executable(canopy_evaluate evaluation/canopy_evaluate.cc)
target_link_libraries(canopy_evaluate PRIVATE canopy::datasets canopy_warnings)
install(TARGETS canopy_evaluate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
