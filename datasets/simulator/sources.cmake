list(APPEND CANOPY_DATASETS_SOURCES
  simulator/spline_trajectory.cc
  simulator/procedural_trajectory.cc
  simulator/simulator_config.cc
  simulator/simulator.cc
  simulator/simulation_writer.cc
)
