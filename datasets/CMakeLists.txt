add_library(canopy_datasets
  g2o/g2o_reader.cc
  synthetic/sphere_pose_graph.cc
  synthetic/lattice_pose_graph.cc
)
add_library(canopy::datasets ALIAS canopy_datasets)
set_target_properties(canopy_datasets PROPERTIES EXPORT_NAME datasets)
target_include_directories(canopy_datasets PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/canopy>)
target_link_libraries(canopy_datasets PUBLIC canopy::core PRIVATE canopy_warnings)
