// A stamped trajectory (body poses T_w_b with int64 nanosecond timestamps) and its text
// formats, as read and written by trajectory evaluation and by the back end's output.
//
// Formats (blank lines and lines starting with '#' are skipped; '\r' line ends are accepted):
//   - EuRoC csv, comma separated: `t, px, py, pz, qw, qx, qy, qz [, more columns]`. This is
//     the ASL `state_groundtruth_estimate0/data.csv` layout (17 columns, velocity and biases
//     after the pose: they are ignored) and the estimate csv Canopy writes (8 columns).
//     Note the quaternion order w, x, y, z.
//   - TUM text, whitespace separated: `t tx ty tz qx qy qz qw [more columns]`, quaternion
//     x, y, z, w (the OpenVINS / rpg_trajectory_evaluation / evo convention; extra columns
//     such as OpenVINS's covariance columns are ignored).
// A first row whose first field starts with a letter is taken as a header without '#'.
// Both quaternions are Hamilton, body-to-world (q_w_b); they are normalized on reading.
//
// Time unit: a timestamp with a decimal point or an exponent is in seconds. When every
// timestamp of a file is a plain integer, the file is in nanoseconds if the median step
// between poses is at least 1000 (no trajectory has poses 1000 s apart), in seconds
// otherwise (a single-pose file: nanoseconds from 1e12 up). ReadOptions can force a unit.
// Decimal seconds are converted to nanoseconds exactly (no rounding through a double) when
// they are written as plain decimals, e.g. `1403636579.763555527`.
//
// Errors name the file and line: a row with too few or non-numeric fields, a zero or
// non-finite quaternion, a timestamp that is not after the previous one, a missing file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "core/common/status.h"
#include "core/manifold/pose3.h"

namespace canopy::eval {

// Poses T_w_b (p_w = T_w_b · p_b) at strictly increasing times.
struct Trajectory {
  std::vector<std::int64_t> t_ns;
  std::vector<Pose3> T_w_b;

  std::size_t size() const { return t_ns.size(); }
  bool empty() const { return t_ns.empty(); }
  void add(std::int64_t t, const Pose3& pose) {
    t_ns.push_back(t);
    T_w_b.push_back(pose);
  }
};

enum class TrajectoryFormat { kAuto, kEurocCsv, kTum };
enum class TimeUnit { kAuto, kSeconds, kNanoseconds };

const char* toString(TrajectoryFormat format);

struct ReadOptions {
  TrajectoryFormat format = TrajectoryFormat::kAuto;  // kAuto: csv when the first row has ','
  TimeUnit time_unit = TimeUnit::kAuto;
  // Some estimators write a pose twice with the same stamp (evo's V102.txt has one), and the
  // TUM RGB-D ground truth repeats stamps: by default such a row is dropped (the first is
  // kept, as evo does) and counted in ReadInfo, for the caller to warn; false makes it an
  // error. A timestamp going backwards is always an error.
  bool drop_duplicate_timestamps = true;
};

// What a read found, besides the poses (for logs and the evaluation summary).
struct ReadInfo {
  TrajectoryFormat format = TrajectoryFormat::kAuto;
  TimeUnit time_unit = TimeUnit::kAuto;
  std::size_t dropped_duplicates = 0;
  int first_duplicate_line = 0;  // the line of the first dropped row (0: none)
};

Expected<Trajectory> readTrajectory(const std::string& path, const ReadOptions& options = {},
                                    ReadInfo* info = nullptr);
// `name` is used in error messages in place of a file name.
Expected<Trajectory> parseTrajectory(std::istream& in, const std::string& name,
                                     const ReadOptions& options = {}, ReadInfo* info = nullptr);

// Streams poses to a file as they come (the back end's output trajectory). TUM rows are
// `seconds.nanoseconds tx ty tz qx qy qz qw`, csv rows `ns,px,py,pz,qw,qx,qy,qz`, each file
// with a '#' header line. Positions and quaternion components have 9 decimals; the
// quaternion is written with w >= 0.
class TrajectoryWriter {
 public:
  static Expected<TrajectoryWriter> open(const std::string& path, TrajectoryFormat format);
  // Formats one row (no header) into `out`: the same text the writer puts in a file.
  static void formatRow(TrajectoryFormat format, std::int64_t t_ns, const Pose3& T_w_b,
                        std::ostream& out);
  static const char* header(TrajectoryFormat format);

  void write(std::int64_t t_ns, const Pose3& T_w_b);
  // Flushes and closes; reports a failed write (disk full, ...).
  Status close();

 private:
  TrajectoryWriter(std::ofstream out, std::string path, TrajectoryFormat format)
      : out_(std::move(out)), path_(std::move(path)), format_(format) {}
  std::ofstream out_;
  std::string path_;
  TrajectoryFormat format_;
};

// Whole-trajectory writers (format kEurocCsv or kTum).
Status writeTrajectory(const Trajectory& trajectory, const std::string& path,
                       TrajectoryFormat format);
void writeTrajectory(const Trajectory& trajectory, TrajectoryFormat format, std::ostream& out);

namespace detail {
// Decimal seconds ("1403636579.763555527", "-0.5", "1.4e9") to nanoseconds; false when the
// text is not a finite number or out of the int64 range. Plain decimals convert exactly
// (rounded half up at the 10th fractional digit).
bool parseSecondsToNs(const char* begin, const char* end, std::int64_t* t_ns);
}  // namespace detail

}  // namespace canopy::eval
