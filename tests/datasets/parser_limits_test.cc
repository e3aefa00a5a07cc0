// The parsers' bounds against hostile input (issue 15): nesting deeper than the yaml reader
// allows is a clear error (not a stack overflow), and an error quotes at most a few dozen
// characters of the field it refuses, however long that field is, with control bytes
// escaped. Each case feeds a field of 100 000 characters and checks the message's length.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "core/common/quote.h"
#include "core/io/yaml.h"
#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/sensor_yaml.h"
#include "datasets/g2o/g2o_reader.h"
#include "tests/support/file_fixture.h"

namespace canopy {
namespace {

// A message that names the file and line, and quotes a bounded part of a huge field.
constexpr std::size_t kMaxMessage = 300;
const std::string kHuge(100000, 'x');

using ParserLimits = test::FileTest;

void expectBoundedError(const Status& s, const std::string& where, const std::string& what) {
  EXPECT_EQ(s.code(), StatusCode::kParseError) << s.toString().substr(0, 500);
  EXPECT_LE(s.message().size(), kMaxMessage) << s.toString().substr(0, 500);
  EXPECT_NE(s.message().find(where), std::string::npos) << s.toString().substr(0, 500);
  EXPECT_NE(s.message().find(what), std::string::npos) << s.toString().substr(0, 500);
}

TEST(Quoted, ShortTextWholeLongTextCutWithItsLength) {
  EXPECT_EQ(boundedQuote("abc"), "'abc'");
  EXPECT_EQ(boundedQuote(""), "''");
  EXPECT_EQ(boundedQuote(std::string(kMaxQuotedChars, 'a')),
            "'" + std::string(kMaxQuotedChars, 'a') + "'");
  EXPECT_EQ(boundedQuote(std::string(kMaxQuotedChars + 1, 'a')),
            "'" + std::string(kMaxQuotedChars, 'a') + "...' (41 chars)");
  EXPECT_EQ(boundedQuote(std::string("a\nb\0c\x9f", 6)), "'a\\x0ab\\x00c\\x9f'");
}

TEST(ParserLimitsYaml, DeepFlowNestingIsAnError) {
  const std::string deep = "a: " + std::string(100000, '[') + std::string(100000, ']') + "\n";
  const Expected<io::YamlDocument> doc = io::YamlDocument::parse(deep, "deep.yaml");
  ASSERT_FALSE(doc.isOk());
  expectBoundedError(doc.status(), "deep.yaml:1", "nesting deeper than 64 levels");
}

TEST(ParserLimitsYaml, DeepBlockNestingIsAnError) {
  std::string deep;
  for (int level = 0; level < 1000; ++level) deep += std::string(level, ' ') + "k:\n";
  const Expected<io::YamlDocument> doc = io::YamlDocument::parse(deep, "deep.yaml");
  ASSERT_FALSE(doc.isOk());
  expectBoundedError(doc.status(), "deep.yaml:", "nesting deeper than 64 levels");

  std::string dashes;
  for (int level = 0; level < 10000; ++level) dashes += "- ";
  const Expected<io::YamlDocument> items = io::YamlDocument::parse(dashes + "a: 1\n", "seq.yaml");
  ASSERT_FALSE(items.isOk());
  expectBoundedError(items.status(), "seq.yaml:1", "nesting deeper than 64 levels");
}

// Deeper than Canopy's bound but within yaml-cpp's own (2000 levels): refused when the tree is
// copied.
TEST(ParserLimitsYaml, NestingBeyondCanopysBoundIsAnError) {
  const std::string deep = "a: " + std::string(100, '[') + std::string(100, ']') + "\n";
  const Expected<io::YamlDocument> doc = io::YamlDocument::parse(deep, "deep.yaml");
  ASSERT_FALSE(doc.isOk());
  expectBoundedError(doc.status(), "deep.yaml:1", "nesting deeper than 64 levels");
}

// "Billion laughs": each alias repeats the one before ten times; copied, 10^9 nodes.
TEST(ParserLimitsYaml, ExponentialAliasesAreAnError) {
  std::string text = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 9; ++i) {
    const std::string prev = "*a" + std::to_string(i - 1);
    text += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [" + prev;
    for (int k = 1; k < 10; ++k) text += ", " + prev;
    text += "]\n";
  }
  const Expected<io::YamlDocument> doc = io::YamlDocument::parse(text, "laughs.yaml");
  ASSERT_FALSE(doc.isOk());
  expectBoundedError(doc.status(), "laughs.yaml:", "nodes (aliases expanded)");
}

TEST(ParserLimitsYaml, NestingWithinTheBoundParses) {
  const std::string nested = "a: " + std::string(30, '[') + "1" + std::string(30, ']') + "\n";
  EXPECT_TRUE(io::YamlDocument::parse(nested, "ok.yaml").isOk());
}

TEST(ParserLimitsYaml, HugeFieldsAreQuotedBounded) {
  const Expected<io::YamlDocument> no_colon = io::YamlDocument::parse(kHuge + "\n", "a.yaml");
  ASSERT_FALSE(no_colon.isOk());
  expectBoundedError(no_colon.status(), "a.yaml:1", "(100000 chars)");

  // YAML bounds a plain key to 1024 characters (a longer one is yaml-cpp's "illegal map
  // value"); keys within that bound are quoted bounded.
  const std::string long_key(1000, 'k');
  EXPECT_EQ(io::YamlDocument::parse(kHuge + ": 1\n", "k.yaml").status().code(),
            StatusCode::kParseError);
  const Expected<io::YamlDocument> dup =
      io::YamlDocument::parse(long_key + ": 1\n" + long_key + ": 2\n", "d.yaml");
  ASSERT_FALSE(dup.isOk());
  expectBoundedError(dup.status(), "d.yaml:2", "duplicate key");

  // A long key path and a long value in a lookup's error.
  const Expected<io::YamlDocument> doc =
      io::YamlDocument::parse(long_key + ":\n  rate_hz: " + kHuge + "\n", "r.yaml");
  ASSERT_TRUE(doc.isOk()) << doc.status().toString().substr(0, 500);
  const io::YamlNode* parent = doc->root().find(long_key);
  ASSERT_NE(parent, nullptr);
  const Expected<double> rate = doc->getDouble(*parent, "rate_hz");
  ASSERT_FALSE(rate.isOk());
  expectBoundedError(rate.status(), "r.yaml:2", "is not a number");
  const Expected<double> missing = doc->getDouble(*parent, "missing");
  ASSERT_FALSE(missing.isOk());
  EXPECT_LE(missing.status().message().size(), kMaxMessage);
}

// The status of the first next() of a reader that opened.
template <class Reader, class Row>
Status firstRow(Expected<Reader> opened) {
  if (!opened.isOk()) return opened.status();
  Reader reader = std::move(opened).value();
  Row row;
  const Expected<bool> got = reader.next(&row);
  return got.isOk() ? Status::ok() : got.status();
}

TEST_F(ParserLimits, EurocCsvQuotesBounded) {
  using datasets::ImuCsvReader;
  expectBoundedError(firstRow<ImuCsvReader, datasets::ImuSample>(
                         ImuCsvReader::open(write("imu.csv", kHuge + ",0,0,0,0,0,0\n"))),
                     "imu.csv:1", "is not an integer");
  expectBoundedError(firstRow<ImuCsvReader, datasets::ImuSample>(
                         ImuCsvReader::open(write("imu2.csv", "1,0,0," + kHuge + ",0,0,0\n"))),
                     "imu2.csv:1", "column 4");
}

TEST_F(ParserLimits, TracksQuotesBounded) {
  using datasets::TracksCsvReader;
  expectBoundedError(firstRow<TracksCsvReader, datasets::StereoFrame>(
                         TracksCsvReader::open(write("tracks.csv", "1," + kHuge + ",1,2,3,2\n"))),
                     "tracks.csv:1", "track_id");
  expectBoundedError(firstRow<TracksCsvReader, datasets::StereoFrame>(TracksCsvReader::open(
                         write("tracks2.csv", "1,0,1,2,nan(" + kHuge + ",2\n"))),
                     "tracks2.csv:1", "column 5");
}

TEST_F(ParserLimits, SensorYamlQuotesBounded) {
  const Expected<datasets::StereoTracksCalibration> calib =
      datasets::readStereoTracksYaml(write("sensor.yaml", "sensor_type: " + kHuge + "\n"));
  ASSERT_FALSE(calib.isOk());
  EXPECT_LE(calib.status().message().size(), kMaxMessage) << calib.status().toString().size();
  EXPECT_NE(calib.status().message().find("expected 'stereo_tracks'"), std::string::npos);
}

// Found by fuzz_sensor_yaml: the resolution was converted to int before its range was
// checked (undefined for 1e300 or NaN; UBSan: float-cast-overflow). A NaN is refused by the
// yaml reader itself (no number may be non-finite), the others by the resolution's range.
TEST_F(ParserLimits, ResolutionOutsideIntRangeIsAnError) {
  const std::string tracks_yaml =
      "sensor_type: stereo_tracks\nT_BS:\n  cols: 4\n  rows: 4\n"
      "  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\nrate_hz: 20\n"
      "intrinsics: [400, 400, 320, 240]\nbaseline: 0.1\nresolution: ";
  for (const char* resolution : {"[1e300, 480]", "[640, nan]", "[-3e9, 480]", "[640.5, 480]"}) {
    const Expected<datasets::StereoTracksCalibration> calib =
        datasets::readStereoTracksYaml(write("tracks.yaml", tracks_yaml + resolution + "\n"));
    ASSERT_FALSE(calib.isOk()) << resolution;
    const std::string expected = std::string(resolution).find("nan") != std::string::npos
                                     ? "tracks.yaml:9: resolution[1]: 'nan' is not a finite number"
                                     : "resolution: must be two whole numbers of pixels";
    EXPECT_NE(calib.status().message().find(expected), std::string::npos)
        << calib.status().toString();
  }
  const Expected<datasets::StereoTracksCalibration> ok =
      datasets::readStereoTracksYaml(write("ok.yaml", tracks_yaml + "[640, 480]\n"));
  ASSERT_TRUE(ok.isOk()) << ok.status().toString();
  EXPECT_EQ(ok->width, 640);
  EXPECT_EQ(ok->height, 480);

  const Expected<datasets::CameraSensorInfo> camera = datasets::readCameraSensorYaml(write(
      "cam.yaml",
      "T_BS:\n  cols: 4\n  rows: 4\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"
      "rate_hz: 20\nresolution: [752, 1e300]\ncamera_model: pinhole\n"
      "intrinsics: [458, 457, 367, 248]\ndistortion_model: radtan\n"
      "distortion_coefficients: [0, 0, 0, 0]\n"));
  ASSERT_FALSE(camera.isOk());
  EXPECT_NE(camera.status().message().find("cam.yaml:"), std::string::npos);
  EXPECT_NE(camera.status().message().find("resolution"), std::string::npos);
}

// An id beyond a Key's 56-bit index used to alias a small one (X(2^56) == X(0)).
TEST(ParserLimitsG2o, IdsBeyondTheKeyRangeAreErrors) {
  std::istringstream vertex("VERTEX_SE3:QUAT 72057594037927936 0 0 0 0 0 0 1\n");
  const Expected<PoseGraph3d> a = parseG2o3d(vertex, "v.g2o");
  ASSERT_FALSE(a.isOk());
  expectBoundedError(a.status(), "v.g2o:1", "0 to 2^56-1");

  std::istringstream edge(
      "EDGE_SE3:QUAT 0 72057594037927936 1 0 0 0 0 0 1 "
      "1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n");
  const Expected<PoseGraph3d> b = parseG2o3d(edge, "e.g2o");
  ASSERT_FALSE(b.isOk());
  expectBoundedError(b.status(), "e.g2o:1", "0 to 2^56-1");

  std::istringstream largest("VERTEX_SE3:QUAT 72057594037927935 0 0 0 0 0 0 1\n");
  EXPECT_TRUE(parseG2o3d(largest, "ok.g2o").isOk());
}

TEST(ParserLimitsG2o, RecordNamesQuotedBounded) {
  std::istringstream unknown(kHuge + " 1 2 3\n");
  const Expected<PoseGraph3d> a = parseG2o3d(unknown, "a.g2o");
  ASSERT_FALSE(a.isOk());
  expectBoundedError(a.status(), "a.g2o:1", "unknown record");

  std::istringstream planar("VERTEX_SE2" + kHuge + " 1 2 3\n");
  const Expected<PoseGraph3d> b = parseG2o3d(planar, "b.g2o");
  ASSERT_FALSE(b.isOk());
  expectBoundedError(b.status(), "b.g2o:1", "2D record");
}

}  // namespace
}  // namespace canopy
