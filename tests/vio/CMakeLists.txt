# vio: the back end (unit: short in-memory simulations), the replay and robustness runs (e2e),
# and the runs on /work/shared/data (e2e realdata).
canopy_add_test(vio_backend_params_test SOURCES backend_params_test.cc LABELS vio unit
                LIBS canopy::vio TIMEOUT 60)
if(TARGET vio_backend_params_test)  # not built when the labels leave it out
  target_compile_definitions(vio_backend_params_test PRIVATE
    CANOPY_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()
# The keyframe rules (issue 17, section 3); counts allocations (tests/support/allocation_counter.h).
canopy_add_test(vio_keyframe_policy_test SOURCES keyframe_policy_test.cc LABELS vio unit
                LIBS canopy::vio canopy_allocation_counter TIMEOUT 60)
canopy_add_test(vio_backend_test SOURCES backend_test.cc LABELS vio unit
                LIBS canopy::vio canopy::datasets TIMEOUT 120)
# Recovery from a poor linearization point under first-estimate Jacobians (issue 16, section 2).
canopy_add_test(vio_fej_recovery_test SOURCES fej_recovery_test.cc LABELS vio e2e
                LIBS canopy::vio canopy::datasets TIMEOUT 300)
# Allocations per steady-state keyframe (tests/support/allocation_counter.h).
canopy_add_test(vio_backend_alloc_test SOURCES backend_alloc_test.cc LABELS vio unit
                LIBS canopy::vio canopy::datasets canopy_allocation_counter TIMEOUT 120)
# The back end's frame and output queues (vio/backend/ring_queue.h).
canopy_add_test(vio_ring_queue_test SOURCES ring_queue_test.cc LABELS vio unit
                LIBS canopy::vio canopy_allocation_counter)
canopy_add_test(vio_e2e_test SOURCES e2e_test.cc LABELS vio e2e
                LIBS canopy_vio_replay canopy::datasets TIMEOUT 300)
# Keyframe selection (issue 17, section 3): the adaptive policy against the fixed interval on
# sequences simulated along EuRoC ground truth (../shared/data).
canopy_add_test(vio_e2e_keyframes_test SOURCES e2e_keyframes_test.cc LABELS vio e2e realdata
                LIBS canopy::vio canopy::datasets TIMEOUT 300)
if(TARGET vio_e2e_keyframes_test)
  target_compile_definitions(vio_e2e_keyframes_test PRIVATE
    CANOPY_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()
# The replay's inputs: tracking by a separate program (a stand-in script here), preloading,
# the hooks; and the subprocess helpers it uses.
canopy_add_test(vio_replay_test SOURCES replay_tracking_test.cc subprocess_test.cc
                LABELS vio e2e LIBS canopy_vio_replay canopy::datasets TIMEOUT 300)
canopy_add_test(vio_e2e_realdata_test SOURCES e2e_realdata_test.cc LABELS vio e2e realdata
                LIBS canopy_vio_replay canopy::datasets TIMEOUT 300)
# A real IMU along real trajectories (issue 16, section 3): the recorded EuRoC IMU with stereo
# tracks simulated from the ground truth, fixed-lag against batch, NEES, biases.
canopy_add_test(vio_e2e_realimu_test SOURCES e2e_realimu_test.cc LABELS vio imu e2e realdata
                LIBS canopy_vio_replay canopy::datasets TIMEOUT 300)
if(TARGET vio_e2e_realimu_test)
  target_compile_definitions(vio_e2e_realimu_test PRIVATE
    CANOPY_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()
# The fixed-lag estimate against its causal twin, the same back end without marginalization
# (issue 16: what the window loses, apart from what only later measurements could add).
canopy_add_test(vio_e2e_causal_test SOURCES e2e_causal_test.cc LABELS vio e2e realdata
                LIBS canopy_vio_replay canopy::datasets TIMEOUT 300)
if(TARGET vio_e2e_causal_test)
  target_compile_definitions(vio_e2e_causal_test PRIVATE
    CANOPY_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()
# canopy_imu_noise's estimator on simulated IMUs of known noise.
canopy_add_test(vio_imu_noise_test SOURCES imu_noise_test.cc LABELS vio imu
                LIBS canopy_vio_replay canopy::datasets TIMEOUT 120)
# Fault injection: sensor faults a drone really has, on simulated sequences (issue 15).
canopy_add_test(vio_faults_test SOURCES faults_test.cc LABELS vio faults e2e
                LIBS canopy_vio_replay canopy::datasets TIMEOUT 600)
# Inputs that are wrong but look fine (issue 15, section 3): the back end's observation checks,
# the tools' command lines and files, and the real clip without ground truth.
canopy_add_test(vio_bad_inputs_test SOURCES bad_inputs_test.cc LABELS vio faults unit
                LIBS canopy::vio TIMEOUT 60)
if(NOT CMAKE_CROSSCOMPILING AND TARGET canopy_euroc_replay AND TARGET canopy_simulate AND
   TARGET canopy_demo)
  canopy_add_test(vio_tools_cli_test SOURCES tools_cli_test.cc LABELS vio faults TIMEOUT 300)
  if(TARGET vio_tools_cli_test)  # not built when the labels leave it out
    add_dependencies(vio_tools_cli_test canopy_euroc_replay canopy_simulate canopy_demo)
    target_compile_definitions(vio_tools_cli_test PRIVATE
      CANOPY_REPLAY_BIN="$<TARGET_FILE:canopy_euroc_replay>"
      CANOPY_SIMULATE_BIN="$<TARGET_FILE:canopy_simulate>"
      CANOPY_DEMO_BIN="$<TARGET_FILE:canopy_demo>")
  endif()
endif()
if(TARGET canopy_vio_replay AND TARGET canopy_track)
  canopy_add_test(vio_replay_inputs_realdata_test SOURCES replay_inputs_realdata_test.cc
                  LABELS vio realdata e2e LIBS canopy_vio_replay TIMEOUT 600)
  if(TARGET vio_replay_inputs_realdata_test)
    add_dependencies(vio_replay_inputs_realdata_test canopy_track)
    target_compile_definitions(vio_replay_inputs_realdata_test PRIVATE
      CANOPY_TRACK_PROGRAM="$<TARGET_FILE:canopy_track>")
  endif()
endif()
# The IMU-rate state (issue 17, section 2).
canopy_add_test(vio_imu_rate_test SOURCES imu_rate_test.cc LABELS vio imu unit
                LIBS canopy::vio canopy::datasets TIMEOUT 60)
# The threaded pipeline (issue 17, section 1); also the ThreadSanitizer test (README,
# "Threading").
canopy_add_test(vio_pipeline_test SOURCES pipeline_test.cc LABELS vio unit
                LIBS canopy::vio canopy::datasets TIMEOUT 300)
