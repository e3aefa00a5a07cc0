// Isam2::writeState (isam2.h): the whole state as exact text, for tests that compare two
// states bit for bit (a failed update must leave the solver as it was).
#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "core/isam2/isam2.h"

namespace canopy {
namespace {

// %a prints a double exactly (hexfloat), so equal text means equal bits (NaN payloads aside).
void writeNumber(std::ostream& out, double x) {
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), " %a", x);
  out << buffer;
}

template <class Derived>
void writeMatrix(std::ostream& out, const Eigen::DenseBase<Derived>& m) {
  out << " [" << m.rows() << "x" << m.cols();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) writeNumber(out, m(i, j));
  }
  out << "]";
}

void writeBits(std::ostream& out, const Pose3& p) {
  writeMatrix(out, p.rotation().matrix());
  writeMatrix(out, p.translation());
}
void writeBits(std::ostream& out, const Rot3& r) { writeMatrix(out, r.matrix()); }
void writeBits(std::ostream& out, const ImuBias& b) {
  writeMatrix(out, b.acc);
  writeMatrix(out, b.gyro);
}
void writeBits(std::ostream& out, const NavState& n) {
  writeBits(out, n.pose());
  writeMatrix(out, n.velocity());
}
template <class V>
void writeBits(std::ostream& out, const V& v) {
  writeMatrix(out, v);
}

void writeValues(std::ostream& out, const char* name, const Values& values) {
  std::map<Key, const Value*> sorted;
  for (const auto& [key, value] : values) sorted.emplace(key, &value);
  out << name << " " << sorted.size() << "\n";
  for (const auto& [key, value] : sorted) {
    out << "  " << key << " " << typeName(*value);
    std::visit([&](const auto& v) { writeBits(out, v); }, *value);
    out << "\n";
  }
}

template <class Map>
void writeDeltas(std::ostream& out, const char* name, const Map& delta) {
  std::map<Key, const Eigen::VectorXd*> sorted;
  for (const auto& [key, d] : delta) sorted.emplace(key, &d);
  out << name << " " << sorted.size() << "\n";
  for (const auto& [key, d] : sorted) {
    out << "  " << key;
    writeMatrix(out, *d);
    out << "\n";
  }
}

void writeKeys(std::ostream& out, const std::vector<Key>& keys) {
  for (Key k : keys) out << " " << k;
}

void writeLinear(std::ostream& out, const CachedLinearization& l) {
  switch (l.form) {
    case CachedLinearization::Form::kJacobian:
      out << " jacobian";
      writeKeys(out, l.jacobian.keys());
      writeMatrix(out, l.jacobian.matrix());
      break;
    case CachedLinearization::Form::kHessian:
      out << " hessian";
      writeKeys(out, l.hessian.keys());
      writeMatrix(out, l.hessian.augmentedInformation());
      break;
    case CachedLinearization::Form::kSchur:
      out << " schur";
      writeKeys(out, l.schur.keys());
      writeMatrix(out, l.schur.U());
      break;
  }
}

void writeMarginal(std::ostream& out, const CliqueMarginal& m) {
  if (const auto* j = std::get_if<JacobianFactor>(&m)) {
    out << " jacobian";
    writeKeys(out, j->keys());
    writeMatrix(out, j->matrix());
  } else if (const auto* h = std::get_if<HessianFactor>(&m)) {
    out << " hessian";
    writeKeys(out, h->keys());
    writeMatrix(out, h->augmentedInformation());
  } else {
    out << " none";
  }
}

}  // namespace

void Isam2::writeState(std::ostream* out_ptr) const {
  std::ostream& out = *out_ptr;
  out << "updates " << update_count_ << " dogleg_delta";
  writeNumber(out, dogleg_delta_);
  out << "\n";
  writeValues(out, "theta", theta_);
  writeValues(out, "estimate", estimate_);
  writeDeltas(out, "delta", delta_);
  writeDeltas(out, "newton", newton_);
  // Factors by slot: the same objects (addresses), empty slots included, since they decide
  // where the next factor goes.
  out << "factors " << graph_.size() << " in " << graph_.numSlots() << " slots\n";
  for (FactorSlot s = 0; s < graph_.numSlots(); ++s) {
    const NonlinearFactor* f = graph_.at(s);
    out << "  " << s;
    if (f == nullptr) {
      out << " empty\n";
      continue;
    }
    out << " " << static_cast<const void*>(f);
    writeKeys(out, f->keys());
    if (s < linear_valid_.size() && linear_valid_[s]) writeLinear(out, linear_cache_[s]);
    out << "\n";
  }
  std::map<Key, std::vector<FactorSlot>> index(variable_index_.begin(), variable_index_.end());
  out << "variable index " << index.size() << "\n";
  for (const auto& [key, slots] : index) {
    out << "  " << key;
    for (FactorSlot s : slots) out << " " << s;
    out << "\n";
  }
  // The tree, depth first from the roots in their order, children in theirs.
  out << "tree " << tree_.numCliques() << " cliques\n";
  std::vector<std::pair<const Clique*, int>> stack;
  for (auto it = tree_.roots().rbegin(); it != tree_.roots().rend(); ++it) stack.push_back({it->get(), 0});
  while (!stack.empty()) {
    const auto [c, depth] = stack.back();
    stack.pop_back();
    out << std::string(2 + 2 * depth, ' ') << static_cast<const void*>(c) << " frontals "
        << c->layout.num_frontals << ":";
    writeKeys(out, c->layout.keys);
    for (int o : c->layout.offsets) out << " " << o;
    writeMatrix(out, c->conditional.matrix());
    writeMarginal(out, c->marginal);
    out << "\n";
    for (auto it = c->children.rbegin(); it != c->children.rend(); ++it) {
      stack.push_back({it->get(), depth + 1});
    }
  }
}

}  // namespace canopy
