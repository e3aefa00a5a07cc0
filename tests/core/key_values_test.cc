// Key (packing, printing, ordering, hashing) and Values (typed, heterogeneous storage with
// statuses for missing keys and wrong types, check failures from at<T>(), ⊞ in place), and
// the KeyTable scratch map.
#include <gtest/gtest.h>

#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "core/common/check.h"
#include "core/graph/key.h"
#include "core/graph/key_table.h"
#include "core/graph/values.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector9 = Eigen::Matrix<double, 9, 1>;

void throwingHandler(const std::string& message) { throw std::runtime_error(message); }

// Installs a check handler that throws for the duration of a test, then restores the
// previous one.
class ThrowingCheckHandler {
 public:
  ThrowingCheckHandler() : previous_(setCheckFailureHandler(&throwingHandler)) {}
  ~ThrowingCheckHandler() { setCheckFailureHandler(previous_); }
  ThrowingCheckHandler(const ThrowingCheckHandler&) = delete;
  ThrowingCheckHandler& operator=(const ThrowingCheckHandler&) = delete;

 private:
  CheckFailureHandler previous_;
};

// The message of the check failure that `f` raises, or "" if none is raised.
template <class F>
std::string checkMessage(F f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// ---- Key --------------------------------------------------------------------------------

TEST(Key, PacksCharacterAndIndex) {
  const Key k('x', 3);
  EXPECT_EQ(k.chr(), 'x');
  EXPECT_EQ(k.index(), 3u);
  EXPECT_EQ(k.raw(), (std::uint64_t{'x'} << 56) | 3u);
  EXPECT_EQ(Key::fromRaw(k.raw()), k);
  const Key big('l', Key::kMaxIndex);
  EXPECT_EQ(big.chr(), 'l');
  EXPECT_EQ(big.index(), Key::kMaxIndex);
  EXPECT_EQ(Key::kMaxIndex, (std::uint64_t{1} << 56) - 1);
  // The default key is character 0, index 0.
  EXPECT_EQ(Key().raw(), 0u);
  EXPECT_EQ(Key().index(), 0u);
}

TEST(Key, ShorthandsForStateKeys) {
  EXPECT_EQ(X(3), Key('x', 3));
  EXPECT_EQ(V(3), Key('v', 3));
  EXPECT_EQ(B(3), Key('b', 3));
  EXPECT_EQ(L(3), Key('l', 3));
  EXPECT_NE(X(3), V(3));
  EXPECT_NE(X(3), X(4));
  // Usable in constant expressions.
  static_assert(X(7).index() == 7 && X(7).chr() == 'x');
}

TEST(Key, Printing) {
  EXPECT_EQ(X(3).toString(), "x3");
  EXPECT_EQ(B(0).toString(), "b0");
  EXPECT_EQ(L(123456789).toString(), "l123456789");
  EXPECT_EQ(Key('x', Key::kMaxIndex).toString(), "x" + std::to_string(Key::kMaxIndex));
  std::ostringstream os;
  os << V(12) << "," << X(1);
  EXPECT_EQ(os.str(), "v12,x1");
  // A character that cannot be printed is not written raw, and the index is still there.
  const std::string s = Key('\x01', 5).toString();
  EXPECT_EQ(s.find('\x01'), std::string::npos);
  EXPECT_FALSE(s.empty());
  EXPECT_EQ(s.back(), '5');
  EXPECT_NE(Key('\x01', 5).toString(), Key('\x02', 5).toString());
}

TEST(Key, OrderingIsByCharacterThenIndex) {
  EXPECT_LT(Key('a', Key::kMaxIndex), Key('b', 0));
  EXPECT_LT(X(1), X(2));
  EXPECT_FALSE(X(2) < X(2));
  EXPECT_LT(B(100), L(0));
  EXPECT_LT(V(0), X(0));
}

TEST(Key, HashesAreDistinct) {
  std::unordered_set<std::size_t> full;
  std::unordered_set<std::size_t> low_bits;
  int n = 0;
  for (char c : {'x', 'v', 'b', 'l'}) {
    for (std::uint64_t i = 0; i < 1000; ++i) {
      const std::size_t h = std::hash<Key>()(Key(c, i));
      full.insert(h);
      low_bits.insert(h & 0xfff);
      ++n;
    }
  }
  EXPECT_EQ(full.size(), static_cast<std::size_t>(n));
  // Keys differ mostly in their low bits; their hashes must still spread over a small
  // table. 4000 random draws from 4096 buckets fill about 2550 of them.
  EXPECT_GT(low_bits.size(), 2300u);
  // Consecutive keys and the same index with another character hash differently.
  EXPECT_NE(std::hash<Key>()(X(1)), std::hash<Key>()(X(2)));
  EXPECT_NE(std::hash<Key>()(X(1)), std::hash<Key>()(V(1)));
  EXPECT_EQ(std::hash<Key>()(X(1)), std::hash<Key>()(Key('x', 1)));
}

// ---- Values: insert / update / find / get / check --------------------------------------

TEST(Values, InsertAndFind) {
  std::mt19937 rng(7);
  Values values;
  EXPECT_TRUE(values.empty());
  const Pose3 T = test::randomPose3(rng);
  const Rot3 R = test::randomRot3(rng);
  const Eigen::Vector3d v = test::randomVector<3>(rng);
  const Eigen::VectorXd w = test::randomVectorX(rng, 5);
  const ImuBias b = test::randomImuBias(rng);
  const NavState s = test::randomNavState(rng);
  EXPECT_TRUE(values.insert(X(1), T).isOk());
  EXPECT_TRUE(values.insert(Key('r', 1), R).isOk());
  EXPECT_TRUE(values.insert(V(1), v).isOk());
  EXPECT_TRUE(values.insert(Key('w', 1), w).isOk());
  EXPECT_TRUE(values.insert(B(1), b).isOk());
  EXPECT_TRUE(values.insert(Key('n', 1), s).isOk());
  EXPECT_EQ(values.size(), 6u);
  EXPECT_FALSE(values.empty());

  ASSERT_NE(values.find<Pose3>(X(1)), nullptr);
  EXPECT_TRUE(values.find<Pose3>(X(1))->isApprox(T, 0.0));
  ASSERT_NE(values.find<Rot3>(Key('r', 1)), nullptr);
  EXPECT_EQ(values.find<Rot3>(Key('r', 1))->matrix(), R.matrix());
  ASSERT_NE(values.find<Eigen::Vector3d>(V(1)), nullptr);
  EXPECT_EQ(*values.find<Eigen::Vector3d>(V(1)), v);
  ASSERT_NE(values.find<Eigen::VectorXd>(Key('w', 1)), nullptr);
  EXPECT_EQ(*values.find<Eigen::VectorXd>(Key('w', 1)), w);
  ASSERT_NE(values.find<ImuBias>(B(1)), nullptr);
  EXPECT_EQ(values.find<ImuBias>(B(1))->vector(), b.vector());
  ASSERT_NE(values.find<NavState>(Key('n', 1)), nullptr);
  EXPECT_TRUE(values.find<NavState>(Key('n', 1))->isApprox(s, 0.0));

  // Missing key, or another type: nullptr.
  EXPECT_EQ(values.find<Pose3>(X(2)), nullptr);
  EXPECT_EQ(values.find<Rot3>(X(1)), nullptr);
  EXPECT_EQ(values.find<Eigen::VectorXd>(V(1)), nullptr);  // a Vector3 is not a VectorXd
  EXPECT_EQ(values.find<Eigen::Vector3d>(Key('w', 1)), nullptr);
  EXPECT_TRUE(values.exists(X(1)));
  EXPECT_FALSE(values.exists(X(2)));
  ASSERT_NE(values.findValue(X(1)), nullptr);
  EXPECT_TRUE(std::holds_alternative<Pose3>(*values.findValue(X(1))));
  EXPECT_EQ(values.findValue(X(2)), nullptr);
}

TEST(Values, InsertExistingKeyFails) {
  Values values;
  ASSERT_TRUE(values.insert(X(3), Pose3()).isOk());
  const Status st = values.insert(X(3), Pose3(Rot3(), Eigen::Vector3d(1, 2, 3)));
  EXPECT_EQ(st.code(), StatusCode::kAlreadyExists);
  EXPECT_TRUE(contains(st.message(), "x3")) << st.message();
  EXPECT_TRUE(contains(st.message(), "Pose3")) << st.message();
  // The first value is kept.
  EXPECT_EQ(values.at<Pose3>(X(3)).translation(), Eigen::Vector3d::Zero());
  // Also with a different type.
  const Status st2 = values.insert(X(3), Rot3());
  EXPECT_EQ(st2.code(), StatusCode::kAlreadyExists);
  EXPECT_TRUE(values.find<Pose3>(X(3)) != nullptr);
}

TEST(Values, UpdateReplacesSameTypeOnly) {
  Values values;
  ASSERT_TRUE(values.insert(X(1), Pose3()).isOk());
  const Pose3 moved(Rot3::exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(values.update(X(1), moved).isOk());
  EXPECT_TRUE(values.at<Pose3>(X(1)).isApprox(moved, 0.0));

  const Status missing = values.update(X(2), moved);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(missing.message(), "x2")) << missing.message();
  EXPECT_FALSE(values.exists(X(2)));  // update never inserts

  const Status wrong = values.update(X(1), Rot3());
  EXPECT_EQ(wrong.code(), StatusCode::kWrongType);
  EXPECT_TRUE(contains(wrong.message(), "x1")) << wrong.message();
  EXPECT_TRUE(contains(wrong.message(), "Pose3")) << wrong.message();
  EXPECT_TRUE(contains(wrong.message(), "Rot3")) << wrong.message();
  EXPECT_TRUE(values.at<Pose3>(X(1)).isApprox(moved, 0.0));  // unchanged
}

TEST(Values, InsertOrAssignReplacesAnyType) {
  Values values;
  values.insertOrAssign(X(1), Pose3());
  values.insertOrAssign(X(1), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(values.size(), 1u);
  EXPECT_EQ(values.find<Pose3>(X(1)), nullptr);
  ASSERT_NE(values.find<Eigen::Vector3d>(X(1)), nullptr);
  EXPECT_EQ(*values.find<Eigen::Vector3d>(X(1)), Eigen::Vector3d(1, 2, 3));
  values.insertOrAssign(X(2), Rot3());
  EXPECT_EQ(values.size(), 2u);
}

TEST(Values, GetReportsMissingAndWrongType) {
  Values values;
  ASSERT_TRUE(values.insert(V(4), Eigen::Vector3d(1, 2, 3)).isOk());
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  EXPECT_TRUE(values.get(V(4), &out).isOk());
  EXPECT_EQ(out, Eigen::Vector3d(1, 2, 3));

  Pose3 pose;
  const Status wrong = values.get(V(4), &pose);
  EXPECT_EQ(wrong.code(), StatusCode::kWrongType);
  EXPECT_TRUE(contains(wrong.message(), "v4")) << wrong.message();
  EXPECT_TRUE(contains(wrong.message(), "Vector3")) << wrong.message();
  EXPECT_TRUE(contains(wrong.message(), "Pose3")) << wrong.message();

  const Status missing = values.get(X(9), &pose);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(missing.message(), "x9")) << missing.message();
  EXPECT_TRUE(contains(missing.toString(), "NotFound")) << missing.toString();
}

TEST(Values, CheckWithoutCopying) {
  Values values;
  ASSERT_TRUE(values.insert(B(2), ImuBias()).isOk());
  ASSERT_TRUE(values.insert(Key('n', 2), NavState()).isOk());
  ASSERT_TRUE(values.insert(Key('w', 2), Eigen::VectorXd(Eigen::VectorXd::Zero(4))).isOk());
  EXPECT_TRUE(values.check<ImuBias>(B(2)).isOk());
  EXPECT_TRUE(values.check<NavState>(Key('n', 2)).isOk());
  EXPECT_TRUE(values.check<Eigen::VectorXd>(Key('w', 2)).isOk());

  const Status wrong = values.check<NavState>(B(2));
  EXPECT_EQ(wrong.code(), StatusCode::kWrongType);
  EXPECT_TRUE(contains(wrong.message(), "b2")) << wrong.message();
  EXPECT_TRUE(contains(wrong.message(), "ImuBias")) << wrong.message();
  EXPECT_TRUE(contains(wrong.message(), "NavState")) << wrong.message();

  const Status wrong_vec = values.check<Eigen::Vector3d>(Key('w', 2));
  EXPECT_EQ(wrong_vec.code(), StatusCode::kWrongType);
  EXPECT_TRUE(contains(wrong_vec.message(), "w2")) << wrong_vec.message();
  EXPECT_TRUE(contains(wrong_vec.message(), "Vector3")) << wrong_vec.message();

  const Status missing = values.check<ImuBias>(B(3));
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(missing.message(), "b3")) << missing.message();
}

