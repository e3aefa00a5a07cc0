# Bayes tree and iSAM2 tests (canopy_add_test is defined in tests/CMakeLists.txt).
canopy_add_test(canopy_test_symbolic_elimination SOURCES symbolic_elimination_test.cc
                LABELS isam2 unit)
canopy_add_test(canopy_test_clique_elimination SOURCES clique_elimination_test.cc
                LABELS isam2 unit)
canopy_add_test(canopy_test_isam2_linear SOURCES isam2_linear_test.cc LABELS isam2 unit)
canopy_add_test(canopy_test_isam2_linear_large SOURCES isam2_linear_large_test.cc LABELS isam2)
canopy_add_test(canopy_test_isam2_nonlinear SOURCES isam2_nonlinear_test.cc LABELS isam2 unit
                LIBS canopy::datasets)
canopy_add_test(canopy_test_isam2_nonlinear_realdata SOURCES isam2_nonlinear_realdata_test.cc
                LABELS isam2 realdata LIBS canopy::datasets)
canopy_add_test(canopy_test_isam2_behaviour SOURCES isam2_behaviour_test.cc LABELS isam2 unit
                LIBS canopy::datasets)
canopy_add_test(canopy_test_isam2_dogleg SOURCES isam2_dogleg_test.cc LABELS isam2 unit
                LIBS canopy::datasets)
canopy_add_test(canopy_test_isam2_threads SOURCES isam2_threads_test.cc LABELS isam2 unit
                LIBS canopy::datasets)
