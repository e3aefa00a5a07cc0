# marginalizeLeaves, LinearizedFactor and the fixed-lag smoother (issue 4).
canopy_add_test(canopy_test_linearized_factor SOURCES linearized_factor_test.cc
                LABELS core smoother unit)
canopy_add_test(canopy_test_marginalize_leaves SOURCES marginalize_leaves_test.cc
                LABELS isam2 smoother unit)
canopy_add_test(canopy_test_fixed_lag_linear SOURCES fixed_lag_linear_test.cc
                LABELS smoother unit)
canopy_add_test(canopy_test_fixed_lag_long SOURCES fixed_lag_long_test.cc LABELS smoother)
canopy_add_test(canopy_test_fixed_lag_cases SOURCES fixed_lag_cases_test.cc LABELS smoother unit)
canopy_add_test(canopy_test_fixed_lag_nonlinear SOURCES fixed_lag_nonlinear_test.cc
                LABELS smoother unit LIBS canopy::datasets)
# First-estimate Jacobians and the three marginal linearizations (issue 16, section 2).
canopy_add_test(canopy_test_fixed_lag_fej SOURCES fixed_lag_fej_test.cc
                LABELS smoother unit LIBS canopy::datasets)
canopy_add_test(canopy_test_fixed_lag_memory SOURCES fixed_lag_memory_test.cc LABELS smoother
                LIBS canopy::datasets TIMEOUT 900)
canopy_add_test(canopy_test_fixed_lag_locality SOURCES fixed_lag_locality_test.cc
                LABELS smoother unit)
canopy_add_test(canopy_test_fixed_lag_transaction SOURCES fixed_lag_transaction_test.cc
                LABELS smoother isam2 faults unit)
canopy_add_test(canopy_test_fixed_lag_alloc SOURCES fixed_lag_alloc_test.cc
                LABELS smoother unit LIBS canopy_allocation_counter)
canopy_add_test(canopy_test_fixed_lag_fuzz SOURCES fixed_lag_fuzz_test.cc LABELS smoother faults)
# The same fuzz at benchmark length (100 000 updates by default), one JSON line; in bin/ with
# the other benchmarks.
if(CANOPY_BUILD_BENCHMARKS)
  add_executable(canopy_bench_fuzz_smoother ${PROJECT_SOURCE_DIR}/bench/bench_fuzz_smoother.cc)
  target_link_libraries(canopy_bench_fuzz_smoother PRIVATE canopy::core GTest::gtest canopy_warnings)
endif()