TEST(Values, AtReturnsReferenceToStoredValue) {
  Values values;
  ASSERT_TRUE(values.insert(X(0), Pose3(Rot3(), Eigen::Vector3d(4, 5, 6))).isOk());
  const Pose3& ref = values.at<Pose3>(X(0));
  EXPECT_EQ(ref.translation(), Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(&ref, values.find<Pose3>(X(0)));
}

TEST(Values, AtMissingKeyFiresCheck) {
  ThrowingCheckHandler handler;
  Values values;
  ASSERT_TRUE(values.insert(X(1), Pose3()).isOk());
  EXPECT_THROW((void)values.at<Pose3>(X(3)), std::runtime_error);
  const std::string msg = checkMessage([&] { (void)values.at<Pose3>(X(3)); });
  EXPECT_TRUE(contains(msg, "x3")) << msg;
  EXPECT_TRUE(contains(msg, "NotFound")) << msg;
  EXPECT_NO_THROW((void)values.at<Pose3>(X(1)));
}

TEST(Values, AtWrongTypeFiresCheck) {
  ThrowingCheckHandler handler;
  Values values;
  ASSERT_TRUE(values.insert(X(1), Pose3()).isOk());
  EXPECT_THROW((void)values.at<Rot3>(X(1)), std::runtime_error);
  const std::string msg = checkMessage([&] { (void)values.at<NavState>(X(1)); });
  EXPECT_TRUE(contains(msg, "x1")) << msg;
  EXPECT_TRUE(contains(msg, "Pose3")) << msg;
  EXPECT_TRUE(contains(msg, "NavState")) << msg;
}

TEST(Values, HandlerIsRestoredAfterTest) {
  // The fixture above restores the handler: installing another returns our previous one.
  CheckFailureHandler before = setCheckFailureHandler(&throwingHandler);
  { ThrowingCheckHandler scoped; }
  EXPECT_EQ(setCheckFailureHandler(before), &throwingHandler);
}

TEST(Values, EraseClearAndIterate) {
  Values values;
  values.reserve(8);
  ASSERT_TRUE(values.insert(X(0), Pose3()).isOk());
  ASSERT_TRUE(values.insert(V(0), Eigen::Vector3d(Eigen::Vector3d::Zero())).isOk());
  ASSERT_TRUE(values.insert(B(0), ImuBias()).isOk());
  std::unordered_set<std::uint64_t> seen;
  for (const auto& [key, value] : values) {
    seen.insert(key.raw());
    EXPECT_GT(tangentDim(value), 0);
  }
  EXPECT_EQ(seen, (std::unordered_set<std::uint64_t>{X(0).raw(), V(0).raw(), B(0).raw()}));
  EXPECT_TRUE(values.erase(V(0)));
  EXPECT_FALSE(values.erase(V(0)));
  EXPECT_FALSE(values.exists(V(0)));
  EXPECT_EQ(values.size(), 2u);
  // A key can be inserted again after erase.
  EXPECT_TRUE(values.insert(V(0), Rot3()).isOk());
  values.clear();
  EXPECT_TRUE(values.empty());
  EXPECT_TRUE(values.begin() == values.end());
}

// ---- dimensions and ⊞ in place ----------------------------------------------------------

TEST(Values, DimAndTypeNames) {
  Values values;
  ASSERT_TRUE(values.insert(X(0), Pose3()).isOk());
  ASSERT_TRUE(values.insert(Key('r', 0), Rot3()).isOk());
  ASSERT_TRUE(values.insert(V(0), Eigen::Vector3d(Eigen::Vector3d::Zero())).isOk());
  ASSERT_TRUE(values.insert(Key('w', 0), Eigen::VectorXd(Eigen::VectorXd::Zero(5))).isOk());
  ASSERT_TRUE(values.insert(B(0), ImuBias()).isOk());
  ASSERT_TRUE(values.insert(Key('n', 0), NavState()).isOk());
  EXPECT_EQ(values.dim(X(0)), 6);
  EXPECT_EQ(values.dim(Key('r', 0)), 3);
  EXPECT_EQ(values.dim(V(0)), 3);
  EXPECT_EQ(values.dim(Key('w', 0)), 5);
  EXPECT_EQ(values.dim(B(0)), 6);
  EXPECT_EQ(values.dim(Key('n', 0)), 9);
  EXPECT_EQ(values.dim(X(42)), 0);

  EXPECT_STREQ(typeName(*values.findValue(X(0))), "Pose3");
  EXPECT_STREQ(typeName(*values.findValue(Key('r', 0))), "Rot3");
  EXPECT_STREQ(typeName(*values.findValue(V(0))), "Vector3");
  EXPECT_STREQ(typeName(*values.findValue(Key('w', 0))), "Vector");
  EXPECT_STREQ(typeName(*values.findValue(B(0))), "ImuBias");
  EXPECT_STREQ(typeName(*values.findValue(Key('n', 0))), "NavState");
  EXPECT_EQ(tangentDim(Value(Eigen::VectorXd(Eigen::VectorXd::Zero(0)))), 0);
  EXPECT_EQ(tangentDim(Value(NavState())), 9);
}

TEST(Values, BoxplusInPlaceMatchesTraits) {
  std::mt19937 rng(7);
  const Pose3 T = test::randomPose3(rng);
  const Rot3 R = test::randomRot3(rng);
  const Eigen::Vector3d v = test::randomVector<3>(rng);
  const Eigen::VectorXd w = test::randomVectorX(rng, 5);
  const ImuBias b = test::randomImuBias(rng);
  const NavState s = test::randomNavState(rng);
  Values values;
  ASSERT_TRUE(values.insert(X(0), T).isOk());
  ASSERT_TRUE(values.insert(Key('r', 0), R).isOk());
  ASSERT_TRUE(values.insert(V(0), v).isOk());
  ASSERT_TRUE(values.insert(Key('w', 0), w).isOk());
  ASSERT_TRUE(values.insert(B(0), b).isOk());
  ASSERT_TRUE(values.insert(Key('n', 0), s).isOk());

  const Vector6 d6 = test::randomVector<6>(rng, 0.5);
  const Eigen::Vector3d d3 = test::randomVector<3>(rng, 0.5);
  const Eigen::VectorXd d5 = test::randomVectorX(rng, 5, 0.5);
  const Vector6 db = test::randomVector<6>(rng, 0.5);
  const Vector9 d9 = test::randomVector<9>(rng, 0.5);
  const Eigen::Vector3d dv = test::randomVector<3>(rng, 0.5);
  EXPECT_TRUE(values.boxplusInPlace(X(0), d6.data()).isOk());
  EXPECT_TRUE(values.boxplusInPlace(Key('r', 0), d3.data()).isOk());
  EXPECT_TRUE(values.boxplusInPlace(V(0), dv.data()).isOk());
  EXPECT_TRUE(values.boxplusInPlace(Key('w', 0), d5.data()).isOk());
  EXPECT_TRUE(values.boxplusInPlace(B(0), db.data()).isOk());
  EXPECT_TRUE(values.boxplusInPlace(Key('n', 0), d9.data()).isOk());

  EXPECT_TRUE(values.at<Pose3>(X(0)).isApprox(T.boxplus(d6), 1e-15));
  EXPECT_TRUE(values.at<Rot3>(Key('r', 0)).isApprox(R.boxplus(d3), 1e-15));
  EXPECT_TRUE(values.at<Eigen::Vector3d>(V(0)).isApprox(v + dv, 1e-15));
  EXPECT_TRUE(values.at<Eigen::VectorXd>(Key('w', 0)).isApprox(w + d5, 1e-15));
  EXPECT_TRUE(values.at<ImuBias>(B(0)).vector().isApprox(b.boxplus(db).vector(), 1e-15));
  EXPECT_TRUE(values.at<NavState>(Key('n', 0)).isApprox(s.boxplus(d9), 1e-15));

  // The free function on a bare Value does the same.
  Value value(std::in_place_type<Pose3>, T);
  boxplusInPlace(&value, d6.data());
  EXPECT_TRUE(std::get<Pose3>(value).isApprox(T.boxplus(d6), 1e-15));
}

TEST(Values, BoxplusInPlaceOnMissingKeyIsNotFound) {
  Values values;
  const Vector6 d = Vector6::Zero();
  const Status s = values.boxplusInPlace(X(5), d.data());
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(s.message(), "x5")) << s.message();
}

