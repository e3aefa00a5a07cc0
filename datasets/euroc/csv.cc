#include "datasets/euroc/csv.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <system_error>

namespace canopy::datasets::detail {
namespace {

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && isBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && isBlank(s.back())) s.remove_suffix(1);
  return s;
}

std::string_view stripPlus(std::string_view s) {
  if (s.size() > 1 && s.front() == '+') s.remove_prefix(1);
  return s;
}

Status createParentFolders(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (parent.empty()) return Status::ok();
  std::error_code ec;
  std::filesystem::create_directories(parent, ec);
  if (ec) {
    return Status(StatusCode::kIoError,
                  "cannot create folder " + parent.string() + " for " + path + ": " + ec.message());
  }
  return Status::ok();
}

}  // namespace

Expected<CsvLineReader> CsvLineReader::open(const std::string& path, Separator separator) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return Status(StatusCode::kNotFound, path + ": no such file");
  }
  if (std::filesystem::is_directory(path, ec)) {
    return Status(StatusCode::kIoError, path + ": is a folder, not a file");
  }
  auto in = std::make_unique<std::ifstream>(path);
  if (!in->is_open()) {
    return Status(StatusCode::kIoError, path + ": cannot open: " + std::strerror(errno));
  }
  return CsvLineReader(path, separator, std::move(in));
}

bool CsvLineReader::nextRow(std::vector<std::string_view>* fields) {
  fields->clear();
  while (std::getline(*in_, text_)) {
    ++line_;
    const std::string_view line = trim(text_);
    if (line.empty() || line.front() == '#') continue;
    if (separator_ == Separator::kComma) {
      std::size_t start = 0;
      for (;;) {
        const std::size_t comma = line.find(',', start);
        if (comma == std::string_view::npos) {
          fields->push_back(trim(line.substr(start)));
          break;
        }
        fields->push_back(trim(line.substr(start, comma - start)));
        start = comma + 1;
      }
    } else {
      std::size_t i = 0;
      while (i < line.size()) {
        while (i < line.size() && isBlank(line[i])) ++i;
        const std::size_t start = i;
        while (i < line.size() && !isBlank(line[i])) ++i;
        if (i > start) fields->push_back(line.substr(start, i - start));
      }
    }
    return true;
  }
  return false;
}

Status CsvLineReader::error(const std::string& message) const {
  return Status(StatusCode::kParseError, path_ + ":" + std::to_string(line_) + ": " + message);
}

bool parseInt64(std::string_view field, std::int64_t* value) {
  field = stripPlus(trim(field));
  if (field.empty()) return false;
  const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), *value);
  return ec == std::errc() && end == field.data() + field.size();
}

bool parseDouble(std::string_view field, double* value) {
  field = stripPlus(trim(field));
  if (field.empty()) return false;
  const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), *value);
  return ec == std::errc() && end == field.data() + field.size();
}

bool parseSecondsToNs(std::string_view field, std::int64_t* t_ns) {
  field = stripPlus(trim(field));
  if (field.empty()) return false;
  const bool negative = field.front() == '-';
  std::string_view digits = negative ? field.substr(1) : field;
  const std::size_t dot = digits.find('.');
  const std::string_view whole = digits.substr(0, dot);
  const std::string_view frac =
      dot == std::string_view::npos ? std::string_view() : digits.substr(dot + 1);
  const auto allDigits = [](std::string_view s) {
    for (char c : s) {
      if (c < '0' || c > '9') return false;
    }
    return true;
  };
  if (allDigits(whole) && allDigits(frac) && !(whole.empty() && frac.empty())) {
    std::int64_t seconds = 0;
    if (!whole.empty()) {
      const auto [end, ec] = std::from_chars(whole.data(), whole.data() + whole.size(), seconds);
      if (ec != std::errc() || end != whole.data() + whole.size()) return false;
    }
    constexpr std::int64_t kMaxSeconds = std::numeric_limits<std::int64_t>::max() / 1000000000 - 1;
    if (seconds > kMaxSeconds) return false;
    std::int64_t ns = 0;
    std::int64_t scale = 100000000;
    for (std::size_t i = 0; i < frac.size() && scale > 0; ++i, scale /= 10) {
      ns += (frac[i] - '0') * scale;
    }
    // Round at the nanosecond from the first dropped digit.
    if (frac.size() > 9 && frac[9] >= '5') ++ns;
    const std::int64_t total = seconds * 1000000000 + ns;
    *t_ns = negative ? -total : total;
    return true;
  }
  // Exponent notation: through a double (microsecond-level precision at epoch times).
  double seconds = 0.0;
  if (!parseDouble(field, &seconds) || !std::isfinite(seconds) || std::abs(seconds) > 9.2e9) {
    return false;
  }
  *t_ns = static_cast<std::int64_t>(std::llround(seconds * 1e9));
  return true;
}

void appendDouble(std::string* out, double value) {
  if (std::isnan(value)) {
    out->append("nan");
    return;
  }
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  CANOPY_CHECK(ec == std::errc()) << "to_chars failed";
  out->append(buf, end);
}

void appendInt(std::string* out, std::int64_t value) {
  char buf[24];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  CANOPY_CHECK(ec == std::errc()) << "to_chars failed";
  out->append(buf, end);
}

Expected<TextFileWriter> TextFileWriter::create(const std::string& path) {
  CANOPY_RETURN_IF_ERROR(createParentFolders(path));
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    return Status(StatusCode::kIoError, path + ": cannot create: " + std::strerror(errno));
  }
  return TextFileWriter(path, file);
}

Status TextFileWriter::flush() {
  if (!file_) return Status(StatusCode::kFailedPrecondition, path_ + ": already closed");
  if (!buffer_.empty() &&
      std::fwrite(buffer_.data(), 1, buffer_.size(), file_.get()) != buffer_.size()) {
    return Status(StatusCode::kIoError, path_ + ": write failed: " + std::strerror(errno));
  }
  buffer_.clear();
  return Status::ok();
}

Status TextFileWriter::maybeFlush() {
  constexpr std::size_t kFlushBytes = 1 << 16;
  if (buffer_.size() < kFlushBytes) return Status::ok();
  return flush();
}

Status TextFileWriter::close() {
  CANOPY_RETURN_IF_ERROR(flush());
  std::FILE* file = file_.release();
  if (std::fclose(file) != 0) {
    return Status(StatusCode::kIoError, path_ + ": close failed: " + std::strerror(errno));
  }
  return Status::ok();
}

Status writeTextFile(const std::string& path, const std::string& text) {
  Expected<TextFileWriter> writer = TextFileWriter::create(path);
  if (!writer.isOk()) return writer.status();
  TextFileWriter w = std::move(writer).value();
  w.buffer() = text;
  return w.close();
}

}  // namespace canopy::datasets::detail
