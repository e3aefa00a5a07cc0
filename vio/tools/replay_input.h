// The inputs of the replay (vio/tools/replay.h): where its tracks come from, and its IMU
// samples and stereo frames in time order, streamed from the files or read into memory first.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "datasets/euroc/euroc_reader.h"
#include "vio/backend/backend.h"

namespace canopy::vio {

// The folder holding the tracks to replay (data.csv, sensor.yaml). That is the dataset's
// mav0/tracks0, unless the dataset has cam0 and cam1 but no tracks0: then the stereo front end
// runs first, as the separate program `tracker` (empty: canopy_track, found by findProgram of
// vio/tools/subprocess.h), so that the replay itself does not load OpenCV:
//   <tracker> --dataset <dataset> --output <out_dir>/tracks0
// and that output folder is returned. The tracks go into the replay's output folder, never
// into the dataset's folders. Errors: an empty out_dir (kInvalidArgument); no tracker
// (kNotFound, saying to run canopy_track first); a tracker that fails (its command line and
// exit status).
Expected<std::string> resolveTracksDir(const datasets::EurocSequence& seq,
                                       const std::string& dataset, const std::string& out_dir,
                                       const std::string& tracker);

// imu0's samples and the frames of a tracks folder, in the back end's types.
class ReplayInput {
 public:
  // Opens imu0/data.csv and <tracks_dir>/data.csv. With `preload` both are read completely
  // now (and their errors returned now), so that next*() do no file I/O; otherwise they are
  // streamed, one line in memory at a time.
  static Expected<ReplayInput> open(const datasets::EurocSequence& seq,
                                    const std::string& tracks_dir, bool preload);

  // The next IMU sample: true, or false after the last one. Errors name file and line.
  Expected<bool> nextImu(ImuSample* sample);
  // The next frame, valid until the next call; nullptr after the last one.
  Expected<const StereoFrame*> nextFrame();

  const std::string& imuPath() const { return imu_path_; }
  const std::string& tracksPath() const { return tracks_path_; }

 private:
  ReplayInput(datasets::ImuCsvReader imu, datasets::TracksCsvReader tracks);
  Expected<bool> readImu(ImuSample* sample);
  Expected<bool> readFrame();  // into frame_
  Status preload();

  std::string imu_path_, tracks_path_;
  std::optional<datasets::ImuCsvReader> imu_reader_;
  std::optional<datasets::TracksCsvReader> tracks_reader_;
  datasets::StereoFrame file_frame_;  // the reader's frame, converted into frame_
  StereoFrame frame_;
  bool preloaded_ = false;
  std::vector<ImuSample> imu_;
  std::vector<StereoFrame> frames_;
  std::size_t next_imu_ = 0, next_frame_ = 0;
};

}  // namespace canopy::vio
