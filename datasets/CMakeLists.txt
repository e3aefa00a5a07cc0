set(CANOPY_DATASETS_SOURCES
  g2o/g2o_reader.cc
  synthetic/sphere_pose_graph.cc
  synthetic/lattice_pose_graph.cc
  synthetic/vio_window_stream.cc
)
# Each part lists its own sources (list(APPEND CANOPY_DATASETS_SOURCES ...)) in sources.cmake.
foreach(part euroc simulator evaluation)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/sources.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${part}/sources.cmake)
  endif()
endforeach()
add_library(canopy_datasets ${CANOPY_DATASETS_SOURCES})
add_library(canopy::datasets ALIAS canopy_datasets)
set_target_properties(canopy_datasets PROPERTIES EXPORT_NAME datasets)
target_include_directories(canopy_datasets PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/canopy>)
target_link_libraries(canopy_datasets PUBLIC canopy::core PRIVATE canopy_warnings)

# Command-line tools of the parts (canopy_simulate, canopy_evaluate), after the library.
foreach(part euroc simulator evaluation)
  if(NOT CANOPY_BUILD_TOOLS)
    break()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/tools.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${part}/tools.cmake)
  endif()
endforeach()
