// Where tests find third-party data (STYLE.md §6): below the folder given by the CMake cache
// variable CANOPY_DATA_DIR (default ../shared/data), passed to the tests as the compile
// definition of the same name. Tests that need data skip, never fail, when it is absent:
//
//   TEST(EurocReader, ReadsMh01) {
//     CANOPY_SKIP_IF_NO_DATA("euroc/MH_01_easy/mav0/imu0/data.csv");
//     const std::string path = canopy::test::dataPath("euroc/MH_01_easy/mav0/imu0/data.csv");
//     ...
//   }
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <system_error>

#ifndef CANOPY_DATA_DIR
#error "CANOPY_DATA_DIR is not defined: link the test against canopy_test_support"
#endif

namespace canopy::test {

// The data folder itself, as configured.
inline std::string dataDir() { return CANOPY_DATA_DIR; }

// CANOPY_DATA_DIR/relative (an empty `relative` gives the folder itself).
inline std::string dataPath(const std::string& relative) {
  std::string dir = dataDir();
  if (relative.empty()) return dir;
  if (!dir.empty() && dir.back() != '/') dir.push_back('/');
  return dir + relative;
}

// True when the file or folder exists (errors such as permissions count as absent).
inline bool dataExists(const std::string& relative) {
  std::error_code ec;
  return std::filesystem::exists(dataPath(relative), ec) && !ec;
}

}  // namespace canopy::test

// Skips the current test, with a message naming the missing path and how to provide it,
// when CANOPY_DATA_DIR/relative_path does not exist. Use at the top of a TEST body.
#define CANOPY_SKIP_IF_NO_DATA(relative_path)                                                  \
  do {                                                                                         \
    const std::string canopy_data_relative_ = (relative_path);                                 \
    if (!::canopy::test::dataExists(canopy_data_relative_)) {                                  \
      GTEST_SKIP() << "test data not found: " << ::canopy::test::dataPath(canopy_data_relative_) \
                   << " (set the CMake cache variable CANOPY_DATA_DIR to the data folder, "    \
                   << "currently \"" << ::canopy::test::dataDir() << "\")";                   \
    }                                                                                          \
  } while (false)
