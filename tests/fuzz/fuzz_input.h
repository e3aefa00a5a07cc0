// The fuzz targets' common part: the readers take file paths, so each input is written to a
// file of this process first (one per target name, rewritten for every input).
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

namespace canopy::fuzz {

// A folder of this process under the temp folder, removed at exit.
class InputDir {
 public:
  InputDir()
      : path_(std::filesystem::temp_directory_path() /
              ("canopy_fuzz_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path_);
  }
  ~InputDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  InputDir(const InputDir&) = delete;
  InputDir& operator=(const InputDir&) = delete;
  std::string file(const char* name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline std::string writeInputFile(const std::uint8_t* data, std::size_t size, const char* name) {
  static const InputDir dir;
  const std::string path = dir.file(name);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  // The harness, not the reader, failed: stop the run loudly.
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  if (std::fclose(f) != 0) std::abort();
  return path;
}

}  // namespace canopy::fuzz
