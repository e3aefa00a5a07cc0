#include "core/common/parse_number.h"
#include "core/common/quote.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <system_error>

namespace canopy {
namespace {

std::string_view dropPlus(std::string_view text) {
  if (text.size() > 1 && text.front() == '+' && text[1] != '-') text.remove_prefix(1);
  return text;
}

template <class T>
std::string rangeText(T lo, T hi) {
  std::ostringstream os;
  os.precision(17);
  os << "[" << lo << ", " << hi << "]";
  return os.str();
}

Status invalid(std::string_view what, const std::string& message) {
  if (what.empty()) return Status(StatusCode::kInvalidArgument, message);
  return Status(StatusCode::kInvalidArgument, std::string(what) + ": " + message);
}

}  // namespace

Expected<double> parseDouble(std::string_view text, std::string_view what, double lo, double hi) {
  const std::string_view digits = dropPlus(text);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (digits.empty() || end != digits.data() + digits.size() || ec == std::errc::invalid_argument) {
    return invalid(what, boundedQuote(text) + " is not a number");
  }
  // from_chars accepts "nan", "inf" and "infinity"; an overflow is result_out_of_range.
  if (ec != std::errc() || !std::isfinite(value)) {
    return invalid(what, boundedQuote(text) + " is not a finite number");
  }
  if (!(value >= lo && value <= hi)) {
    return invalid(what, boundedQuote(text) + " is out of range " + rangeText(lo, hi));
  }
  return value;
}

Expected<std::int64_t> parseInteger(std::string_view text, std::string_view what, std::int64_t lo,
                                    std::int64_t hi) {
  const std::string_view digits = dropPlus(text);
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (digits.empty() || end != digits.data() + digits.size() || ec == std::errc::invalid_argument) {
    return invalid(what, boundedQuote(text) + " is not an integer");
  }
  if (ec != std::errc() || value < lo || value > hi) {
    return invalid(what, boundedQuote(text) + " is out of range " + rangeText(lo, hi));
  }
  return value;
}

}  // namespace canopy
