#include "datasets/evaluation/trajectory_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string_view>
#include <utility>

namespace canopy::eval {
namespace {

constexpr std::int64_t kNsPerSecond = 1'000'000'000;

Status lineError(const std::string& name, int line, const std::string& what) {
  return Status(StatusCode::kParseError, name + ":" + std::to_string(line) + ": " + what);
}

bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && isSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && isSpace(s.back())) s.remove_suffix(1);
  return s;
}

// Splits `line` into at most `max_fields` fields (the rest is ignored) and returns how many
// there are in total; csv splits on ',', TUM on runs of blanks.
int splitFields(std::string_view line, bool csv, std::string_view* fields, int max_fields) {
  int n = 0;
  if (csv) {
    while (true) {
      const std::size_t comma = line.find(',');
      if (n < max_fields) fields[n] = trim(line.substr(0, comma));
      ++n;
      if (comma == std::string_view::npos) break;
      line.remove_prefix(comma + 1);
    }
  } else {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && isSpace(line[i])) ++i;
      if (i == line.size()) break;
      std::size_t j = i;
      while (j < line.size() && !isSpace(line[j])) ++j;
      if (n < max_fields) fields[n] = line.substr(i, j - i);
      ++n;
      i = j;
    }
  }
  return n;
}

// A finite double that is the whole field.
bool parseDouble(std::string_view field, double* value) {
  if (field.empty()) return false;
  // Fields point into a std::string line, so strtod stops at the next separator or at the
  // terminating null; a parse that does not reach the field's end has trailing garbage.
  char* end = nullptr;
  errno = 0;
  *value = std::strtod(field.data(), &end);
  return end == field.data() + field.size() && errno != ERANGE && std::isfinite(*value);
}

// [+-]digits, fitting an int64.
bool parseInteger(std::string_view field, std::int64_t* value) {
  std::size_t i = (!field.empty() && (field[0] == '+' || field[0] == '-')) ? 1 : 0;
  if (i == field.size()) return false;
  for (std::size_t k = i; k < field.size(); ++k) {
    if (field[k] < '0' || field[k] > '9') return false;
  }
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(field.data(), &end, 10);
  if (errno == ERANGE || end != field.data() + field.size()) return false;
  *value = static_cast<std::int64_t>(v);
  return true;
}

bool multiplyFits(std::int64_t a, std::int64_t b, std::int64_t* out) {
  return !__builtin_mul_overflow(a, b, out);
}

// One data row before the time unit of the file is known.
struct RawRow {
  bool integer_time = false;
  std::int64_t time_value = 0;  // the integer as written, or nanoseconds from decimal seconds
  Pose3 pose;
  int line = 0;
};

}  // namespace

const char* toString(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kAuto:
      return "auto";
    case TrajectoryFormat::kEurocCsv:
      return "euroc_csv";
    case TrajectoryFormat::kTum:
      return "tum";
  }
  return "?";
}

