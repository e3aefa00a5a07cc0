// Line-oriented text helpers shared by the EuRoC / TUM readers and writers: a reader that
// hands out one data row at a time with its line number (streaming: one line in memory),
// exact number parsing, and shortest round-trip number formatting.
#pragma once

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/common/expected.h"
#include "core/common/status.h"

namespace canopy::datasets::detail {

class CsvLineReader {
 public:
  enum class Separator { kComma, kWhitespace };

  // kNotFound when `path` does not exist, kIoError when it cannot be opened.
  static Expected<CsvLineReader> open(const std::string& path, Separator separator);

  // Splits the next data line into `fields` (trimmed of blanks; views into the reader's line
  // buffer, valid until the next call). Blank lines and lines starting with '#' are skipped.
  // False at the end of the file.
  bool nextRow(std::vector<std::string_view>* fields);

  const std::string& path() const { return path_; }
  int line() const { return line_; }
  // kParseError "path:line: message" for the current line.
  Status error(const std::string& message) const;

 private:
  CsvLineReader(std::string path, Separator separator, std::unique_ptr<std::ifstream> in)
      : path_(std::move(path)), separator_(separator), in_(std::move(in)) {}

  std::string path_;
  Separator separator_;
  std::unique_ptr<std::ifstream> in_;
  std::string text_;
  int line_ = 0;
};

// Whole-field parses: false on anything but one number (leading '+' allowed).
bool parseInt64(std::string_view field, std::int64_t* value);
bool parseDouble(std::string_view field, double* value);
// Seconds as printed in TUM files ("1403715273.262142976", "1.4e9") to nanoseconds. Plain
// decimals are converted digit by digit, so nanosecond stamps survive exactly.
bool parseSecondsToNs(std::string_view field, std::int64_t* t_ns);

// Appends the shortest text that reads back as exactly `value` ("nan" for NaN).
void appendDouble(std::string* out, double value);
void appendInt(std::string* out, std::int64_t value);

// A text file written through a buffer; errors name the file.
class TextFileWriter {
 public:
  // Creates the parent folders as needed.
  static Expected<TextFileWriter> create(const std::string& path);

  std::string& buffer() { return buffer_; }
  // Writes the buffer out once it is large (call after each row).
  Status maybeFlush();
  // Flushes and closes; the file is complete only once this returned ok.
  Status close();
  const std::string& path() const { return path_; }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  TextFileWriter(std::string path, std::FILE* file) : path_(std::move(path)), file_(file) {}
  Status flush();

  std::string path_;
  std::unique_ptr<std::FILE, FileCloser> file_;
  std::string buffer_;
};

// Writes a whole small text file (sensor.yaml).
Status writeTextFile(const std::string& path, const std::string& text);

}  // namespace canopy::datasets::detail
