#include "datasets/evaluation/evaluation_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <vector>

namespace canopy::eval {
namespace {

std::string number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string xmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&') {
      out += "&amp;";
    } else if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else if (c == '"') {
      out += "&quot;";
    } else {
      out += c;
    }
  }
  return out;
}

// Mean over the segment lengths that have pairs (NaN when none has).
double meanOverSegments(const std::vector<RpeSegment>& rpe, double (*value)(const RpeSegment&)) {
  double sum = 0.0;
  int n = 0;
  for (const RpeSegment& s : rpe) {
    if (s.pairs == 0) continue;
    sum += value(s);
    ++n;
  }
  return n > 0 ? sum / n : std::nan("");
}

// ---- SVG ----------------------------------------------------------------------------------

// A 1-2-5 tick step giving about `target` intervals over `range`.
double tickStep(double range, int target) {
  if (!(range > 0.0)) return 1.0;
  const double raw = range / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / p;
  return (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

// One plot area: data [x0, x1] x [y0, y1] mapped into the pixel box left..right, top..bottom
// (y up).
class SvgPlot {
 public:
  SvgPlot(int width, int height, const std::string& title) {
    out_ << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         << "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" << width
         << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << ' ' << height
         << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
         << "<rect x=\"0\" y=\"0\" width=\"" << width << "\" height=\"" << height
         << "\" fill=\"white\"/>\n"
         << "<text x=\"" << width / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">"
         << xmlEscape(title) << "</text>\n";
  }

  void setBox(double left, double top, double right, double bottom) {
    left_ = left;
    top_ = top;
    right_ = right;
    bottom_ = bottom;
  }
  void setRange(double x0, double x1, double y0, double y1) {
    x0_ = x0;
    x1_ = x1;
    y0_ = y0;
    y1_ = y1;
  }
  double px(double x) const { return left_ + (x - x0_) / (x1_ - x0_) * (right_ - left_); }
  double py(double y) const { return bottom_ - (y - y0_) / (y1_ - y0_) * (bottom_ - top_); }

  // Grid, ticks, tick labels and axis labels.
  void axes(const std::string& xlabel, const std::string& ylabel) {
    out_ << "<g stroke=\"#dddddd\" stroke-width=\"1\">\n";
    const double sx = tickStep(x1_ - x0_, 8), sy = tickStep(y1_ - y0_, 8);
    std::ostringstream labels;
    for (double x = std::ceil(x0_ / sx) * sx; x <= x1_ + 1e-9 * sx; x += sx) {
      out_ << "<line x1=\"" << fmt("%.2f", px(x)) << "\" y1=\"" << top_ << "\" x2=\""
           << fmt("%.2f", px(x)) << "\" y2=\"" << bottom_ << "\"/>\n";
      labels << "<text x=\"" << fmt("%.2f", px(x)) << "\" y=\"" << bottom_ + 16
             << "\" text-anchor=\"middle\">" << fmt("%g", std::abs(x) < 1e-9 * sx ? 0.0 : x)
             << "</text>\n";
    }
    for (double y = std::ceil(y0_ / sy) * sy; y <= y1_ + 1e-9 * sy; y += sy) {
      out_ << "<line x1=\"" << left_ << "\" y1=\"" << fmt("%.2f", py(y)) << "\" x2=\"" << right_
           << "\" y2=\"" << fmt("%.2f", py(y)) << "\"/>\n";
      labels << "<text x=\"" << left_ - 6 << "\" y=\"" << fmt("%.2f", py(y) + 4)
             << "\" text-anchor=\"end\">" << fmt("%g", std::abs(y) < 1e-9 * sy ? 0.0 : y)
             << "</text>\n";
    }
    out_ << "</g>\n<rect x=\"" << left_ << "\" y=\"" << top_ << "\" width=\"" << right_ - left_
         << "\" height=\"" << bottom_ - top_ << "\" fill=\"none\" stroke=\"black\"/>\n"
         << labels.str() << "<text x=\"" << (left_ + right_) / 2 << "\" y=\"" << bottom_ + 36
         << "\" text-anchor=\"middle\">" << xmlEscape(xlabel) << "</text>\n"
         << "<text x=\"16\" y=\"" << (top_ + bottom_) / 2
         << "\" text-anchor=\"middle\" transform=\"rotate(-90 16 " << (top_ + bottom_) / 2 << ")\">"
         << xmlEscape(ylabel) << "</text>\n";
  }

  // A polyline through at most ~4000 of the points (every k-th, always the last).
  void polyline(const std::vector<double>& x, const std::vector<double>& y,
                const std::string& color, const std::string& extra = "") {
    const std::size_t n = x.size();
    if (n == 0) return;
    const std::size_t stride = std::max<std::size_t>(1, n / 4000);
    out_ << "<polyline fill=\"none\" stroke=\"" << color << "\" stroke-width=\"1.5\" "
         << "stroke-linejoin=\"round\" " << extra << " points=\"";
    for (std::size_t k = 0; k < n; k += stride) {
      out_ << fmt("%.2f", px(x[k])) << ',' << fmt("%.2f", py(y[k])) << ' ';
    }
    if ((n - 1) % stride != 0)
      out_ << fmt("%.2f", px(x[n - 1])) << ',' << fmt("%.2f", py(y[n - 1]));
    out_ << "\"/>\n";
  }

  void marker(double x, double y, const std::string& color) {
    out_ << "<circle cx=\"" << fmt("%.2f", px(x)) << "\" cy=\"" << fmt("%.2f", py(y))
         << "\" r=\"4\" fill=\"" << color << "\"/>\n";
  }

  void legend(const std::vector<std::pair<std::string, std::string>>& entries) {
    double y = top_ + 18;
    for (const auto& [label, color] : entries) {
      out_ << "<line x1=\"" << right_ - 170 << "\" y1=\"" << y - 4 << "\" x2=\"" << right_ - 145
           << "\" y2=\"" << y - 4 << "\" stroke=\"" << color << "\" stroke-width=\"2.5\"/>\n"
           << "<text x=\"" << right_ - 138 << "\" y=\"" << y << "\">" << xmlEscape(label)
           << "</text>\n";
      y += 18;
    }
  }

  std::string finish() {
    out_ << "</svg>\n";
    return out_.str();
  }

 private:
  double left_ = 0, top_ = 0, right_ = 0, bottom_ = 0;
  double x0_ = 0, x1_ = 1, y0_ = 0, y1_ = 1;
  std::ostringstream out_;
};

const char* kTruthColor = "#222222";
const char* kEstimateColor = "#d9480f";

Status writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) return Status(StatusCode::kIoError, path + ": cannot open for writing");
  out << text;
  out.close();
  if (out.fail()) return Status(StatusCode::kIoError, path + ": write failed");
  return Status::ok();
}

}  // namespace

