// The replay's inputs (vio/tools/replay_input.h) on simulator files: a dataset with images but
// no tracks0 is tracked by a separate program into the replay's output folder (here a stand-in
// script that copies the simulator's tracks, so no OpenCV is needed), with clear errors when
// that program is missing or fails and nothing written into the dataset; the preloaded inputs
// replay like the streamed ones, and the hooks bracket the back end's work on each frame.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "datasets/simulator/simulation_writer.h"
#include "tests/vio/sim_driver.h"
#include "vio/tools/replay.h"

namespace canopy::vio {
namespace {

namespace fs = std::filesystem;

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void writeScript(const fs::path& path, const std::string& body) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << "#!/bin/sh\n" << body;
  fs::permissions(path, fs::perms::owner_all);
}

// The frames of a tracks0/data.csv: its distinct timestamps.
int countFrames(const std::string& csv) {
  std::istringstream in(readFile(csv));
  std::set<std::string> stamps;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != '#') stamps.insert(line.substr(0, line.find(',')));
  }
  return static_cast<int>(stamps.size());
}

std::set<std::string> entries(const fs::path& dir) {
  std::set<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    names.insert(e.path().filename().string());
  }
  return names;
}

// PATH set for the scope of a test.
class ScopedPath {
 public:
  explicit ScopedPath(const std::string& path) {
    const char* old = std::getenv("PATH");
    had_ = old != nullptr;
    if (had_) old_ = old;
    setenv("PATH", path.c_str(), 1);
  }
  ~ScopedPath() {
    if (had_) {
      setenv("PATH", old_.c_str(), 1);
    } else {
      unsetenv("PATH");
    }
  }

 private:
  bool had_ = false;
  std::string old_;
};

// A simulated 12 s sequence whose tracks0 is moved out to `tracks` and replaced by (empty)
// cam0/cam1 folders: a dataset with images but no tracks.
class ReplayTracking : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("canopy_replay_tracking_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    datasets::Simulator sim =
        test::makeSimulator(test::proceduralWithStill("circle", 12.0, 2.0), 12.0, 31);
    ASSERT_TRUE(datasets::writeSimulationEuroc(&sim, seq()).isOk());
    ReplayOptions reference;
    reference.dataset = seq();
    reference.out_dir = (root_ / "reference").string();
    ASSERT_TRUE(runReplay(reference).isOk());
    fs::rename(mav0() / "tracks0", tracks());
    fs::create_directories(mav0() / "cam0");
    fs::create_directories(mav0() / "cam1");
    dataset_entries_ = entries(mav0());
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }

  std::string seq() const { return (root_ / "seq").string(); }
  fs::path mav0() const { return root_ / "seq" / "mav0"; }
  fs::path tracks() const { return root_ / "tracks"; }
  std::string out() const { return (root_ / "out").string(); }
  // A stand-in for canopy_track: records its arguments, copies the tracks to --output (with
  // full paths: some tests empty PATH).
  fs::path copyingTracker(const std::string& name = "canopy_track") const {
    const fs::path script = root_ / "bin" / name;
    writeScript(script, "echo \"$@\" > '" + (root_ / "tracker_args.txt").string() +
                            "'\n"
                            "while [ $# -gt 0 ]; do\n"
                            "  if [ \"$1\" = --output ]; then out=\"$2\"; fi\n"
                            "  shift\n"
                            "done\n"
                            "/bin/cp '" +
                            (tracks() / "data.csv").string() + "' '" +
                            (tracks() / "sensor.yaml").string() + "' \"$out\"/\n");
    return script;
  }
  // The dataset's folders are as SetUp left them: nothing written there.
  void expectDatasetUntouched() const {
    EXPECT_EQ(entries(mav0()), dataset_entries_);
    EXPECT_FALSE(fs::exists(mav0() / "tracks0"));
    EXPECT_TRUE(fs::is_empty(mav0() / "cam0"));
  }

  fs::path root_;
  std::set<std::string> dataset_entries_;
};

TEST_F(ReplayTracking, RunsTheTrackerIntoTheOutputFolderAndReplaysItsTracks) {
  ReplayOptions o;
  o.dataset = seq();
  o.out_dir = out();
  o.tracker = copyingTracker().string();
  Expected<ReplaySummary> s = runReplay(o);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  EXPECT_EQ(s->keyframes, 60);
  // What the replay passes to the tracker: the dataset, and an output folder of its own.
  EXPECT_EQ(readFile((root_ / "tracker_args.txt").string()),
            "--dataset " + seq() + " --output " + out() + "/tracks0\n");
  EXPECT_TRUE(fs::exists(out() + "/tracks0/data.csv"));
  expectDatasetUntouched();
  // The same tracks as the dataset had: the same trajectory.
  EXPECT_EQ(readFile(out() + "/trajectory.csv"),
            readFile((root_ / "reference" / "trajectory.csv").string()));
}

