add_library(canopy_core
  common/check.cc
  common/parse_number.cc
  common/status.cc
  common/thread_pool.cc
  io/yaml.cc
  manifold/rot3.cc
  manifold/pose3.cc
  manifold/nav_state.cc
  graph/key.cc
  graph/values.cc
  graph/noise_model.cc
  graph/vector_factors.cc
  graph/factor.cc
  graph/factor_graph.cc
  graph/linearized_factor.cc
  linear/jacobian_factor.cc
  linear/hessian_factor.cc
  linear/schur_factor.cc
  linear/sparse_normal_equations.cc
  linear/sparse_cholesky.cc
  inference/ordering.cc
  batch/batch_solver.cc
  bayes_tree/symbolic_elimination.cc
  bayes_tree/clique_elimination.cc
  bayes_tree/bayes_tree.cc
  isam2/isam2.cc
  isam2/isam2_marginalize.cc
  isam2/isam2_state.cc
  isam2/dogleg.cc
  isam2/linearize_for.cc
  smoother/fixed_lag_smoother.cc
)
add_library(canopy::core ALIAS canopy_core)
set_target_properties(canopy_core PROPERTIES EXPORT_NAME core)
target_compile_features(canopy_core PUBLIC cxx_std_17)
target_include_directories(canopy_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/canopy>)
if(CANOPY_NATIVE_ARCH)  # see the top-level CMakeLists.txt
  target_compile_options(canopy_core PUBLIC -march=native)
endif()
find_package(Threads REQUIRED)  # the solver's thread pool (core/common/thread_pool.h)
target_link_libraries(canopy_core PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE SuiteSparse::CCOLAMD SuiteSparse::COLAMD SuiteSparse::CHOLMOD yaml-cpp canopy_warnings)
