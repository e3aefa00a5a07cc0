# vio: the back end (unit: short in-memory simulations), the replay and robustness runs (e2e),
# and the runs on /work/shared/data (e2e realdata).
canopy_add_test(vio_backend_params_test SOURCES backend_params_test.cc LABELS vio unit
                LIBS canopy::vio TIMEOUT 60)
if(TARGET vio_backend_params_test)  # not built when the labels leave it out
  target_compile_definitions(vio_backend_params_test PRIVATE
    CANOPY_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endif()
canopy_add_test(vio_backend_test SOURCES backend_test.cc LABELS vio unit
                LIBS canopy::vio canopy::datasets TIMEOUT 120)
canopy_add_test(vio_e2e_test SOURCES e2e_test.cc LABELS vio e2e
                LIBS canopy_vio_replay canopy::datasets TIMEOUT 300)
# The replay's inputs: tracking by a separate program (a stand-in script here), preloading,
# the hooks; and the subprocess helpers it uses.
canopy_add_test(vio_replay_test SOURCES replay_tracking_test.cc subprocess_test.cc
                LABELS vio e2e LIBS canopy_vio_replay canopy::datasets TIMEOUT 300)
canopy_add_test(vio_e2e_realdata_test SOURCES e2e_realdata_test.cc LABELS vio e2e realdata
                LIBS canopy_vio_replay canopy::datasets TIMEOUT 300)
# Inputs that are wrong but look fine (issue 15, section 3): the back end's observation checks,
# the tools' command lines and files, and the real clip without ground truth.
canopy_add_test(vio_bad_inputs_test SOURCES bad_inputs_test.cc LABELS vio faults unit
                LIBS canopy::vio TIMEOUT 60)