namespace detail {

bool parseSecondsToNs(const char* begin, const char* end, std::int64_t* t_ns) {
  const std::string_view s(begin, static_cast<std::size_t>(end - begin));
  if (s.empty()) return false;
  std::size_t i = 0;
  bool negative = false;
  if (s[0] == '+' || s[0] == '-') {
    negative = s[0] == '-';
    i = 1;
  }
  // Plain decimal: exact integer arithmetic.
  std::int64_t whole = 0;
  std::size_t digits = 0;
  bool plain = true;
  for (; i < s.size() && s[i] != '.'; ++i) {
    if (s[i] < '0' || s[i] > '9') {
      plain = false;
      break;
    }
    const int digit = s[i] - '0';
    if (whole > (std::numeric_limits<std::int64_t>::max() - digit) / 10) return false;
    whole = whole * 10 + digit;
    ++digits;
  }
  std::int64_t frac = 0;
  if (plain && i < s.size()) {  // s[i] == '.'
    ++i;
    int frac_digits = 0;
    bool round_up = false;
    for (; i < s.size(); ++i) {
      if (s[i] < '0' || s[i] > '9') {
        plain = false;
        break;
      }
      ++digits;
      if (frac_digits < 9) {
        frac = frac * 10 + (s[i] - '0');
        ++frac_digits;
      } else if (frac_digits == 9) {
        round_up = s[i] >= '5';
        ++frac_digits;
      }
    }
    for (int k = std::min(frac_digits, 9); k < 9; ++k) frac *= 10;
    if (round_up) ++frac;
  }
  if (plain) {
    if (digits == 0) return false;
    std::int64_t ns = 0;
    if (!multiplyFits(whole, kNsPerSecond, &ns) || __builtin_add_overflow(ns, frac, &ns)) {
      return false;
    }
    *t_ns = negative ? -ns : ns;
    return true;
  }
  // Exponent form (e.g. rpg's `1.403636579763555527e+09`): move the decimal point in the
  // text by the exponent and parse the plain decimal exactly. (long double is no wider than
  // double on armhf, too narrow for nanoseconds since the epoch.)
  const std::size_t e = s.find_first_of("eE");
  if (e == std::string_view::npos || e + 1 >= s.size()) return false;
  const std::string_view mantissa =
      s.substr(negative || s[0] == '+' ? 1 : 0, e - (negative || s[0] == '+' ? 1 : 0));
  int exponent = 0;
  {
    std::size_t k = e + 1;
    bool exp_negative = false;
    if (s[k] == '+' || s[k] == '-') exp_negative = s[k++] == '-';
    if (k >= s.size()) return false;
    for (; k < s.size(); ++k) {
      if (s[k] < '0' || s[k] > '9' || exponent > 100) return false;
      exponent = exponent * 10 + (s[k] - '0');
    }
    if (exp_negative) exponent = -exponent;
  }
  const std::size_t dot = mantissa.find('.');
  std::string mantissa_digits(mantissa.substr(0, dot));
  if (dot != std::string_view::npos) mantissa_digits += mantissa.substr(dot + 1);
  if (mantissa_digits.empty() ||
      mantissa_digits.find_first_not_of("0123456789") != std::string::npos) {
    return false;
  }
  const long point =
      static_cast<long>(dot == std::string_view::npos ? mantissa.size() : dot) + exponent;
  std::string plain_text = negative ? "-" : "";
  if (point <= 0) {
    plain_text += "0." + std::string(static_cast<std::size_t>(-point), '0') + mantissa_digits;
  } else if (static_cast<std::size_t>(point) >= mantissa_digits.size()) {
    plain_text += mantissa_digits +
                  std::string(static_cast<std::size_t>(point) - mantissa_digits.size(), '0');
  } else {
    plain_text += mantissa_digits.substr(0, static_cast<std::size_t>(point)) + "." +
                  mantissa_digits.substr(static_cast<std::size_t>(point));
  }
  return parseSecondsToNs(plain_text.data(), plain_text.data() + plain_text.size(), t_ns);
}

}  // namespace detail

