# canopy_demo: simulate a sequence from a built-in trajectory and replay it through the VIO back
# end (vio/tools/replay.h). `./toolchains/canopy demo` runs it.
add_executable(canopy_demo demo.cc)
target_link_libraries(canopy_demo PRIVATE canopy_vio_replay canopy::datasets canopy_warnings)
install(TARGETS canopy_demo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
