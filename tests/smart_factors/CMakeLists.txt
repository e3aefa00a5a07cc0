# Tests of canopy::smart_factors (issue 6): label smart_factors, plus unit (seconds
# natively) or realdata (reads CANOPY_DATA_DIR, skips when absent).
canopy_add_test(canopy_test_stereo_camera SOURCES stereo_camera_test.cc
                LABELS smart_factors unit LIBS canopy::smart_factors)
canopy_add_test(canopy_test_triangulation SOURCES triangulation_test.cc
                LABELS smart_factors unit LIBS canopy::smart_factors)
canopy_add_test(canopy_test_smart_stereo_factor SOURCES smart_stereo_factor_test.cc
                LABELS smart_factors unit LIBS canopy::smart_factors)
canopy_add_test(canopy_test_smart_factor_alloc SOURCES smart_factor_alloc_test.cc
                LABELS smart_factors unit LIBS canopy::smart_factors canopy_allocation_counter)
canopy_add_test(canopy_test_stereo_projection_factor SOURCES stereo_projection_factor_test.cc
                LABELS smart_factors unit LIBS canopy::smart_factors)
canopy_add_test(canopy_test_freeze SOURCES freeze_test.cc
                LABELS smart_factors unit LIBS canopy::smart_factors)
canopy_add_test(canopy_test_smart_factors_realdata SOURCES smart_factors_realdata_test.cc
                LABELS smart_factors realdata LIBS canopy::smart_factors TIMEOUT 600)
# Needs the fixed-lag smoother (core/smoother); built last.
canopy_add_test(canopy_test_smart_factors_smoother SOURCES smart_factors_smoother_test.cc
                LABELS smart_factors unit LIBS canopy::smart_factors)