Expected<Trajectory> parseTrajectory(std::istream& in, const std::string& name,
                                     const ReadOptions& options, ReadInfo* info) {
  TrajectoryFormat format = options.format;
  std::vector<RawRow> rows;
  bool any_decimal_time = false;
  bool header_skipped = false;
  std::string text;
  int line = 0;
  constexpr int kFields = 8;
  std::string_view f[kFields];
  while (std::getline(in, text)) {
    ++line;
    const std::string_view content = trim(text);
    if (content.empty() || content[0] == '#') continue;
    if (format == TrajectoryFormat::kAuto) {
      format = content.find(',') != std::string_view::npos ? TrajectoryFormat::kEurocCsv
                                                           : TrajectoryFormat::kTum;
    }
    const bool csv = format == TrajectoryFormat::kEurocCsv;
    const int n = splitFields(content, csv, f, kFields);
    // A header without '#' (e.g. "timestamp,x,y,...") on the first row: skipped.
    if (rows.empty() && !header_skipped && n > 0 && !f[0].empty() &&
        std::isalpha(static_cast<unsigned char>(f[0][0]))) {
      header_skipped = true;
      continue;
    }
    if (n < kFields) {
      return lineError(name, line,
                       std::string("expected at least 8 ") +
                           (csv ? "comma-separated" : "blank-separated") + " fields (" +
                           (csv ? "t, px, py, pz, qw, qx, qy, qz" : "t tx ty tz qx qy qz qw") +
                           "), found " + std::to_string(n));
    }
    RawRow row;
    row.line = line;
    if (options.time_unit != TimeUnit::kSeconds && parseInteger(f[0], &row.time_value)) {
      row.integer_time = true;
    } else if (options.time_unit == TimeUnit::kNanoseconds) {
      double v = 0;
      if (!parseDouble(f[0], &v) || !(std::fabs(v) < 9.2e18)) {
        return lineError(name, line, "timestamp '" + std::string(f[0]) + "' is not a number");
      }
      row.time_value = static_cast<std::int64_t>(std::llround(v));
    } else if (parseInteger(f[0], &row.time_value)) {
      row.integer_time = true;  // forced seconds: scaled below
    } else if (detail::parseSecondsToNs(f[0].data(), f[0].data() + f[0].size(), &row.time_value)) {
      any_decimal_time = true;
    } else {
      return lineError(name, line, "timestamp '" + std::string(f[0]) + "' is not a number");
    }
    double v[7];
    for (int k = 0; k < 7; ++k) {
      if (!parseDouble(f[k + 1], &v[k])) {
        return lineError(name, line,
                         "field " + std::to_string(k + 2) + " '" + std::string(f[k + 1]) +
                             "' is not a finite number");
      }
    }
    // csv: px py pz qw qx qy qz; TUM: tx ty tz qx qy qz qw.
    const Eigen::Quaterniond q = csv ? Eigen::Quaterniond(v[3], v[4], v[5], v[6])
                                     : Eigen::Quaterniond(v[6], v[3], v[4], v[5]);
    if (!(q.norm() > 1e-6)) return lineError(name, line, "zero quaternion");
    row.pose = Pose3(Rot3(q), Eigen::Vector3d(v[0], v[1], v[2]));
    rows.push_back(row);
  }
  if (in.bad()) return Status(StatusCode::kIoError, name + ": read error");
  if (format == TrajectoryFormat::kAuto) format = TrajectoryFormat::kTum;

  // Time unit of the integer timestamps.
  TimeUnit unit = options.time_unit;
  if (unit == TimeUnit::kAuto) {
    if (any_decimal_time) {
      unit = TimeUnit::kSeconds;
    } else if (rows.size() == 1) {
      unit = std::llabs(rows[0].time_value) >= 1'000'000'000'000LL ? TimeUnit::kNanoseconds
                                                                   : TimeUnit::kSeconds;
    } else if (!rows.empty()) {
      std::vector<std::int64_t> steps;
      steps.reserve(rows.size() - 1);
      for (std::size_t k = 1; k < rows.size(); ++k) {
        steps.push_back(rows[k].time_value - rows[k - 1].time_value);
      }
      std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
      unit = steps[steps.size() / 2] >= 1000 ? TimeUnit::kNanoseconds : TimeUnit::kSeconds;
    }
  }

  Trajectory trajectory;
  std::size_t dropped = 0;
  int first_duplicate_line = 0;
  trajectory.t_ns.reserve(rows.size());
  trajectory.T_w_b.reserve(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const RawRow& row = rows[k];
    std::int64_t t = row.time_value;
    if (row.integer_time && unit == TimeUnit::kSeconds && !multiplyFits(t, kNsPerSecond, &t)) {
      return lineError(
          name, row.line,
          "timestamp " + std::to_string(row.time_value) + " s does not fit in int64 nanoseconds");
    }
    if (!trajectory.empty() && t == trajectory.t_ns.back() && options.drop_duplicate_timestamps) {
      if (dropped++ == 0) first_duplicate_line = row.line;
      continue;
    }
    if (!trajectory.empty() && t <= trajectory.t_ns.back()) {
      return lineError(name, row.line,
                       "timestamp " + std::to_string(t) + " ns is not after the previous row's " +
                           std::to_string(trajectory.t_ns.back()) + " ns (line " +
                           std::to_string(rows[k - 1].line) + ")" +
                           (t == trajectory.t_ns.back() ? " (a repeated timestamp)" : ""));
    }
    trajectory.add(t, row.pose);
  }
  if (trajectory.empty()) {
    return Status(StatusCode::kParseError, name + ": no poses (an empty trajectory file)");
  }
  if (info != nullptr) {
    info->format = format;
    info->time_unit = unit;
    info->dropped_duplicates = dropped;
    info->first_duplicate_line = first_duplicate_line;
  }
  return trajectory;
}

