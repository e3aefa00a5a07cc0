// canopy_evaluate as a user runs it: usage and errors with exit codes, the JSON summary on
// stdout, the --out folder.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "datasets/evaluation/trajectory_io.h"
#include "tests/evaluation/eval_test_util.h"

#ifndef CANOPY_EVALUATE_BIN
#error "CANOPY_EVALUATE_BIN (path of canopy_evaluate) is not defined"
#endif

namespace canopy::eval {
namespace {

struct ToolRun {
  int exit_code = -1;
  std::string out;  // stdout and stderr
};

ToolRun run(const std::string& args) {
  ToolRun r;
  const std::string cmd = std::string(CANOPY_EVALUATE_BIN) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), pipe)) > 0) r.out.append(buf, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class EvaluateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder per test and process: ctest runs the cases in parallel.
    dir_ = std::filesystem::temp_directory_path() /
           ("canopy_evaluate_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    const Trajectory gt = test::wobblyHelix(200);
    Trajectory est;
    for (std::size_t k = 0; k < gt.size(); ++k) {
      est.add(gt.t_ns[k], test::unalign(gt.T_w_b[k], Rot3::fromYawPitchRoll(1.0, 0, 0),
                                        Eigen::Vector3d(0.5, -0.5, 0.2), 1.0));
    }
    gt_ = (dir_ / "gt.csv").string();
    est_ = (dir_ / "est.txt").string();
    ASSERT_TRUE(writeTrajectory(gt, gt_, TrajectoryFormat::kEurocCsv).isOk());
    ASSERT_TRUE(writeTrajectory(est, est_, TrajectoryFormat::kTum).isOk());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path dir_;
  std::string gt_, est_;
};

TEST_F(EvaluateCli, UsageAndBadArguments) {
  ToolRun r = run("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("usage: canopy_evaluate --groundtruth FILE --estimate FILE"),
            std::string::npos);
  r = run("");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("both --groundtruth FILE and --estimate FILE are required"),
            std::string::npos)
      << r.out;
  r = run("--groundtruth " + gt_ + " --estimate " + est_ + " --align 6dof");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--align must be se3, posyaw, sim3 or none, not '6dof'"), std::string::npos)
      << r.out;
  r = run("--groundtruth " + gt_ + " --bogus 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("unknown option '--bogus'"), std::string::npos) << r.out;
  r = run("--groundtruth");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("option --groundtruth needs a value"), std::string::npos) << r.out;
  r = run("--groundtruth " + gt_ + " --estimate " + est_ + " --align-frames 0");
  EXPECT_EQ(r.exit_code, 2);
}

TEST_F(EvaluateCli, NumbersAreStrict) {
  // strtod took these: NaN and infinity made the offset and tolerance undefined int64 casts.
  for (const char* bad :
       {"--offset-ms nan", "--offset-ms inf", "--max-dt-ms 1e300", "--max-dt-ms -1",
        "--align-frames 2.5", "--align-frames 1e3", "--rpe-lengths 10,nan", "--offset-ms 5ms"}) {
    const ToolRun r = run("--groundtruth " + gt_ + " --estimate " + est_ + " " + bad);
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.out;
    const std::string flag = std::string(bad).substr(0, std::string(bad).find(' '));
    EXPECT_NE(r.out.find(flag + ": '"), std::string::npos) << bad << ": " << r.out;
  }
}

TEST_F(EvaluateCli, RepeatedTimestampsAreDroppedWithAWarning) {
  // As evo does (the TUM RGB-D ground truth repeats stamps); --strict-timestamps refuses them.
  std::ifstream in(est_);
  std::string header, first, rest;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, rest, '\0');
  const std::string repeated = (dir_ / "repeated.txt").string();
  std::ofstream(repeated) << header << "\n" << first << "\n" << first << "\n" << rest;
  ToolRun r = run("--groundtruth " + gt_ + " --estimate " + repeated);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("warning: estimate " + repeated +
                       ": 1 repeated timestamps dropped (first at line 3)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("\"pairs\": 200"), std::string::npos) << r.out;
  r = run("--strict-timestamps --groundtruth " + gt_ + " --estimate " + repeated);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("repeated.txt:3:"), std::string::npos) << r.out;
}

TEST_F(EvaluateCli, ReportNeverOverwritesAnInput) {
  // --out DIR writes DIR/summary.json and DIR/aligned_estimate.txt: refused when those are the
  // inputs, and the input is left as it was.
  const std::string est_in_out = (dir_ / "aligned_estimate.txt").string();
  std::filesystem::copy_file(est_, est_in_out);
  const ToolRun r =
      run("--groundtruth " + gt_ + " --estimate " + est_in_out + " --out " + dir_.string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("would overwrite an input file"), std::string::npos) << r.out;
  std::ifstream a(est_), b(est_in_out);
  const std::string ta((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
  const std::string tb((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
  EXPECT_EQ(ta, tb);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "summary.json"));
}

TEST_F(EvaluateCli, FileErrorsNameTheFile) {
  ToolRun r = run("--groundtruth " + gt_ + " --estimate " + (dir_ / "missing.txt").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("missing.txt: cannot open"), std::string::npos) << r.out;
  const std::string bad = (dir_ / "bad.txt").string();
  std::ofstream(bad) << "# t x y z qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n";
  r = run("--groundtruth " + gt_ + " --estimate " + bad);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("bad.txt:3:"), std::string::npos) << r.out;
  // No overlap in time.
  r = run("--groundtruth " + gt_ + " --estimate " + est_ + " --offset-ms 100000");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("0 of 200 estimate poses"), std::string::npos) << r.out;
}

TEST_F(EvaluateCli, PrintsJsonAndWritesTheReport) {
  const std::filesystem::path out = dir_ / "report";
  const ToolRun r =
      run("--groundtruth " + gt_ + " --estimate " + est_ + " --align posyaw --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* key :
       {"\"ate_rmse_m\": ", "\"ate_mean_m\": ", "\"ate_median_m\": ", "\"ate_max_m\": ",
        "\"pairs\": 200", "\"align\": \"posyaw\"", "\"rpe\": ["}) {
    EXPECT_NE(r.out.find(key), std::string::npos) << key << " in " << r.out;
  }
  // The yaw-and-shift estimate aligns exactly: an error at the file-precision level.
  const std::size_t at = r.out.find("\"ate_rmse_m\": ") + 14;
  EXPECT_LT(std::stod(r.out.substr(at)), 1e-7) << r.out;
  for (const char* f : {"summary.json", "errors.csv", "trajectory_top.svg", "error_over_time.svg",
                        "aligned_estimate.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  }
}

}  // namespace
}  // namespace canopy::eval