std::string summaryJson(const EvaluationResult& r, const ReportContext& c) {
  std::ostringstream o;
  const ErrorStats& t = r.ate.translation;
  const ErrorStats& q = r.ate.rotation;
  o << "{";
  if (!c.groundtruth_path.empty())
    o << "\"groundtruth\": " << jsonString(c.groundtruth_path) << ", ";
  if (!c.estimate_path.empty()) o << "\"estimate\": " << jsonString(c.estimate_path) << ", ";
  o << "\"align\": \"" << toString(r.align) << "\", \"align_frames\": " << r.align_frames
    << ", \"pairs\": " << r.t_ns.size() << ", \"groundtruth_poses\": " << r.groundtruth_poses
    << ", \"estimate_poses\": " << r.estimate_poses
    << ", \"max_dt_ms\": " << number(c.association.max_dt_ns / 1e6)
    << ", \"offset_ms\": " << number(c.association.estimate_offset_ns / 1e6)
    << ", \"scale\": " << number(r.alignment.scale)
    << ", \"path_length_m\": " << number(r.path_length_m) << ", \"ate_rmse_m\": " << number(t.rmse)
    << ", \"ate_mean_m\": " << number(t.mean) << ", \"ate_median_m\": " << number(t.median)
    << ", \"ate_std_m\": " << number(t.std) << ", \"ate_min_m\": " << number(t.min)
    << ", \"ate_max_m\": " << number(t.max) << ", \"rot_rmse_deg\": " << number(q.rmse)
    << ", \"rot_mean_deg\": " << number(q.mean) << ", \"rot_median_deg\": " << number(q.median)
    << ", \"rot_max_deg\": " << number(q.max) << ", \"rpe\": [";
  for (std::size_t k = 0; k < r.rpe.size(); ++k) {
    const RpeSegment& s = r.rpe[k];
    o << (k ? ", " : "") << "{\"length_m\": " << number(s.length_m) << ", \"pairs\": " << s.pairs
      << ", \"trans_rmse_m\": " << number(s.translation.rmse)
      << ", \"trans_mean_m\": " << number(s.translation.mean)
      << ", \"trans_median_m\": " << number(s.translation.median)
      << ", \"trans_max_m\": " << number(s.translation.max)
      << ", \"trans_mean_pct\": " << number(s.translation_percent.mean)
      << ", \"trans_median_pct\": " << number(s.translation_percent.median)
      << ", \"rot_rmse_deg\": " << number(s.rotation.rmse)
      << ", \"rot_mean_deg\": " << number(s.rotation.mean)
      << ", \"rot_median_deg\": " << number(s.rotation.median)
      << ", \"rot_mean_deg_per_m\": " << number(s.rotation.mean / s.length_m) << "}";
  }
  o << "], \"rpe_trans_mean_pct\": "
    << number(
           meanOverSegments(r.rpe, [](const RpeSegment& s) { return s.translation_percent.mean; }))
    << ", \"rpe_rot_mean_deg_per_m\": "
    << number(meanOverSegments(r.rpe,
                               [](const RpeSegment& s) { return s.rotation.mean / s.length_m; }))
    << "}";
  return o.str();
}

