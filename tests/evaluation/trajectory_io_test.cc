// Trajectory readers and writers: EuRoC csv and TUM text, format and time-unit detection,
// exact timestamps, errors naming file and line, writer round trips.
#include "datasets/evaluation/trajectory_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "tests/evaluation/eval_test_util.h"

namespace canopy::eval {
namespace {

Expected<Trajectory> parse(const std::string& text, ReadInfo* info = nullptr,
                           const ReadOptions& options = {}) {
  std::istringstream in(text);
  return parseTrajectory(in, "traj.txt", options, info);
}

void expectParseError(const std::string& text, int line, const std::string& fragment,
                      const ReadOptions& options = {}) {
  const Expected<Trajectory> t = parse(text, nullptr, options);
  ASSERT_FALSE(t.isOk()) << "accepted: " << text;
  EXPECT_EQ(t.status().code(), StatusCode::kParseError);
  const std::string where = "traj.txt:" + std::to_string(line) + ":";
  EXPECT_NE(t.status().message().find(where), std::string::npos) << t.status().message();
  EXPECT_NE(t.status().message().find(fragment), std::string::npos) << t.status().message();
}

TEST(TrajectoryIo, ReadsTumSecondsExactlyWithCommentsAndExtraColumns) {
  ReadInfo info;
  const Expected<Trajectory> t = parse(
      "# timestamp(s) tx ty tz qx qy qz qw\n"
      "\n"
      "1403636579.763555527 1 2 3 0 0 0 1\n"
      "1403636579.81356 4 5 6 0 0 0.7071067811865476 0.7071067811865476 0 0 0 0 0 0\r\n"
      "  # an indented comment\n",
      &info);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(info.format, TrajectoryFormat::kTum);
  EXPECT_EQ(info.time_unit, TimeUnit::kSeconds);
  ASSERT_EQ(t->size(), 2u);
  EXPECT_EQ(t->t_ns[0], 1403636579763555527LL);
  EXPECT_EQ(t->t_ns[1], 1403636579813560000LL);
  EXPECT_TRUE(t->T_w_b[0].translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  // TUM order is qx qy qz qw: a 90 degree yaw.
  EXPECT_NEAR(t->T_w_b[1].rotation().log().z(), M_PI / 2, 1e-12);
}

TEST(TrajectoryIo, ReadsExponentSecondsAsRpgWritesThem) {
  const Expected<Trajectory> t =
      parse("# time x y z qx qy qz qw\n1.403636579763555527e+09 0 0 0 0 0 0 1\n");
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_LE(std::llabs(t->t_ns[0] - 1403636579763555527LL), 1);
}

TEST(TrajectoryIo, ParsesSecondsToNanosecondsExactly) {
  auto ns = [](const std::string& s) {
    std::int64_t v = 0;
    EXPECT_TRUE(detail::parseSecondsToNs(s.data(), s.data() + s.size(), &v)) << s;
    return v;
  };
  EXPECT_EQ(ns("0.5"), 500'000'000);
  EXPECT_EQ(ns("-1.25"), -1'250'000'000);
  EXPECT_EQ(ns("12"), 12'000'000'000);
  EXPECT_EQ(ns("3."), 3'000'000'000);
  EXPECT_EQ(ns(".000000001"), 1);
  EXPECT_EQ(ns("0.0000000015"), 2);  // half up at the 10th digit
  EXPECT_EQ(ns("0.0000000014"), 1);
  EXPECT_EQ(ns("1e-3"), 1'000'000);
  std::int64_t v = 0;
  // The int64 limits: whole seconds that do not fit (the last digit overflowing, found by
  // fuzz_euroc_csv under UBSan; its input is in tests/fuzz/corpus/fuzz_euroc_csv/).
  for (const std::string bad : {"", "-", ".", "1.2.3", "abc", "1e400", "99999999999999999999",
                                "-9223372036854775808", "9223372036854775808",
                                "9223372036854775807"}) {
    EXPECT_FALSE(detail::parseSecondsToNs(bad.data(), bad.data() + bad.size(), &v)) << bad;
  }
}

TEST(TrajectoryIo, ReadsEurocGroundTruthCsvWithWFirstQuaternion) {
  ReadInfo info;
  const Expected<Trajectory> t = parse(
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x, "
      "b_w_RS_S_y, b_w_RS_S_z, b_a_RS_S_x, b_a_RS_S_y, b_a_RS_S_z\n"
      "1413393213480760576,-1.076119,0.492468,1.329941,0.606377,-0.005788,-0.795108,0.008771,"
      "-0.033386,-0.000168,-0.005644,-0.002295,0.024939,0.081667,-0.023601,0.121044,0.074783\n"
      "1413393213485760512, 1, 2, 3, 0.7071067811865476, 0.7071067811865476, 0, 0\n",
      &info);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(info.format, TrajectoryFormat::kEurocCsv);
  EXPECT_EQ(info.time_unit, TimeUnit::kNanoseconds);
  ASSERT_EQ(t->size(), 2u);
  EXPECT_EQ(t->t_ns[0], 1413393213480760576LL);
  const Eigen::Quaterniond q(0.606377, -0.005788, -0.795108, 0.008771);
  EXPECT_TRUE(t->T_w_b[0].rotation().isApprox(Rot3(q), 1e-12));
  EXPECT_TRUE(t->T_w_b[0].translation().isApprox(Eigen::Vector3d(-1.076119, 0.492468, 1.329941)));
  // w first: (w, x) = (cos 45°, sin 45°) is a 90 degree roll.
  EXPECT_NEAR(t->T_w_b[1].rotation().log().x(), M_PI / 2, 1e-12);
}

TEST(TrajectoryIo, DetectsIntegerTimeUnits) {
  ReadInfo info;
  // Integer nanoseconds in TUM layout (steps of 5 ms).
  Expected<Trajectory> t =
      parse("100000000 0 0 0 0 0 0 1\n105000000 0 0 0 0 0 0 1\n110000000 0 0 0 0 0 0 1\n", &info);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(info.time_unit, TimeUnit::kNanoseconds);
  EXPECT_EQ(t->t_ns[1], 105'000'000);
  // Integer seconds (one pose per second).
  t = parse("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n", &info);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(info.time_unit, TimeUnit::kSeconds);
  EXPECT_EQ(t->t_ns[2], 2'000'000'000);
  // Mixed integer and decimal seconds: all seconds.
  t = parse("0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n", &info);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(t->t_ns[1], 500'000'000);
  // A forced unit wins over detection.
  ReadOptions ns_unit;
  ns_unit.time_unit = TimeUnit::kNanoseconds;
  t = parse("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", &info, ns_unit);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(t->t_ns[1], 1);
}

TEST(TrajectoryIo, SkipsAHeaderWithoutHash) {
  const Expected<Trajectory> t =
      parse("timestamp,px,py,pz,qw,qx,qy,qz\n1403636579763555527,1,2,3,1,0,0,0\n");
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(t->size(), 1u);
  EXPECT_EQ(t->t_ns[0], 1403636579763555527LL);  // one row, from 1e12 up: ns
}

TEST(TrajectoryIo, MalformedRowsNameFileAndLine) {
  expectParseError("# h\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n", 3, "at least 8");
  expectParseError("1,0,0,0,1,0,0,0\n2,0,0,0,1,0,0\n", 2, "at least 8 comma-separated");
  expectParseError("1.0 0 0 zero 0 0 0 1\n", 1, "field 4 'zero'");
  expectParseError("1.0 0 0 0 0 0 0 nan\n", 1, "not a finite number");
  expectParseError("1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 0\n", 2, "zero quaternion");
  expectParseError("1.0 0 0 0 0 0 0 1\nx1.0 0 0 0 0 0 0 1\n", 2, "timestamp 'x1.0'");
  // A timestamp that repeats (where repeats are refused) or goes back names both lines.
  ReadOptions strict;
  strict.drop_duplicate_timestamps = false;
  expectParseError("1.0 0 0 0 0 0 0 1\n# c\n1.0 0 0 0 0 0 0 1\n", 3, "(line 1)", strict);
  expectParseError("2,0,0,0,1,0,0,0\n3,0,0,0,1,0,0,0\n1,0,0,0,1,0,0,0\n", 3, "not after");
}

TEST(TrajectoryIo, DropsRepeatedTimestampsUnlessStrict) {
  // As evo does: the TUM RGB-D ground truth repeats stamps.
  const std::string text = "1.0 0 0 0 0 0 0 1\n1.0 5 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n";
  ReadOptions strict;
  strict.drop_duplicate_timestamps = false;
  expectParseError(text, 2, "(a repeated timestamp)", strict);
  const ReadOptions drop;
  ReadInfo info;
  const Expected<Trajectory> t = parse(text, &info, drop);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  EXPECT_EQ(info.dropped_duplicates, 1u);
  EXPECT_EQ(info.first_duplicate_line, 2);
  ASSERT_EQ(t->size(), 2u);
  EXPECT_EQ(t->T_w_b[0].translation().x(), 0.0);  // the first of the two is kept
  // Going backwards stays an error.
  std::istringstream back("2.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n");
  EXPECT_FALSE(parseTrajectory(back, "b.txt", drop).isOk());
}

TEST(TrajectoryIo, MissingFileIsNotFoundWithPath) {
  const Expected<Trajectory> t = readTrajectory("/nonexistent/dir/traj.csv");
  ASSERT_FALSE(t.isOk());
  EXPECT_EQ(t.status().code(), StatusCode::kNotFound);
  EXPECT_NE(t.status().message().find("/nonexistent/dir/traj.csv"), std::string::npos);
}

void expectSameTrajectory(const Trajectory& a, const Trajectory& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a.t_ns[k], b.t_ns[k]) << k;
    EXPECT_TRUE(a.T_w_b[k].isApprox(b.T_w_b[k], tol)) << k;
  }
}

TEST(TrajectoryIo, WritersRoundTripExactTimesInBothFormats) {
  Trajectory traj = test::wobblyHelix(50, 1403636579763555527LL, 49'999'937);
  traj.add(traj.t_ns.back() + 1, traj.T_w_b.back());  // a 1 ns step survives
  for (TrajectoryFormat f : {TrajectoryFormat::kTum, TrajectoryFormat::kEurocCsv}) {
    std::ostringstream out;
    writeTrajectory(traj, f, out);
    ReadInfo info;
    const Expected<Trajectory> back = parse(out.str(), &info);
    ASSERT_TRUE(back.isOk()) << back.status().toString();
    EXPECT_EQ(info.format, f);
    expectSameTrajectory(traj, back.value(), 5e-9);
  }
}

TEST(TrajectoryIo, TumWriterHandlesNegativeAndSmallTimes) {
  std::ostringstream out;
  TrajectoryWriter::formatRow(TrajectoryFormat::kTum, -1'500'000'000, Pose3(), out);
  TrajectoryWriter::formatRow(TrajectoryFormat::kTum, 7, Pose3(), out);
  EXPECT_EQ(out.str(),
            "-1.500000000 0.000000000 0.000000000 0.000000000 0.000000000 0.000000000 "
            "0.000000000 1.000000000\n"
            "0.000000007 0.000000000 0.000000000 0.000000000 0.000000000 0.000000000 "
            "0.000000000 1.000000000\n");
}

TEST(TrajectoryIo, StreamingWriterToFile) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "canopy_eval_writer_test.csv").string();
  const Trajectory traj = test::wobblyHelix(20);
  {
    Expected<TrajectoryWriter> w = TrajectoryWriter::open(path, TrajectoryFormat::kEurocCsv);
    ASSERT_TRUE(w.isOk()) << w.status().toString();
    for (std::size_t k = 0; k < traj.size(); ++k) w.value().write(traj.t_ns[k], traj.T_w_b[k]);
    ASSERT_TRUE(w.value().close().isOk());
  }
  const Expected<Trajectory> back = readTrajectory(path);
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  expectSameTrajectory(traj, back.value(), 5e-9);
  std::filesystem::remove(path);
  EXPECT_FALSE(TrajectoryWriter::open("/nonexistent/dir/x.txt", TrajectoryFormat::kTum).isOk());
  EXPECT_FALSE(TrajectoryWriter::open(path, TrajectoryFormat::kAuto).isOk());
}

}  // namespace
}  // namespace canopy::eval
