// Runs the stereo front end over a EuRoC folder and writes `mav0/tracks0/` (data.csv and
// sensor.yaml, DESIGN.md "File formats"): what `canopy_track --dataset DIR` does.
//
// Frames are the cam0 entries. Each is paired with the cam1 entry of the same timestamp (within
// `pairing_tolerance_ns`). Bad input is reported, and the run goes on where it can:
//   - a cam0 image that is missing or unreadable (or of the wrong size): the frame is skipped
//     (no row in data.csv) and tracking resumes at the next readable frame;
//   - a cam1 image that is missing, unreadable, of the wrong size, or no cam1 entry at that
//     timestamp: the frame is tracked mono-only (NaN right pixels);
//   - cam1 entries with no cam0 entry are ignored.
// Each such event is one warning naming the file or the timestamp. Errors that stop the run:
// a sensor.yaml that is missing or lacks a field, calibration that cannot be rectified, a
// data.csv that is missing or malformed, an output that cannot be written.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "vio/frontend/frontend.h"

namespace canopy::frontend {

struct TrackingRunOptions {
  FrontendParams frontend;
  // Where data.csv and sensor.yaml go; empty: <mav0>/tracks0. Inside an input folder (cam0,
  // cam1, imu0, state_groundtruth_estimate0) it is refused (kInvalidArgument).
  std::string output_dir;
  std::int64_t pairing_tolerance_ns = 100000;  // 0.1 ms
  int max_frames = -1;                         // < 0: all cam0 entries
};

struct TrackingRunSummary {
  std::string output_dir;
  int cam0_entries = 0;
  int frames_written = 0;
  int stereo_frames = 0;  // written with a right image
  int mono_frames = 0;    // written without one
  int skipped_frames = 0;
  int cam1_unpaired = 0;          // cam1 entries with no cam0 entry
  std::int64_t tracks = 0;        // distinct track ids
  std::int64_t observations = 0;  // rows written (empty-frame rows excluded)
  std::int64_t stereo_observations = 0;
  // Per-frame means over the written frames [ms].
  FrontendTimings mean_timings;
  std::vector<std::string> warnings;
};

// Called after each cam0 entry with (entries done, cam0 entries in total).
using ProgressCallback = std::function<void(int, int)>;

Expected<TrackingRunSummary> runEurocTracking(const std::string& dataset,
                                              const TrackingRunOptions& options,
                                              const ProgressCallback& progress = nullptr);

}  // namespace canopy::frontend
