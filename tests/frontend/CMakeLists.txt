# Stereo front end (issue 9). Built only with CANOPY_WITH_OPENCV; nothing here is `unit`: the
# ARM cross builds that run the unit tests under qemu have no OpenCV.
canopy_add_test(canopy_test_frontend
                SOURCES rectification_test.cc tracker_test.cc
                LABELS frontend LIBS canopy::frontend canopy::smart_factors)
canopy_add_test(canopy_test_frontend_realdata
                SOURCES frontend_realdata_test.cc
                LABELS frontend realdata LIBS canopy::frontend canopy::smart_factors
                TIMEOUT 600)
# Front end + back end on the real clip, through the replay of vio/tools (when it is built).
if(TARGET canopy_vio_replay)
  canopy_add_test(canopy_test_frontend_pipeline
                  SOURCES pipeline_realdata_test.cc
                  LABELS frontend realdata e2e LIBS canopy::frontend canopy_vio_replay
                  TIMEOUT 600)
endif()
# Front end + back end on 60 s of rendered simulated images (in memory), against the back end on
# the simulator's exact tracks.
canopy_add_test(canopy_test_frontend_rendered_pipeline
                SOURCES rendered_pipeline_test.cc
                LABELS frontend e2e LIBS canopy::frontend canopy::vio canopy::datasets
                TIMEOUT 300)
