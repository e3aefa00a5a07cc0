// The tools as a user runs them, on bad command lines and bad files (issue 15, section 3):
// numbers are strict (no atoi/atof: "nan", "inf", "1e300", "2.5" for an integer are errors
// naming the flag), unknown flags are named, a config that is a folder is an error, outputs
// never go over the inputs, and bad calibration or IMU files are errors naming file, line and
// key. Each run that is refused leaves the files it was given as they were.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

struct ToolRun {
  int exit_code = -1;
  std::string out;  // stdout and stderr
};

ToolRun run(const std::string& program, const std::string& args) {
  ToolRun r;
  const std::string cmd = program + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), pipe)) > 0) r.out.append(buf, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string readFile(const fs::path& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void expectRefused(const ToolRun& r, const std::string& message, int code = 1) {
  EXPECT_EQ(r.exit_code, code) << r.out;
  EXPECT_NE(r.out.find(message), std::string::npos) << "'" << message << "' in:\n" << r.out;
}

// One small simulated sequence for all the cases of a test (3 s, no images).
class ToolsCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("canopy_tools_cli_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    seq_ = dir_ / "seq";
    const ToolRun sim =
        run(CANOPY_SIMULATE_BIN, "--procedural lissajous --duration 3 --out " + seq_.string());
    ASSERT_EQ(sim.exit_code, 0) << sim.out;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string replay(const std::string& args) const {
    return "--dataset " + seq_.string() + " " + args;
  }

  fs::path dir_, seq_;
};

TEST_F(ToolsCli, ReplayFlags) {
  const std::string bin = CANOPY_REPLAY_BIN;
  const std::string out = "--out " + (dir_ / "out").string();
  expectRefused(run(bin, replay(out + " --bogus 3")), "unknown option '--bogus'");
  expectRefused(run(bin, replay(out + " --bogus")), "unknown option '--bogus'");
  expectRefused(run(bin, replay(out + " --nees-every nan")),
                "--nees-every: 'nan' is not an integer");
  expectRefused(run(bin, replay(out + " --nees-every 4294967297")),
                "--nees-every: '4294967297' is out of range");
  expectRefused(run(bin, replay(out + " --nees-every -1")), "is out of range");
  expectRefused(run(bin, replay(out + " --config " + dir_.string())), "is a folder, not a file");
  EXPECT_FALSE(fs::exists(dir_ / "out" / "summary.json"));
}

TEST_F(ToolsCli, ReplayNeverWritesOverItsInputs) {
  const fs::path imu = seq_ / "mav0" / "imu0" / "data.csv";
  const std::string before = readFile(imu);
  for (const char* sub : {"imu0", "tracks0", "state_groundtruth_estimate0", "imu0/run"}) {
    const fs::path out = seq_ / "mav0" / sub;
    expectRefused(run(CANOPY_REPLAY_BIN, replay("--out " + out.string())),
                  "is inside the input folder");
  }
  EXPECT_EQ(readFile(imu), before);
  EXPECT_FALSE(fs::exists(seq_ / "mav0" / "imu0" / "summary.json"));
  EXPECT_FALSE(fs::exists(seq_ / "mav0" / "imu0" / "run"));
}

TEST_F(ToolsCli, ReplayBadCalibrationAndImuFilesNameFileLineAndKey) {
  const std::string bin = CANOPY_REPLAY_BIN;
  const std::string out = "--out " + (dir_ / "out").string();
  const fs::path imu_yaml = seq_ / "mav0" / "imu0" / "sensor.yaml";
  const std::string good_yaml = readFile(imu_yaml);
  // A NaN translation in T_BS: before, accepted, and the run went IMU-only silently.
  std::string text = good_yaml;
  const std::size_t data = text.find("data: [");
  ASSERT_NE(data, std::string::npos);
  // The 4th number of row 0 is the x translation: "data: [1, 0, 0, x,".
  std::size_t third = data;
  for (int i = 0; i < 3; ++i) third = text.find(',', third + 1);
  text.replace(third + 1, text.find(',', third + 1) - third - 1, " nan");
  std::ofstream(imu_yaml) << text;
  ToolRun r = run(bin, replay(out));
  expectRefused(r, imu_yaml.string() + ":");
  expectRefused(r, "T_BS/data");
  expectRefused(r, "'nan' is not a finite number");
  // A zero random walk.
  text = good_yaml;
  const std::size_t rw = text.find("gyroscope_random_walk: ");
  text.replace(rw, text.find('\n', rw) - rw, "gyroscope_random_walk: 0");
  std::ofstream(imu_yaml) << text;
  expectRefused(run(bin, replay(out)), "gyroscope_random_walk: must be > 0");
  std::ofstream(imu_yaml) << good_yaml;

  // IMU rows: NaN and a timestamp going back stop the run with the file and line (they are
  // not skipped); an empty file is an error naming it.
  const fs::path imu = seq_ / "mav0" / "imu0" / "data.csv";
  const std::string good_imu = readFile(imu);
  std::istringstream lines(good_imu);
  std::vector<std::string> rows;
  for (std::string line; std::getline(lines, line);) rows.push_back(line);
  ASSERT_GT(rows.size(), 100u);
  const auto writeImu = [&](const std::vector<std::string>& rs) {
    std::ofstream f(imu);
    for (const std::string& l : rs) f << l << "\n";
  };
  std::vector<std::string> nan_rows = rows;
  nan_rows[50] = nan_rows[50].substr(0, nan_rows[50].rfind(',')) + ",nan";
  writeImu(nan_rows);
  expectRefused(run(bin, replay(out)), imu.string() + ":51:");
  std::vector<std::string> back = rows;
  std::swap(back[60], back[61]);
  writeImu(back);
  expectRefused(run(bin, replay(out)), imu.string() + ":62:");
  writeImu({rows[0]});
  expectRefused(run(bin, replay(out)), imu.string() + ": no IMU samples");
  writeImu(rows);
  EXPECT_FALSE(fs::exists(dir_ / "out" / "summary.json"));
}

TEST_F(ToolsCli, SimulateRefusesAbsurdValues) {
  const std::string bin = CANOPY_SIMULATE_BIN;
  const fs::path out = dir_ / "sim";
  const std::string base = "--procedural lissajous --out " + out.string();
  expectRefused(run(bin, base + " --duration inf"), "--duration: 'inf' is not a finite number");
  expectRefused(run(bin, base + " --duration nan"), "--duration: 'nan' is not a finite number");
  expectRefused(run(bin, base + " --duration 1e300"),
                "--duration: '1e300' is out of range [0.001, 3600]");
  expectRefused(run(bin, base + " --duration 3s"), "--duration: '3s' is not a number");
  expectRefused(run(bin, base + " --seed -1"), "--seed: '-1' is out of range");
  expectRefused(run(bin, base + " --seed 1.5"), "--seed: '1.5' is not an integer");
  expectRefused(run(bin, base + " --bogus"), "unknown option '--bogus'");
  expectRefused(run(bin, base + " --config " + dir_.string()), "is a folder, not a file");
  const fs::path dense = dir_ / "dense.yaml";
  std::ofstream(dense) << "landmarks:\n  density_per_m2: 1e12\n";
  expectRefused(run(bin, base + " --duration 2 --config " + dense.string()),
                "more than 2000000 landmarks");
  const fs::path nan_cfg = dir_ / "nan.yaml";
  std::ofstream(nan_cfg) << "camera:\n  baseline: nan\n";
  expectRefused(run(bin, base + " --config " + nan_cfg.string()), "nan.yaml:2: camera/baseline");
  EXPECT_FALSE(fs::exists(out / "mav0"));
  // The trajectory to simulate inside the folders the simulation writes.
  const fs::path gt = seq_ / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  const std::string before = readFile(gt);
  expectRefused(run(bin, "--trajectory " + gt.string() + " --out " + seq_.string()),
                "which --out overwrites");
  EXPECT_EQ(readFile(gt), before);
}

TEST_F(ToolsCli, DemoFlags) {
  const std::string bin = CANOPY_DEMO_BIN;
  const std::string out = "--out " + (dir_ / "demo").string();
  expectRefused(run(bin, out + " --duration nan"), "--duration: 'nan' is not a finite number", 2);
  expectRefused(run(bin, out + " --duration 2"), "--duration: '2' is out of range [5, 3600]", 2);
  expectRefused(run(bin, out + " --seed x"), "--seed: 'x' is not an integer", 2);
  expectRefused(run(bin, out + " --bogus 1"), "unknown option '--bogus'", 2);
  EXPECT_FALSE(fs::exists(dir_ / "demo"));
}

}  // namespace
