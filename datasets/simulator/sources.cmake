list(APPEND CANOPY_DATASETS_SOURCES
  simulator/spline_trajectory.cc
  simulator/procedural_trajectory.cc
  simulator/simulator_config.cc
  simulator/simulator.cc
  simulator/simulation_writer.cc
  simulator/room_renderer.cc
)
# The renderer's per-pixel loops vectorize only when square roots need no errno and selects
# between floats may be computed unconditionally (the renderer never reads errno or the
# floating-point exception flags).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/simulator/room_renderer.cc
                            PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