Expected<Trajectory> readTrajectory(const std::string& path, const ReadOptions& options,
                                    ReadInfo* info) {
  std::ifstream in(path);
  if (!in) return Status(StatusCode::kNotFound, path + ": cannot open trajectory file");
  return parseTrajectory(in, path, options, info);
}

const char* TrajectoryWriter::header(TrajectoryFormat format) {
  return format == TrajectoryFormat::kTum
             ? "# timestamp [s] tx ty tz qx qy qz qw"
             : "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],"
               "q_RS_y [],q_RS_z []";
}

void TrajectoryWriter::formatRow(TrajectoryFormat format, std::int64_t t_ns, const Pose3& T_w_b,
                                 std::ostream& out) {
  Eigen::Quaterniond q = T_w_b.rotation().quaternion();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d& p = T_w_b.translation();
  char buf[256];
  if (format == TrajectoryFormat::kTum) {
    // Integer arithmetic keeps every nanosecond: "-1.500000000" for -1.5 s.
    const std::uint64_t a =
        t_ns < 0 ? static_cast<std::uint64_t>(-(t_ns + 1)) + 1 : static_cast<std::uint64_t>(t_ns);
    std::snprintf(buf, sizeof(buf), "%s%llu.%09llu %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                  t_ns < 0 ? "-" : "", static_cast<unsigned long long>(a / kNsPerSecond),
                  static_cast<unsigned long long>(a % kNsPerSecond), p.x(), p.y(), p.z(), q.x(),
                  q.y(), q.z(), q.w());
  } else {
    std::snprintf(buf, sizeof(buf), "%lld,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n",
                  static_cast<long long>(t_ns), p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
  }
  out << buf;
}

Expected<TrajectoryWriter> TrajectoryWriter::open(const std::string& path,
                                                  TrajectoryFormat format) {
  if (format == TrajectoryFormat::kAuto) {
    return Status(StatusCode::kInvalidArgument, path + ": choose the csv or TUM format to write");
  }
  std::ofstream out(path);
  if (!out) return Status(StatusCode::kIoError, path + ": cannot open for writing");
  out << header(format) << '\n';
  return TrajectoryWriter(std::move(out), path, format);
}

void TrajectoryWriter::write(std::int64_t t_ns, const Pose3& T_w_b) {
  formatRow(format_, t_ns, T_w_b, out_);
}

Status TrajectoryWriter::close() {
  out_.close();
  if (out_.fail()) return Status(StatusCode::kIoError, path_ + ": write failed");
  return Status::ok();
}

void writeTrajectory(const Trajectory& trajectory, TrajectoryFormat format, std::ostream& out) {
  out << TrajectoryWriter::header(format) << '\n';
  for (std::size_t k = 0; k < trajectory.size(); ++k) {
    TrajectoryWriter::formatRow(format, trajectory.t_ns[k], trajectory.T_w_b[k], out);
  }
}

Status writeTrajectory(const Trajectory& trajectory, const std::string& path,
                       TrajectoryFormat format) {
  Expected<TrajectoryWriter> writer = TrajectoryWriter::open(path, format);
  if (!writer.isOk()) return writer.status();
  for (std::size_t k = 0; k < trajectory.size(); ++k) {
    writer.value().write(trajectory.t_ns[k], trajectory.T_w_b[k]);
  }
  return writer.value().close();
}

}  // namespace canopy::eval
