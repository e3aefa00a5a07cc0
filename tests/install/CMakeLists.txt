# Installs the build tree into a scratch prefix, then configures, builds and runs a tiny
# consumer project that uses find_package(canopy) against that prefix.
if(CMAKE_CROSSCOMPILING)
  return()
endif()
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND}
                 -DCANOPY_BINARY_DIR=${PROJECT_BINARY_DIR}
                 -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumer
                 -DGENERATOR=${CMAKE_GENERATOR}
                 -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)
set_tests_properties(install_consumer PROPERTIES LABELS "core;install" TIMEOUT 600)
