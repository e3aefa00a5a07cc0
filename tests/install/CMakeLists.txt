# Installs the build tree into a scratch prefix, then configures, builds and runs a project
# that uses find_package(canopy) against that prefix: the tiny consumer below, and the
# front-end example (examples/stereo_inertial_app) on the real EuRoC clip.
if(CMAKE_CROSSCOMPILING)
  return()
endif()
function(canopy_add_install_test name source_dir executable labels)
  add_test(NAME ${name}
           COMMAND ${CMAKE_COMMAND}
                   -DCANOPY_BINARY_DIR=${PROJECT_BINARY_DIR}
                   -DCONSUMER_SOURCE_DIR=${source_dir}
                   -DCONSUMER_EXECUTABLE=${executable}
                   "-DCONSUMER_ARGS=${ARGN}"
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/${name}
                   -DGENERATOR=${CMAKE_GENERATOR}
                   -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)
  set_tests_properties(${name} PROPERTIES LABELS "${labels}" TIMEOUT 900)
endfunction()

canopy_add_install_test(install_consumer ${CMAKE_CURRENT_SOURCE_DIR}/consumer canopy_consumer
                        "core;install")
set(_clip ${CANOPY_DATA_DIR}/kimera_micro_euroc)
set(_clip_state ${CANOPY_DATA_DIR}/openvins_euroc_mav/V1_01_easy.csv)
if(TARGET canopy_frontend AND EXISTS ${_clip}/mav0 AND EXISTS ${_clip_state})
  canopy_add_install_test(example_stereo_inertial_app
                          ${PROJECT_SOURCE_DIR}/examples/stereo_inertial_app stereo_inertial_app
                          "frontend;vio;e2e;realdata;install" ${_clip} --init ${_clip_state}
                          --config ${PROJECT_SOURCE_DIR}/config/backend/euroc_real.yaml)
  # Started from the ground truth at the first image, the 4.7 s clip gives a keyframe per
  # 0.2 s and the IMU-rate state between them.
  set_tests_properties(example_stereo_inertial_app PROPERTIES PASS_REGULAR_EXPRESSION
      "keyframes (1[0-9]|[2-9][0-9]), imu-rate states [1-9][0-9][0-9]+, frames dropped 0, refused 0")
endif()
