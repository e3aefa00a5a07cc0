add_executable(canopy_bench_batch bench_batch.cc)
target_link_libraries(canopy_bench_batch PRIVATE canopy::core canopy::datasets canopy_warnings)
target_compile_definitions(canopy_bench_batch PRIVATE CANOPY_DATA_DIR="${CANOPY_DATA_DIR}")
