# Tests of the IMU preintegration and factors of canopy::vio (issue 5). `unit` tests run in
# well under a few seconds natively; `realdata` ones read ../shared/data and skip without it.
canopy_add_test(canopy_test_imu_preintegration SOURCES preintegration_test.cc
                LABELS imu unit LIBS canopy::vio)
canopy_add_test(canopy_test_imu_montecarlo SOURCES preintegration_montecarlo_test.cc
                LABELS imu LIBS canopy::vio)
canopy_add_test(canopy_test_imu_factors SOURCES imu_factors_test.cc
                LABELS imu unit LIBS canopy::vio)
canopy_add_test(canopy_test_imu_params SOURCES imu_params_test.cc
                LABELS imu unit LIBS canopy::vio)
canopy_add_test(canopy_test_imu_realdata SOURCES imu_realdata_test.cc
                LABELS imu realdata LIBS canopy::vio)

# integrate() and the factors' evaluate()/linearize() must not allocate: the IMU sources are
# compiled into this test with EIGEN_RUNTIME_NO_MALLOC, so any Eigen heap allocation in them
# aborts while the test forbids it (core's own .cc files are not instrumented).
canopy_add_test(canopy_test_imu_no_malloc
                SOURCES imu_no_malloc_test.cc
                        ${PROJECT_SOURCE_DIR}/vio/imu/imu_params.cc
                        ${PROJECT_SOURCE_DIR}/vio/imu/preintegration.cc
                        ${PROJECT_SOURCE_DIR}/vio/imu/combined_imu_factor.cc
                        ${PROJECT_SOURCE_DIR}/vio/imu/imu_factor.cc
                LABELS imu unit NO_PCH)
if(TARGET canopy_test_imu_no_malloc)  # not built when the labels leave it out
  target_compile_definitions(canopy_test_imu_no_malloc PRIVATE EIGEN_RUNTIME_NO_MALLOC)
endif()
# Eigen checks the flag with eigen_assert, which NDEBUG (Release) compiles out.
if(TARGET canopy_test_imu_no_malloc)  # not built when the labels leave it out
  target_compile_options(canopy_test_imu_no_malloc PRIVATE -UNDEBUG)
endif()

# IMU-only fixed-lag smoothing (needs core/smoother's FixedLagSmoother).
canopy_add_test(canopy_test_imu_smoother SOURCES imu_smoother_test.cc
                LABELS imu smoother unit LIBS canopy::vio TIMEOUT 600)
