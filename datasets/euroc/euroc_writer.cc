#include "datasets/euroc/euroc_writer.h"

#include <Eigen/Geometry>
#include <cmath>

namespace canopy::datasets {
namespace {

using detail::appendDouble;
using detail::appendInt;

Status checkIncreasing(const std::string& path, std::int64_t t_ns, std::int64_t* last,
                       bool* has_last) {
  if (*has_last && t_ns <= *last) {
    return Status(StatusCode::kInvalidArgument, path + ": timestamp " + std::to_string(t_ns) +
                                                    " does not follow " + std::to_string(*last));
  }
  *last = t_ns;
  *has_last = true;
  return Status::ok();
}

void appendVector(std::string* out, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) {
    out->push_back(',');
    appendDouble(out, v[i]);
  }
}

Expected<detail::TextFileWriter> createWithHeader(const std::string& path, const char* header) {
  Expected<detail::TextFileWriter> file = detail::TextFileWriter::create(path);
  if (!file.isOk()) return file.status();
  detail::TextFileWriter f = std::move(file).value();
  f.buffer().append(header);
  return f;
}

}  // namespace

Expected<ImuCsvWriter> ImuCsvWriter::create(const std::string& path) {
  Expected<detail::TextFileWriter> f = createWithHeader(
      path,
      "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
      "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
  if (!f.isOk()) return f.status();
  return ImuCsvWriter(std::move(f).value());
}

Status ImuCsvWriter::write(const ImuSample& s) {
  if (!s.gyro.allFinite() || !s.acc.allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  file_.path() + ": non-finite IMU sample at t " + std::to_string(s.t_ns));
  }
  CANOPY_RETURN_IF_ERROR(checkIncreasing(file_.path(), s.t_ns, &last_t_ns_, &has_last_));
  std::string& out = file_.buffer();
  appendInt(&out, s.t_ns);
  appendVector(&out, s.gyro);
  appendVector(&out, s.acc);
  out.push_back('\n');
  return file_.maybeFlush();
}

Expected<GroundTruthCsvWriter> GroundTruthCsvWriter::create(const std::string& path) {
  Expected<detail::TextFileWriter> f = createWithHeader(
      path,
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
      "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
      "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n");
  if (!f.isOk()) return f.status();
  return GroundTruthCsvWriter(std::move(f).value());
}

Status GroundTruthCsvWriter::write(const GroundTruthState& s) {
  CANOPY_RETURN_IF_ERROR(checkIncreasing(file_.path(), s.t_ns, &last_t_ns_, &has_last_));
  Eigen::Quaterniond q = s.T_w_b.rotation().quaternion();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // EuRoC's files keep w ≥ 0
  std::string& out = file_.buffer();
  appendInt(&out, s.t_ns);
  appendVector(&out, s.T_w_b.translation());
  for (double c : {q.w(), q.x(), q.y(), q.z()}) {
    out.push_back(',');
    appendDouble(&out, c);
  }
  appendVector(&out, s.v_w);
  appendVector(&out, s.bias_gyro);
  appendVector(&out, s.bias_acc);
  out.push_back('\n');
  return file_.maybeFlush();
}

Expected<TracksCsvWriter> TracksCsvWriter::create(const std::string& path) {
  Expected<detail::TextFileWriter> f = createWithHeader(
      path, "#timestamp [ns],track_id,u_left [px],v_left [px],u_right [px],v_right [px]\n");
  if (!f.isOk()) return f.status();
  return TracksCsvWriter(std::move(f).value());
}

Status TracksCsvWriter::writeFrame(const StereoFrame& frame) {
  CANOPY_RETURN_IF_ERROR(checkIncreasing(file_.path(), frame.t_ns, &last_t_ns_, &has_last_));
  frame_ids_.clear();
  for (const StereoObservation& o : frame.observations) {
    const std::string where = file_.path() + ": frame " + std::to_string(frame.t_ns) + ", track " +
                              std::to_string(o.track_id) + ": ";
    if (o.track_id < 0) return Status(StatusCode::kInvalidArgument, where + "negative track id");
    if (!frame_ids_.insert(o.track_id).second) {
      return Status(StatusCode::kInvalidArgument, where + "track id twice in one frame");
    }
    if (!std::isfinite(o.u_left) || !std::isfinite(o.v_left)) {
      return Status(StatusCode::kInvalidArgument, where + "left pixel not finite");
    }
    if (std::isnan(o.u_right) != std::isnan(o.v_right) || std::isinf(o.u_right) ||
        std::isinf(o.v_right)) {
      return Status(StatusCode::kInvalidArgument,
                    where + "right pixel must be two finite numbers or two NaN");
    }
  }
  std::string& out = file_.buffer();
  if (frame.observations.empty()) {
    appendInt(&out, frame.t_ns);
    out.append(",-1,nan,nan,nan,nan\n");
  }
  for (const StereoObservation& o : frame.observations) {
    appendInt(&out, frame.t_ns);
    out.push_back(',');
    appendInt(&out, o.track_id);
    for (double c : {o.u_left, o.v_left, o.u_right, o.v_right}) {
      out.push_back(',');
      appendDouble(&out, c);
    }
    out.push_back('\n');
  }
  return file_.maybeFlush();
}

}  // namespace canopy::datasets
