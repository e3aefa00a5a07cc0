// Strict parsing of numbers that a user gives as text: command-line values and config
// scalars. The whole text must be one number, finite and within the caller's range, so that
// "nan", "inf", "1e999", "12abc", "" and (for integers) "2.5" or "1e3" are errors instead of
// a silent 0, a NaN that poisons a run, or a value truncated to fit an int.
//
// Errors are kInvalidArgument and start with `what` (the flag or "file:line: key" at fault;
// nothing when it is empty), then quote the text (boundedQuote, core/common/quote.h):
//   "--nees-every: 'x' is not an integer"
//   "--duration: 1e+300 is out of range [0.001, 86400]"
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/common/expected.h"

namespace canopy {

// A finite decimal number in [lo, hi] (decimal or exponent notation; a leading '+' is allowed,
// blanks are not).
Expected<double> parseDouble(std::string_view text, std::string_view what,
                             double lo = -1.7976931348623157e308,
                             double hi = 1.7976931348623157e308);

// A decimal integer in [lo, hi].
Expected<std::int64_t> parseInteger(std::string_view text, std::string_view what,
                                    std::int64_t lo = INT64_MIN, std::int64_t hi = INT64_MAX);

}  // namespace canopy
