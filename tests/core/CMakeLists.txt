# Unit tests of canopy::core (STYLE.md §6). One executable per file, labelled `core` and
# `unit`; every test case is registered with ctest by canopy_add_test (tests/CMakeLists.txt).
# Each file runs in well under a second natively, so that the suite stays quick under qemu.

canopy_add_test(canopy_test_check         SOURCES check_test.cc         LABELS core unit)
canopy_add_test(canopy_test_thread_pool   SOURCES thread_pool_test.cc   LABELS core unit)
canopy_add_test(canopy_test_test_support  SOURCES test_support_test.cc  LABELS core unit)
canopy_add_test(canopy_test_rot3          SOURCES rot3_test.cc          LABELS core unit)
canopy_add_test(canopy_test_pose3         SOURCES pose3_test.cc         LABELS core unit)
canopy_add_test(canopy_test_nav_state     SOURCES nav_state_test.cc     LABELS core unit)
canopy_add_test(canopy_test_key_values    SOURCES key_values_test.cc    LABELS core unit)
canopy_add_test(canopy_test_noise_model   SOURCES noise_model_test.cc   LABELS core unit)
canopy_add_test(canopy_test_factor        SOURCES factor_test.cc        LABELS core unit)
canopy_add_test(canopy_test_factor_graph  SOURCES factor_graph_test.cc  LABELS core unit)
canopy_add_test(canopy_test_linear_factor SOURCES linear_factor_test.cc LABELS core unit)

canopy_add_test(canopy_test_ordering     SOURCES ordering_test.cc      LABELS core unit)
canopy_add_test(canopy_test_sparse_normal_equations SOURCES sparse_normal_equations_test.cc
                LABELS core unit)
canopy_add_test(canopy_test_batch_solver SOURCES batch_solver_test.cc  LABELS core unit
                LIBS canopy::datasets)
# Counts allocations (tests/support/allocation_counter.h).
canopy_add_test(canopy_test_batch_solver_alloc SOURCES batch_solver_alloc_test.cc
                LABELS core unit LIBS canopy::datasets canopy_allocation_counter)
# GrowMatrix and NodePool: the reused storage of steady-state updates (counts allocations).
canopy_add_test(canopy_test_reused_storage SOURCES reused_storage_test.cc
                LABELS core unit LIBS canopy_allocation_counter)
# NodePool bounded, as the back end's track map uses it (counts allocations).
canopy_add_test(canopy_test_node_pool SOURCES node_pool_test.cc LABELS core unit
                LIBS canopy_allocation_counter)
canopy_add_test(canopy_test_yaml SOURCES yaml_test.cc LABELS core unit realdata)
canopy_add_test(canopy_test_parse_number SOURCES parse_number_test.cc LABELS core unit)
