# Stereo front end (issue 9). Built only with CANOPY_WITH_OPENCV; nothing here is `unit`: the
# ARM cross builds that run the unit tests under qemu have no OpenCV.
canopy_add_test(canopy_test_frontend
                SOURCES rectification_test.cc tracker_test.cc
                LABELS frontend LIBS canopy::frontend canopy::smart_factors)
canopy_add_test(canopy_test_frontend_realdata
                SOURCES frontend_realdata_test.cc
                LABELS frontend realdata LIBS canopy::frontend canopy::smart_factors
                TIMEOUT 600)
# Front end + back end on the real clip, through the replay of vio/tools, which runs the
# canopy_track program (when both are built).
if(TARGET canopy_vio_replay AND TARGET canopy_track)
  canopy_add_test(canopy_test_frontend_pipeline
                  SOURCES pipeline_realdata_test.cc
                  LABELS frontend realdata e2e LIBS canopy_vio_replay
                  TIMEOUT 600)
  if(TARGET canopy_test_frontend_pipeline)  # not built when the labels leave it out
    add_dependencies(canopy_test_frontend_pipeline canopy_track)
    target_compile_definitions(canopy_test_frontend_pipeline PRIVATE
      CANOPY_TRACK_PROGRAM="$<TARGET_FILE:canopy_track>")
  endif()
endif()
# Front end + back end on 60 s of rendered simulated images (in memory), against the back end on
# the simulator's exact tracks.
canopy_add_test(canopy_test_frontend_rendered_pipeline
                SOURCES rendered_pipeline_test.cc
                LABELS frontend e2e LIBS canopy::frontend canopy::vio canopy::datasets
                TIMEOUT 300)
