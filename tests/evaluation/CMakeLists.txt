canopy_add_test(canopy_test_eval_trajectory_io SOURCES trajectory_io_test.cc
                LABELS datasets unit LIBS canopy::datasets)
canopy_add_test(canopy_test_eval_alignment SOURCES alignment_test.cc
                LABELS datasets unit LIBS canopy::datasets)
canopy_add_test(canopy_test_eval_metrics SOURCES trajectory_metrics_test.cc
                LABELS datasets unit LIBS canopy::datasets)
canopy_add_test(canopy_test_eval_realdata SOURCES evaluation_realdata_test.cc
                LABELS datasets realdata LIBS canopy::datasets)
if(NOT CMAKE_CROSSCOMPILING AND CANOPY_BUILD_TOOLS)
  # Runs the tool itself (a host executable: not under an emulator).
  canopy_add_test(canopy_test_evaluate_cli SOURCES evaluate_cli_test.cc
                  LABELS datasets unit LIBS canopy::datasets)
  target_compile_definitions(canopy_test_evaluate_cli PRIVATE
                             CANOPY_EVALUATE_BIN="$<TARGET_FILE:canopy_evaluate>")
  add_dependencies(canopy_test_evaluate_cli canopy_evaluate)
endif()