TEST(Values, CopiesAreIndependent) {
  Values a;
  ASSERT_TRUE(a.insert(V(0), Eigen::Vector3d(1, 1, 1)).isOk());
  Values b = a;
  const Eigen::Vector3d d(1, 0, 0);
  EXPECT_TRUE(b.boxplusInPlace(V(0), d.data()).isOk());
  EXPECT_EQ(a.at<Eigen::Vector3d>(V(0)), Eigen::Vector3d(1, 1, 1));
  EXPECT_EQ(b.at<Eigen::Vector3d>(V(0)), Eigen::Vector3d(2, 1, 1));
}

}  // namespace
}  // namespace canopy

namespace canopy {
namespace {

// KeyTable against std::unordered_map: many clears of different sizes (reusing the storage,
// growing past it), keys of several characters, present and absent lookups.
TEST(KeyTable, AgreesWithUnorderedMapOverManyClears) {
  std::mt19937_64 rng(11);
  KeyTable table;
  for (int round = 0; round < 200; ++round) {
    const std::size_t n = 1 + rng() % 300;
    table.clear(round % 3 == 0 ? n : 0);  // sometimes no size hint: it must grow
    std::unordered_map<Key, int> reference;
    for (std::size_t i = 0; i < n; ++i) {
      const Key k("xvbl"[rng() % 4], rng() % 500);
      const int value = static_cast<int>(rng() % 1000);
      const auto [stored, inserted] = table.insert(k, value);
      const auto [it, ref_inserted] = reference.try_emplace(k, value);
      ASSERT_EQ(inserted, ref_inserted);
      ASSERT_EQ(stored, it->second);
    }
    ASSERT_EQ(table.size(), reference.size());
    for (int probe = 0; probe < 400; ++probe) {
      const Key k("xvbl"[rng() % 4], rng() % 500);
      const auto it = reference.find(k);
      ASSERT_EQ(table.find(k), it == reference.end() ? -1 : it->second) << k;
      ASSERT_EQ(table.contains(k), it != reference.end());
    }
  }
  KeyTable empty;
  EXPECT_EQ(empty.find(X(1)), -1);
  EXPECT_EQ(empty.size(), 0u);
}

}  // namespace
}  // namespace canopy
