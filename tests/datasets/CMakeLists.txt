canopy_add_test(canopy_test_g2o_reader SOURCES g2o_reader_test.cc LABELS datasets core unit
                LIBS canopy::datasets)
canopy_add_test(canopy_test_pose_graph_realdata SOURCES pose_graph_realdata_test.cc
                LABELS core datasets realdata LIBS canopy::datasets)
canopy_add_test(canopy_test_simulator
                SOURCES simulator_test.cc spline_trajectory_test.cc simulator_config_test.cc
                LABELS datasets unit LIBS canopy::datasets)
if(TARGET canopy_test_simulator)  # not built when the labels leave it out
  target_compile_definitions(canopy_test_simulator PRIVATE
                             CANOPY_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()
canopy_add_test(canopy_test_simulator_recorded SOURCES simulator_recorded_test.cc
                LABELS datasets unit LIBS canopy::datasets)
canopy_add_test(canopy_test_euroc_io SOURCES euroc_io_test.cc LABELS datasets unit
                LIBS canopy::datasets)
canopy_add_test(canopy_test_bad_inputs SOURCES bad_inputs_test.cc LABELS datasets faults unit
                LIBS canopy::datasets)
canopy_add_test(canopy_test_parser_limits SOURCES parser_limits_test.cc LABELS datasets core unit
                LIBS canopy::datasets)
canopy_add_test(canopy_test_euroc_realdata SOURCES euroc_realdata_test.cc
                LABELS datasets realdata LIBS canopy::datasets)
canopy_add_test(canopy_test_simulator_realdata SOURCES simulator_realdata_test.cc
                LABELS datasets realdata LIBS canopy::datasets)
canopy_add_test(canopy_test_room_renderer SOURCES room_renderer_test.cc LABELS datasets unit
                LIBS canopy::datasets)
