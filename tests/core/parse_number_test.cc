// Strict numbers from users (core/common/parse_number.h) and the yaml reader's numbers: a text
// that is not one finite number in range is an error naming the flag or file:line: key, never
// a silent 0, NaN or truncated int. Each case would pass today's atoi/strtod code wrongly.
#include "core/common/parse_number.h"

#include <gtest/gtest.h>

#include <climits>
#include <filesystem>
#include <string>

#include "core/io/yaml.h"

namespace canopy {
namespace {

void expectError(const Status& st, const std::string& part) {
  EXPECT_FALSE(st.isOk());
  EXPECT_NE(st.message().find(part), std::string::npos) << st.message();
}

TEST(ParseNumber, AcceptsPlainNumbers) {
  EXPECT_EQ(*parseDouble("2.5", "--x"), 2.5);
  EXPECT_EQ(*parseDouble("+1e-3", "--x"), 1e-3);
  EXPECT_EQ(*parseDouble("-7", "--x"), -7.0);
  EXPECT_EQ(*parseInteger("42", "--n"), 42);
  EXPECT_EQ(*parseInteger("-1", "--n", -1, 5), -1);
  EXPECT_EQ(*parseInteger("+3", "--n"), 3);
}

TEST(ParseNumber, RefusesWhatAtoiAndStrtodAccept) {
  expectError(parseDouble("nan", "--duration").status(), "--duration: 'nan' is not a finite");
  expectError(parseDouble("inf", "--duration").status(), "'inf' is not a finite number");
  expectError(parseDouble("-infinity", "--d").status(), "not a finite number");
  expectError(parseDouble("1e999", "--d").status(), "'1e999' is not a finite number");
  expectError(parseDouble("", "--d").status(), "--d: '' is not a number");
  expectError(parseDouble("3x", "--d").status(), "'3x' is not a number");
  expectError(parseDouble(" 3", "--d").status(), "is not a number");
  expectError(parseDouble("0x10", "--d").status(), "is not a number");
  expectError(parseInteger("abc", "--nees-every").status(),
              "--nees-every: 'abc' is not an integer");
  expectError(parseInteger("2.5", "--n").status(), "'2.5' is not an integer");
  expectError(parseInteger("1e3", "--n").status(), "'1e3' is not an integer");
  expectError(parseInteger("12abc", "--n").status(), "is not an integer");
}

TEST(ParseNumber, RangesAndNoNarrowing) {
  expectError(parseInteger("4294967297", "--n", INT_MIN, INT_MAX).status(),
              "--n: '4294967297' is out of range [-2147483648, 2147483647]");
  expectError(parseInteger("99999999999999999999", "--n").status(), "is out of range");
  expectError(parseDouble("1e300", "--duration", 0.001, 3600).status(),
              "--duration: '1e300' is out of range [0.001, 3600]");
  expectError(parseDouble("-1", "--d", 0, 1).status(), "out of range");
  // The quoted text is bounded.
  const Status long_text = parseDouble(std::string(500, '7') + "x", "--d").status();
  EXPECT_LT(long_text.message().size(), 80u) << long_text.message();
}

io::YamlDocument parseYaml(const std::string& text) {
  Expected<io::YamlDocument> doc = io::YamlDocument::parse(text, "cfg.yaml");
  EXPECT_TRUE(doc.isOk()) << doc.status().toString();
  return doc.isOk() ? *doc : io::YamlDocument();
}

TEST(ParseNumber, YamlRefusesNonFiniteNumbersWithLineAndKey) {
  const io::YamlDocument doc =
      parseYaml("a: 1\nb: nan\nc: [1, inf]\nT:\n  data: [0, -inf]\nd: 1e400\n");
  EXPECT_EQ(*doc.getDouble("a"), 1.0);
  expectError(doc.getDouble("b").status(), "cfg.yaml:2: b: 'nan' is not a finite number");
  expectError(doc.getDoubles(doc.root(), "c").status(), "cfg.yaml:3: c[1]: 'inf' is not a finite");
  expectError(doc.getDoubles(*doc.root().find("T"), "data").status(), "cfg.yaml:5: T/data[1]");
  expectError(doc.getDouble("d").status(), "cfg.yaml:6: d: '1e400' is not a finite number");
}

TEST(ParseNumber, YamlIntegersAreNotNarrowed) {
  const io::YamlDocument doc = parseYaml("n: 4294967297\nm: 7\nx: 2.0\n");
  EXPECT_EQ(*doc.getInt(doc.root(), "n"), 4294967297LL);
  expectError(doc.getInt(doc.root(), "n", INT_MIN, INT_MAX).status(),
              "cfg.yaml:1: n: '4294967297' is out of range");
  EXPECT_EQ(*doc.getInt(doc.root(), "m", INT_MIN, INT_MAX), 7);
  expectError(doc.getInt(doc.root(), "x").status(), "cfg.yaml:3: x: '2.0' is not an integer");
}

TEST(ParseNumber, YamlFolderIsAnErrorNotAnEmptyDocument) {
  const std::string dir = ::testing::TempDir() + "canopy_yaml_folder";
  std::filesystem::create_directories(dir);
  const Expected<io::YamlDocument> doc = io::YamlDocument::load(dir);
  ASSERT_FALSE(doc.isOk());
  EXPECT_EQ(doc.status().code(), StatusCode::kIoError);
  expectError(doc.status(), dir + ": is a folder, not a file");
}

}  // namespace
}  // namespace canopy
