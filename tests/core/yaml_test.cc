// The yaml reader (yaml-cpp behind core/io/yaml.h): the constructs calibration files use, its
// errors (file, line, key path), and every yaml file of the real data folder.
#include "core/io/yaml.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "tests/support/data_path.h"

namespace canopy::io {
namespace {

YamlDocument parseOk(const std::string& text) {
  Expected<YamlDocument> doc = YamlDocument::parse(text, "test.yaml");
  EXPECT_TRUE(doc.isOk()) << doc.status().toString();
  return doc.isOk() ? *doc : YamlDocument();
}

TEST(Yaml, EurocSensorFile) {
  const YamlDocument doc = parseOk(
      "%YAML:1.0\n"
      "#Default imu sensor yaml file\n"
      "sensor_type: imu\n"
      "comment: VI-Sensor IMU (ADIS16448)\n"
      "\n"
      "T_BS:\n"
      "  cols: 4\n"
      "  rows: 4\n"
      "  data: [1.0, 0.0, 0.0, 0.5,\n"
      "         0.0, 1.0, 0.0, 0.0,\n"
      "         0.0, 0.0, 1.0, 0.0,\n"
      "         0.0, 0.0, 0.0, 1.0]\n"
      "rate_hz: 200\n"
      "gyroscope_noise_density: 1.6968e-04     # [ rad / s / sqrt(Hz) ]\n");
  EXPECT_EQ(*doc.getString(doc.root(), "sensor_type"), "imu");
  EXPECT_EQ(*doc.getString(doc.root(), "comment"), "VI-Sensor IMU (ADIS16448)");
  EXPECT_DOUBLE_EQ(*doc.getDouble("gyroscope_noise_density"), 1.6968e-04);
  EXPECT_EQ(*doc.getInt(doc.root(), "rate_hz"), 200);
  const Expected<Eigen::MatrixXd> T = doc.getMatrix(doc.root(), "T_BS", 4, 4);
  ASSERT_TRUE(T.isOk()) << T.status().toString();
  EXPECT_DOUBLE_EQ((*T)(0, 3), 0.5);
  EXPECT_DOUBLE_EQ((*T)(3, 3), 1.0);
  EXPECT_DOUBLE_EQ((*T)(1, 0), 0.0);
}

TEST(Yaml, KalibrNestedSequencesAndInlineMaps) {
  const YamlDocument doc = parseOk(
      "cam0:\n"
      "  T_imu_cam: # comment after the key\n"
      "    - [1, 0, 0, 0.1]\n"
      "    - [0, 1, 0, 0.2]\n"
      "    - [0, 0, 1, 0.3]\n"
      "    - [0.0, 0.0, 0.0, 1.0]\n"
      "  intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv\n"
      "  rostopic: /cam0/image_raw\n"
      "  name: 'quoted # not a comment'\n"
      "list:\n"
      "- a: 1\n"
      "  b: [2, 3]\n"
      "- plain\n"
      "flow_map: {x: 1, y: [2, 3]}\n"
      "empty:\n");
  const YamlNode* cam0 = doc.root().find("cam0");
  ASSERT_NE(cam0, nullptr);
  const Expected<Eigen::MatrixXd> T = doc.getMatrix(*cam0, "T_imu_cam", 4, 4);
  ASSERT_TRUE(T.isOk()) << T.status().toString();
  EXPECT_DOUBLE_EQ((*T)(2, 3), 0.3);
  EXPECT_EQ(doc.getDoubles(*cam0, "intrinsics", 4)->at(3), 248.375);
  EXPECT_EQ(*doc.getString(*cam0, "rostopic"), "/cam0/image_raw");
  EXPECT_EQ(*doc.getString(*cam0, "name"), "quoted # not a comment");
  const YamlNode* list = doc.root().find("list");
  ASSERT_NE(list, nullptr);
  ASSERT_TRUE(list->isSequence());
  ASSERT_EQ(list->items().size(), 2u);
  EXPECT_EQ(*doc.getInt(list->items()[0], "a"), 1);
  EXPECT_EQ(doc.getDoubles(list->items()[0], "b")->size(), 2u);
  EXPECT_EQ(list->items()[1].scalar(), "plain");
  const YamlNode* flow = doc.root().find("flow_map");
  ASSERT_NE(flow, nullptr);
  EXPECT_EQ(*doc.getDouble(*flow, "x"), 1.0);
  EXPECT_EQ(doc.root().find("empty")->kind(), YamlNode::Kind::kNull);
  EXPECT_DOUBLE_EQ(*doc.getDoubleOr(doc.root(), "absent", 2.5), 2.5);
}

TEST(Yaml, ErrorsNameFileLineAndKey) {
  const YamlDocument doc = parseOk("a:\n  b: abc\n  c: [1, x]\n  d: true\n");
  const YamlNode& a = *doc.root().find("a");
  const Expected<double> b = doc.getDouble(a, "b");
  ASSERT_FALSE(b.isOk());
  EXPECT_EQ(b.status().code(), StatusCode::kParseError);
  EXPECT_NE(b.status().message().find("test.yaml:2: a/b: 'abc' is not a number"), std::string::npos)
      << b.status().message();
  const Expected<std::vector<double>> c = doc.getDoubles(a, "c");
  ASSERT_FALSE(c.isOk());
  EXPECT_NE(c.status().message().find("test.yaml:3: a/c[1]"), std::string::npos)
      << c.status().message();
  const Expected<double> missing = doc.getDouble(a, "zz");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("missing key 'zz' in a"), std::string::npos)
      << missing.status().message();
  EXPECT_TRUE(*doc.getBool(a, "d"));
  EXPECT_EQ(doc.getDoubles(a, "c", 3).status().code(), StatusCode::kParseError);
  EXPECT_EQ(doc.getMatrix(a, "d", 2, 2).status().code(), StatusCode::kParseError);
  const Status user = doc.error(a, "must be positive");
  EXPECT_EQ(user.message(), "test.yaml:1: a: must be positive");
}

TEST(Yaml, MalformedInputIsAParseErrorWithTheLine) {
  struct Case {
    const char* text;
    const char* where;
  };
  // yaml-cpp's messages, with the line (1-based) of where it stopped; Canopy's own checks
  // (duplicates, several documents, a document that is not a map) name theirs.
  const Case cases[] = {
      {"a: 1\n b: 2\n", "test.yaml:2: illegal map value"},
      {"a: 1\na: 2\n", "test.yaml:2: duplicate key 'a'"},
      {"a: [1, 2\n", "end of sequence flow not found"},
      {"a:\n\tb: 1\n", "test.yaml:2:"},
      {"a: 1\n---\nb: 2\n", "test.yaml:3: multiple documents"},
      {"a:\n    b: 1\n  c: 2\n", "test.yaml:3: end of map not found"},
      {"a: *nope\n", "test.yaml:1: the referenced anchor is not defined"},
      {"- 1\n- 2\n", "test.yaml:1: the document is not a map"},
      {"a: 1\n- b\n", "test.yaml:2:"},
      // A ',' where a document's node is expected: yaml-cpp 0.7 allocates without bound on
      // it (found by fuzz_yaml; the inputs are in tests/fuzz/corpus/fuzz_yaml/), so the reader
      // refuses it before yaml-cpp sees it.
      {"---\n,x\n", "test.yaml:2: column 1: unexpected ','"},
      {"[a]\n,x\n", "test.yaml:2: column 1: unexpected ','"},
      {" ,x\n", "test.yaml:1: column 2: unexpected ','"},
      {"!tag ,x\n", "test.yaml:1: column 6: unexpected ','"},
  };
  for (const Case& c : cases) {
    const Expected<YamlDocument> doc = YamlDocument::parse(c.text, "test.yaml");
    ASSERT_FALSE(doc.isOk()) << c.text;
    EXPECT_EQ(doc.status().code(), StatusCode::kParseError) << c.text;
    EXPECT_NE(doc.status().message().find(c.where), std::string::npos)
        << c.text << " -> " << doc.status().message();
  }
  EXPECT_EQ(YamlDocument::load("/nonexistent/x.yaml").status().code(), StatusCode::kIoError);
}

// What the YAML standard has and the hand-written reader before yaml-cpp refused: block
// scalars, anchors and aliases.
TEST(Yaml, BlockScalarsAndAliasesRead) {
  const YamlDocument doc = parseOk("text: |\n  two\n  lines\nbase: &b [1.5, 2]\ncopy: *b\n");
  EXPECT_EQ(*doc.getString(doc.root(), "text"), "two\nlines\n");
  const Expected<std::vector<double>> copy = doc.getDoubles(doc.root(), "copy", 2);
  ASSERT_TRUE(copy.isOk()) << copy.status().toString();
  EXPECT_EQ((*copy)[0], 1.5);
  EXPECT_EQ(doc.root().find("copy")->line(), 5);
}

// Every yaml file in the data folder parses, and the EuRoC sensor files give their numbers.
TEST(YamlRealData, EveryDataFileParses) {
  CANOPY_SKIP_IF_NO_DATA("kimera_micro_euroc/mav0/imu0/sensor.yaml");
  int files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(test::dataDir())) {
    if (entry.path().extension() != ".yaml") continue;
    const Expected<YamlDocument> doc = YamlDocument::load(entry.path().string());
    EXPECT_TRUE(doc.isOk()) << doc.status().toString();
    ++files;
  }
  EXPECT_GT(files, 20);
  const Expected<YamlDocument> imu =
      YamlDocument::load(test::dataPath("kimera_micro_euroc/mav0/imu0/sensor.yaml"));
  ASSERT_TRUE(imu.isOk());
  EXPECT_DOUBLE_EQ(*imu->getDouble("accelerometer_random_walk"), 3.0e-3);
  EXPECT_TRUE(imu->getMatrix(imu->root(), "T_BS", 4, 4).isOk());
  const Expected<YamlDocument> kalibr =
      YamlDocument::load(test::dataPath("openvins_config_euroc/kalibr_imucam_chain.yaml"));
  ASSERT_TRUE(kalibr.isOk());
  const Expected<Eigen::MatrixXd> T =
      kalibr->getMatrix(*kalibr->root().find("cam1"), "T_imu_cam", 4, 4);
  ASSERT_TRUE(T.isOk()) << T.status().toString();
  EXPECT_DOUBLE_EQ((*T)(0, 3), -0.0198435579556);
}

}  // namespace
}  // namespace canopy::io
