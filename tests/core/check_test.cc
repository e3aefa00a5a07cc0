// CANOPY_CHECK / CANOPY_DCHECK and the failure handler; Status, CANOPY_RETURN_IF_ERROR and
// Expected<T>.
#include "core/common/check.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "core/common/expected.h"
#include "core/common/status.h"

namespace canopy {
namespace {

struct CheckFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void throwingHandler(const std::string& message) { throw CheckFailed(message); }

// Installs the throwing handler for one test and restores the previous handler after.
class CheckTest : public ::testing::Test {
 protected:
  void SetUp() override { previous_ = setCheckFailureHandler(&throwingHandler); }
  void TearDown() override { setCheckFailureHandler(previous_); }

  // The message of the check failure raised by f, or "" when none is.
  template <class F>
  static std::string failureMessage(F f) {
    try {
      f();
    } catch (const CheckFailed& e) {
      return e.what();
    }
    return "";
  }

 private:
  CheckFailureHandler previous_ = nullptr;
};

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

int g_evaluations = 0;
int countedValue(int v) {
  ++g_evaluations;
  return v;
}

// ---- CANOPY_CHECK -----------------------------------------------------------------------

TEST_F(CheckTest, FailureMessageHasFileLineConditionAndStream) {
  int line = 0;
  const std::string msg = failureMessage([&] {
    const int answer = 41;
    line = __LINE__ + 1;
    CANOPY_CHECK(answer == 42) << "answer was " << answer << ", time " << 1.5;
  });
  ASSERT_FALSE(msg.empty());
  EXPECT_TRUE(contains(msg, "check_test.cc")) << msg;
  EXPECT_TRUE(contains(msg, ":" + std::to_string(line))) << msg;
  EXPECT_TRUE(contains(msg, "answer == 42")) << msg;
  EXPECT_TRUE(contains(msg, "answer was 41, time 1.5")) << msg;
}

TEST_F(CheckTest, FailureWithoutStreamedMessage) {
  const std::string msg = failureMessage([] { CANOPY_CHECK(1 + 1 == 3); });
  EXPECT_TRUE(contains(msg, "1 + 1 == 3")) << msg;
}

TEST_F(CheckTest, PassingCheckDoesNotEvaluateStream) {
  g_evaluations = 0;
  EXPECT_NO_THROW(CANOPY_CHECK(true) << countedValue(1) << countedValue(2));
  EXPECT_EQ(g_evaluations, 0);
  // When it fails, the stream is evaluated (once).
  EXPECT_THROW(CANOPY_CHECK(false) << countedValue(3), CheckFailed);
  EXPECT_EQ(g_evaluations, 1);
}

TEST_F(CheckTest, ConditionEvaluatedExactlyOnce) {
  g_evaluations = 0;
  CANOPY_CHECK(countedValue(1) == 1);
  EXPECT_EQ(g_evaluations, 1);
  EXPECT_THROW(CANOPY_CHECK(countedValue(2) == 1), CheckFailed);
  EXPECT_EQ(g_evaluations, 2);
}

TEST_F(CheckTest, UsableAsStatementInUnbracedIfElse) {
  int branch = 0;
  const bool flag = false;
  if (flag)
    CANOPY_CHECK(false) << "never";
  else
    branch = 2;
  EXPECT_EQ(branch, 2);
  EXPECT_THROW(
      {
        if (!flag) CANOPY_CHECK(flag) << "taken";
      },
      CheckFailed);
}

TEST_F(CheckTest, DcheckFollowsNdebug) {
  g_evaluations = 0;
#ifdef NDEBUG
  // Compiled out: neither the condition nor the stream is evaluated.
  EXPECT_NO_THROW(CANOPY_DCHECK(countedValue(0) == 1) << countedValue(1));
  EXPECT_EQ(g_evaluations, 0);
#else
  EXPECT_THROW(CANOPY_DCHECK(countedValue(0) == 1) << "debug", CheckFailed);
  EXPECT_EQ(g_evaluations, 1);
#endif
  EXPECT_NO_THROW(CANOPY_DCHECK(true));
}

TEST(CheckHandler, SetReturnsPreviousAndNullRestoresDefault) {
  const CheckFailureHandler original = setCheckFailureHandler(&throwingHandler);
  EXPECT_NE(original, nullptr);
  EXPECT_EQ(setCheckFailureHandler(nullptr), &throwingHandler);
  // nullptr installed the default, which is what was there at the start.
  EXPECT_EQ(setCheckFailureHandler(original), original);
}

// Death tests use gtest's default "fast" style (fork without exec): the "threadsafe" style
// re-executes the binary, which fails under qemu-user for the cross-compiled ARM tests.
TEST(CheckHandlerDeathTest, DefaultHandlerPrintsAndAborts) {
  EXPECT_DEATH(
      {
        setCheckFailureHandler(nullptr);
        CANOPY_CHECK(2 < 1) << "the default handler";
      },
      "2 < 1.*the default handler");
}

void returningHandler(const std::string& message) {
  std::fprintf(stderr, "handler returned after: %s\n", message.c_str());
}

TEST(CheckHandlerDeathTest, HandlerThatReturnsStillAborts) {
  // The handler runs (its output is seen) and the process still dies.
  EXPECT_DEATH(
      {
        setCheckFailureHandler(&returningHandler);
        CANOPY_CHECK(3 > 4) << "keep going?";
      },
      "handler returned after: .*3 > 4.*keep going\\?");
}

// ---- Status -----------------------------------------------------------------------------

TEST(Status, DefaultIsOk) {
  const Status st;
  EXPECT_TRUE(st.isOk());
  EXPECT_EQ(st.code(), StatusCode::kOk);
  EXPECT_TRUE(st.message().empty());
  EXPECT_EQ(st.toString(), "Ok");
  EXPECT_TRUE(Status::ok().isOk());
}

TEST(Status, ErrorCarriesCodeAndMessage) {
  const Status st(StatusCode::kNotFound, "key x3 has no value");
  EXPECT_FALSE(st.isOk());
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_EQ(st.message(), "key x3 has no value");
  EXPECT_EQ(st.toString(), "NotFound: key x3 has no value");
}

TEST(Status, EveryCodeHasADistinctName) {
  const StatusCode codes[] = {StatusCode::kOk,          StatusCode::kInvalidArgument,
                              StatusCode::kNotFound,    StatusCode::kWrongType,
                              StatusCode::kAlreadyExists, StatusCode::kNotPositiveDefinite,
                              StatusCode::kNonFinite,   StatusCode::kParseError,
                              StatusCode::kIoError,     StatusCode::kFailedPrecondition};
  std::set<std::string> names;
  for (StatusCode c : codes) {
    const std::string name = toString(c);
    EXPECT_FALSE(name.empty());
    EXPECT_NE(name, "Unknown");
    names.insert(name);
    if (c != StatusCode::kOk) {
      EXPECT_EQ(Status(c, "m").toString(), name + ": m");
    }
  }
  EXPECT_EQ(names.size(), std::size(codes));
  EXPECT_STREQ(toString(StatusCode::kWrongType), "WrongType");
  EXPECT_STREQ(toString(StatusCode::kNotPositiveDefinite), "NotPositiveDefinite");
}

Status failIf(bool fail, int* reached) {
  CANOPY_RETURN_IF_ERROR(fail ? Status(StatusCode::kIoError, "disk") : Status::ok());
  ++*reached;
  return Status::ok();
}

TEST(Status, ReturnIfErrorReturnsEarly) {
  int reached = 0;
  EXPECT_TRUE(failIf(false, &reached).isOk());
  EXPECT_EQ(reached, 1);
  const Status st = failIf(true, &reached);
  EXPECT_EQ(st.code(), StatusCode::kIoError);
  EXPECT_EQ(st.message(), "disk");
  EXPECT_EQ(reached, 1);
}

// ---- Expected ---------------------------------------------------------------------------

Expected<int> parsePositive(int v) {
  if (v <= 0) return Status(StatusCode::kInvalidArgument, "not positive: " + std::to_string(v));
  return v;
}

TEST(Expected, HoldsValue) {
  const Expected<int> e = parsePositive(5);
  EXPECT_TRUE(e.isOk());
  EXPECT_TRUE(e.status().isOk());
  EXPECT_EQ(e.value(), 5);
  EXPECT_EQ(*e, 5);
  const Expected<std::string> s(std::string("abc"));
  EXPECT_EQ(s->size(), 3u);
}

TEST(Expected, HoldsError) {
  const Expected<int> e = parsePositive(-2);
  EXPECT_FALSE(e.isOk());
  EXPECT_EQ(e.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(e.status().message(), "not positive: -2");
}

TEST(Expected, MoveOnlyValue) {
  Expected<std::unique_ptr<int>> e(std::make_unique<int>(9));
  ASSERT_TRUE(e.isOk());
  EXPECT_EQ(*e.value(), 9);
  *e.value() = 10;  // mutable access
  std::unique_ptr<int> taken = std::move(e).value();
  ASSERT_NE(taken, nullptr);
  EXPECT_EQ(*taken, 10);
}

TEST_F(CheckTest, ValueOfErrorFiresCheckWithStatus) {
  const Expected<int> e = parsePositive(0);
  const std::string msg = failureMessage([&] { (void)e.value(); });
  EXPECT_TRUE(contains(msg, "InvalidArgument: not positive: 0")) << msg;
  EXPECT_THROW((void)*e, CheckFailed);
  Expected<int> mutable_e = parsePositive(0);
  EXPECT_THROW((void)mutable_e.value(), CheckFailed);
  EXPECT_THROW((void)std::move(mutable_e).value(), CheckFailed);
}

TEST_F(CheckTest, ExpectedFromOkStatusFiresCheck) {
  const std::string msg = failureMessage([] { const Expected<int> e(Status::ok()); (void)e; });
  EXPECT_FALSE(msg.empty());
  EXPECT_TRUE(contains(msg, "error status")) << msg;
}

}  // namespace
}  // namespace canopy
