// Key: names a variable by a character and an index, e.g. X(3) for the pose of keyframe 3.
// Packed in 64 bits (character in the top 8, index in the low 56) so it is cheap to hash,
// compare and store. Printed as "x3".
#pragma once

#include <cstdint>
#include <functional>
#include <ostream>
#include <string>

namespace canopy {

class Key {
 public:
  static constexpr int kIndexBits = 56;
  static constexpr std::uint64_t kMaxIndex = (std::uint64_t{1} << kIndexBits) - 1;

  constexpr Key() = default;
  // `index` must be at most kMaxIndex.
  constexpr Key(char chr, std::uint64_t index)
      : raw_((std::uint64_t{static_cast<unsigned char>(chr)} << kIndexBits) | (index & kMaxIndex)) {
  }

  static constexpr Key fromRaw(std::uint64_t raw) {
    Key k;
    k.raw_ = raw;
    return k;
  }

  constexpr char chr() const { return static_cast<char>(raw_ >> kIndexBits); }
  constexpr std::uint64_t index() const { return raw_ & kMaxIndex; }
  constexpr std::uint64_t raw() const { return raw_; }
  std::string toString() const;

  constexpr bool operator==(Key o) const { return raw_ == o.raw_; }
  constexpr bool operator!=(Key o) const { return raw_ != o.raw_; }
  constexpr bool operator<(Key o) const { return raw_ < o.raw_; }

 private:
  std::uint64_t raw_ = 0;
};

std::ostream& operator<<(std::ostream& os, Key key);

// The keys of a keyframe's state (DESIGN.md): pose, velocity, IMU bias; L for landmarks.
constexpr Key X(std::uint64_t i) { return Key('x', i); }
constexpr Key V(std::uint64_t i) { return Key('v', i); }
constexpr Key B(std::uint64_t i) { return Key('b', i); }
constexpr Key L(std::uint64_t i) { return Key('l', i); }

}  // namespace canopy

template <>
struct std::hash<canopy::Key> {
  std::size_t operator()(canopy::Key k) const noexcept {
    // splitmix64 finalizer: keys differ mostly in their low bits.
    std::uint64_t z = k.raw() + 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return static_cast<std::size_t>(z ^ (z >> 31));
  }
};
