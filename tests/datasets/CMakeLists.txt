canopy_add_test(canopy_test_g2o_reader SOURCES g2o_reader_test.cc LABELS datasets core unit
                LIBS canopy::datasets)
canopy_add_test(canopy_test_pose_graph_realdata SOURCES pose_graph_realdata_test.cc
                LABELS core datasets realdata LIBS canopy::datasets)
