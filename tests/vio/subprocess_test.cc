// vio/tools/subprocess.h: finding a program next to this executable or on PATH, and running
// one with its exit status checked.
#include "vio/tools/subprocess.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace canopy::vio {
namespace {

namespace fs = std::filesystem;

TEST(Subprocess, ExitStatusZeroIsOk) {
  EXPECT_TRUE(runProgram({"/bin/sh", "-c", "exit 0"}).isOk());
}

TEST(Subprocess, NonZeroExitNamesTheCommandAndTheStatus) {
  const Status st = runProgram({"/bin/sh", "-c", "exit 3"});
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("/bin/sh -c exit 3"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("exited with status 3"), std::string::npos) << st.message();
}

TEST(Subprocess, DeathBySignalIsReported) {
  const Status st = runProgram({"/bin/sh", "-c", "kill -9 $$"});
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("killed by signal 9"), std::string::npos) << st.message();
}

TEST(Subprocess, MissingProgramIsNotFound) {
  const Status st = runProgram({"/nonexistent/canopy_no_such_program", "--flag"});
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("/nonexistent/canopy_no_such_program --flag"), std::string::npos)
      << st.message();
  EXPECT_EQ(runProgram({}).code(), StatusCode::kInvalidArgument);
}

// Arguments go through unchanged (no shell: spaces and quotes are not interpreted).
TEST(Subprocess, ArgumentsAreNotInterpretedByAShell) {
  EXPECT_TRUE(runProgram({"/bin/sh", "-c", "[ \"$1\" = 'a b;c' ]", "sh", "a b;c"}).isOk());
}

TEST(Subprocess, FindsProgramsOnPathAndSaysWhereItLooked) {
  Expected<std::string> sh = findProgram("sh");
  ASSERT_TRUE(sh.isOk()) << sh.status().toString();
  EXPECT_EQ(fs::path(*sh).filename(), "sh");
  Expected<std::string> none = findProgram("canopy_no_such_program");
  ASSERT_FALSE(none.isOk());
  EXPECT_EQ(none.status().code(), StatusCode::kNotFound);
  EXPECT_NE(none.status().message().find("canopy_no_such_program"), std::string::npos);
  EXPECT_NE(none.status().message().find("PATH"), std::string::npos);
}

}  // namespace
}  // namespace canopy::vio
