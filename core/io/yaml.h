// YAML files (EuRoC's and Kalibr's sensor.yaml, Canopy's config/) read through yaml-cpp into
// a tree of YamlNodes that keep each node's line and key path. EuRoC's and OpenCV's leading
// "%YAML:1.0" line, which YAML parsers reject, is accepted; tags ("!!opencv-matrix") are
// ignored. A document must be a map (or empty); duplicate keys, several documents, nesting
// deeper than 64 levels, or more than 2^16 nodes once aliases are expanded are a kParseError
// naming the file and line. yaml-cpp is included by yaml.cc only.
//
// Lookups report errors that name the file, the line and the key path, e.g.
//   "ParseError: imu0/sensor.yaml:7: gyroscope_noise_density: 'abc' is not a number".
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/common/expected.h"
#include "core/common/status.h"

namespace canopy::io {

class YamlNode {
 public:
  enum class Kind { kNull, kScalar, kSequence, kMap };

  Kind kind() const { return kind_; }
  bool isMap() const { return kind_ == Kind::kMap; }
  bool isSequence() const { return kind_ == Kind::kSequence; }
  bool isScalar() const { return kind_ == Kind::kScalar; }
  int line() const { return line_; }  // 1-based line where the node starts
  // The key path from the document root, e.g. "T_BS/data" (empty for the root).
  const std::string& path() const { return path_; }

  // Map: the child named `key`, or nullptr (also when this is not a map).
  const YamlNode* find(std::string_view key) const;
  // Map entries in file order; sequence items; scalar text (unquoted).
  const std::vector<std::pair<std::string, YamlNode>>& entries() const { return entries_; }
  const std::vector<YamlNode>& items() const { return items_; }
  const std::string& scalar() const { return scalar_; }

 private:
  friend class YamlBuilder;
  Kind kind_ = Kind::kNull;
  int line_ = 0;
  std::string path_;
  std::string scalar_;
  std::vector<std::pair<std::string, YamlNode>> entries_;
  std::vector<YamlNode> items_;
};

class YamlDocument {
 public:
  // `source_name` (usually the path) is used in error messages.
  static Expected<YamlDocument> parse(std::string_view text, std::string source_name);
  static Expected<YamlDocument> load(const std::string& path);

  const YamlNode& root() const { return root_; }
  const std::string& sourceName() const { return source_; }

  // Typed lookups of `key` in map `node` (the root when omitted). Missing key: kNotFound;
  // wrong kind, unparsable or non-finite number ("nan", "inf"): kParseError. Both name file,
  // line and key path.
  Expected<double> getDouble(std::string_view key) const { return getDouble(root_, key); }
  Expected<double> getDouble(const YamlNode& node, std::string_view key) const;
  // An integer in [lo, hi] (out of it: kParseError, never narrowed; e.g. int limits for an
  // int setting).
  Expected<long long> getInt(const YamlNode& node, std::string_view key,
                             long long lo = std::numeric_limits<long long>::min(),
                             long long hi = std::numeric_limits<long long>::max()) const;
  Expected<bool> getBool(const YamlNode& node, std::string_view key) const;
  Expected<std::string> getString(const YamlNode& node, std::string_view key) const;
  // A sequence of numbers; `expected_size` ≥ 0 also checks its length.
  Expected<std::vector<double>> getDoubles(const YamlNode& node, std::string_view key,
                                           int expected_size = -1) const;
  // A matrix written as {rows: r, cols: c, data: [row-major r*c numbers]} (EuRoC's T_BS),
  // or as a flow/block sequence of rows ([[..], [..]], Kalibr's T_cam_imu). The size must
  // be rows x cols.
  Expected<Eigen::MatrixXd> getMatrix(const YamlNode& node, std::string_view key, int rows,
                                      int cols) const;
  // Value of `key` if present, else `fallback` (errors only for a present but bad value).
  Expected<double> getDoubleOr(const YamlNode& node, std::string_view key, double fallback) const;

  // "file:line: path: message" for errors of the caller's own checks (e.g. a value ≤ 0).
  Status error(const YamlNode& node, std::string_view message,
               StatusCode code = StatusCode::kInvalidArgument) const;

 private:
  YamlNode root_;
  std::string source_;
};

}  // namespace canopy::io