std::string perPoseCsv(const EvaluationResult& r) {
  std::ostringstream o;
  o << "#t_ns,gt_x,gt_y,gt_z,est_x,est_y,est_z,ate_trans_m,ate_rot_deg\n";
  char buf[256];
  for (std::size_t k = 0; k < r.t_ns.size(); ++k) {
    const Eigen::Vector3d& g = r.groundtruth[k].translation();
    const Eigen::Vector3d& e = r.aligned[k].translation();
    std::snprintf(buf, sizeof(buf), "%lld,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n",
                  static_cast<long long>(r.t_ns[k]), g.x(), g.y(), g.z(), e.x(), e.y(), e.z(),
                  r.ate.translation_m[k], r.ate.rotation_deg[k]);
    o << buf;
  }
  return o.str();
}

std::string topViewSvg(const EvaluationResult& r) {
  const int W = 800, H = 800;
  SvgPlot plot(W, H,
               std::string("Top view, estimate aligned with ") + toString(r.align) + " (ATE RMSE " +
                   fmt("%.3f", r.ate.translation.rmse) + " m)");
  std::vector<double> gx, gy, ex, ey;
  for (std::size_t k = 0; k < r.groundtruth.size(); ++k) {
    gx.push_back(r.groundtruth[k].translation().x());
    gy.push_back(r.groundtruth[k].translation().y());
    ex.push_back(r.aligned[k].translation().x());
    ey.push_back(r.aligned[k].translation().y());
  }
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (!gx.empty()) {
    x0 = std::min(*std::min_element(gx.begin(), gx.end()), *std::min_element(ex.begin(), ex.end()));
    x1 = std::max(*std::max_element(gx.begin(), gx.end()), *std::max_element(ex.begin(), ex.end()));
    y0 = std::min(*std::min_element(gy.begin(), gy.end()), *std::min_element(ey.begin(), ey.end()));
    y1 = std::max(*std::max_element(gy.begin(), gy.end()), *std::max_element(ey.begin(), ey.end()));
  }
  // Equal scale on both axes: grow the shorter range about its centre, plus a 5% margin.
  const double span = std::max({x1 - x0, y1 - y0, 1e-3}) * 1.1;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  plot.setBox(70, 40, W - 30, H - 60);  // a 700 x 700 square
  plot.setRange(cx - span / 2, cx + span / 2, cy - span / 2, cy + span / 2);
  plot.axes("x [m]", "y [m]");
  plot.polyline(gx, gy, kTruthColor);
  plot.polyline(ex, ey, kEstimateColor);
  if (!gx.empty()) plot.marker(gx[0], gy[0], "#2b8a3e");
  plot.legend({{"ground truth", kTruthColor}, {"estimate (aligned)", kEstimateColor}});
  return plot.finish();
}

std::string errorOverTimeSvg(const EvaluationResult& r) {
  const int W = 900, H = 420;
  SvgPlot plot(W, H,
               std::string("Translation error over time (") + toString(r.align) + " alignment)");
  std::vector<double> t, e;
  const std::int64_t t0 = r.t_ns.empty() ? 0 : r.t_ns.front();
  for (std::size_t k = 0; k < r.t_ns.size(); ++k) {
    t.push_back(static_cast<double>(r.t_ns[k] - t0) * 1e-9);
    e.push_back(r.ate.translation_m[k]);
  }
  const double t1 = t.empty() ? 1.0 : std::max(t.back(), 1e-3);
  const double emax = e.empty() ? 1.0 : std::max(*std::max_element(e.begin(), e.end()), 1e-6);
  plot.setBox(70, 40, W - 30, H - 60);
  plot.setRange(0.0, t1, 0.0, emax * 1.08);
  plot.axes("time since first pair [s]", "ATE translation [m]");
  plot.polyline(t, e, kEstimateColor);
  const double rmse = r.ate.translation.rmse;
  if (std::isfinite(rmse)) {
    plot.polyline({0.0, t1}, {rmse, rmse}, "#1c7ed6", "stroke-dasharray=\"6 4\"");
  }
  plot.legend({{"error", kEstimateColor}, {"RMSE " + fmt("%.3f", rmse) + " m", "#1c7ed6"}});
  return plot.finish();
}

Status writeReport(const EvaluationResult& result, const ReportContext& context,
                   const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status(StatusCode::kIoError, dir + ": cannot create directory: " + ec.message());
  const std::string base = dir + "/";
  CANOPY_RETURN_IF_ERROR(writeText(base + "summary.json", summaryJson(result, context) + "\n"));
  CANOPY_RETURN_IF_ERROR(writeText(base + "errors.csv", perPoseCsv(result)));
  CANOPY_RETURN_IF_ERROR(writeText(base + "trajectory_top.svg", topViewSvg(result)));
  CANOPY_RETURN_IF_ERROR(writeText(base + "error_over_time.svg", errorOverTimeSvg(result)));
  Trajectory aligned;
  for (std::size_t k = 0; k < result.t_ns.size(); ++k)
    aligned.add(result.t_ns[k], result.aligned[k]);
  return writeTrajectory(aligned, base + "aligned_estimate.txt", TrajectoryFormat::kTum);
}

}  // namespace canopy::eval