TEST_F(ReplayTracking, FindsTheTrackerOnPath) {
  const fs::path tracker = copyingTracker();
  const ScopedPath path(tracker.parent_path().string());
  ReplayOptions o;
  o.dataset = seq();
  o.out_dir = out();
  Expected<ReplaySummary> s = runReplay(o);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  EXPECT_EQ(s->keyframes, 60);
  expectDatasetUntouched();
}

TEST_F(ReplayTracking, TrackerThatFailsIsAClearError) {
  const fs::path tracker = root_ / "bin" / "failing_tracker";
  writeScript(tracker, "echo 'cannot rectify' >&2\nexit 3\n");
  ReplayOptions o;
  o.dataset = seq();
  o.out_dir = out();
  o.tracker = tracker.string();
  Expected<ReplaySummary> s = runReplay(o);
  ASSERT_FALSE(s.isOk());
  const std::string& msg = s.status().message();
  EXPECT_NE(msg.find(tracker.string() + " --dataset " + seq() + " --output " + out() + "/tracks0"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("exited with status 3"), std::string::npos) << msg;
  expectDatasetUntouched();
}

TEST_F(ReplayTracking, MissingTrackerSaysToRunCanopyTrackFirst) {
  const ScopedPath path((root_ / "empty_bin").string());
  ReplayOptions o;
  o.dataset = seq();
  o.out_dir = out();
  Expected<ReplaySummary> s = runReplay(o);  // not next to the test, not on PATH
  ASSERT_FALSE(s.isOk());
  EXPECT_EQ(s.status().code(), StatusCode::kNotFound);
  EXPECT_NE(s.status().message().find("run `canopy_track --dataset " + seq() + "` first"),
            std::string::npos)
      << s.status().message();
  o.tracker = (root_ / "no_such_dir" / "canopy_track").string();  // given, but not there
  s = runReplay(o);
  ASSERT_FALSE(s.isOk());
  EXPECT_EQ(s.status().code(), StatusCode::kNotFound);
  EXPECT_NE(s.status().message().find(o.tracker), std::string::npos) << s.status().message();
  EXPECT_NE(s.status().message().find("run `canopy_track"), std::string::npos);
  expectDatasetUntouched();
}

TEST_F(ReplayTracking, ImagesWithoutAnOutputFolderIsAClearError) {
  ReplayOptions o;
  o.dataset = seq();
  o.tracker = copyingTracker().string();
  Expected<ReplaySummary> s = runReplay(o);
  ASSERT_FALSE(s.isOk());
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("output folder"), std::string::npos);
  EXPECT_FALSE(fs::exists(root_ / "tracker_args.txt"));  // not run
  expectDatasetUntouched();
}

// preload reads everything first and replays the same; the hooks alternate around each frame's
// back-end work, with the number of keyframes out so far.
TEST(ReplayInputs, PreloadReplaysLikeStreamingAndHooksBracketEachFrame) {
  const fs::path root =
      fs::temp_directory_path() / ("canopy_replay_preload_" + std::to_string(::getpid()));
  fs::remove_all(root);
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 10.0, 0.0), 10.0, 5);
  ASSERT_TRUE(datasets::writeSimulationEuroc(&sim, (root / "seq").string()).isOk());
  ReplayOptions streamed;
  streamed.dataset = (root / "seq").string();
  streamed.out_dir = (root / "streamed").string();
  ASSERT_TRUE(runReplay(streamed).isOk());

  ReplayOptions preloaded = streamed;
  preloaded.out_dir = (root / "preloaded").string();
  preloaded.preload = true;
  int begins = 0, ends = 0, last_keyframes_out = 0;
  bool inside = false, alternates = true, monotonic = true;
  preloaded.before_backend = [&](int keyframes_out) {
    alternates = alternates && !inside;
    monotonic = monotonic && keyframes_out >= last_keyframes_out;
    last_keyframes_out = keyframes_out;
    inside = true;
    ++begins;
  };
  preloaded.after_backend = [&] {
    alternates = alternates && inside;
    inside = false;
    ++ends;
  };
  Expected<ReplaySummary> s = runReplay(preloaded);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  EXPECT_EQ(begins, countFrames((root / "seq" / "mav0" / "tracks0" / "data.csv").string()));
  EXPECT_EQ(ends, begins);
  EXPECT_TRUE(alternates);
  EXPECT_TRUE(monotonic);
  EXPECT_GE(last_keyframes_out, s->keyframes - 1);
  EXPECT_LE(last_keyframes_out, s->keyframes);
  EXPECT_EQ(readFile((root / "preloaded" / "trajectory.csv").string()),
            readFile((root / "streamed" / "trajectory.csv").string()));
  std::error_code ec;
  fs::remove_all(root, ec);
}

}  // namespace
}  // namespace canopy::vio
