#include "core/bayes_tree/bayes_tree.h"

#include <algorithm>
#include <sstream>

#include "core/common/check.h"

namespace canopy {

Clique* BayesTree::cliqueOf(Key key) const {
  auto it = clique_of_.find(key);
  return it == clique_of_.end() ? nullptr : it->second;
}

void BayesTree::topOf(const std::vector<Key>& keys) const {
  KeyTable& seen = scratch_.seen;
  std::vector<Clique*>& order = scratch_.top;
  seen.clear(2 * keys.size());
  order.clear();
  for (Key k : keys) {
    for (Clique* c = cliqueOf(k); c != nullptr && seen.insert(c->frontal(0), 0).second;
         c = c->parent) {
      order.push_back(c);
    }
  }
}

void BayesTree::collectTop(const std::vector<Key>& keys, std::vector<Key>* top_keys) const {
  topOf(keys);
  for (const Clique* c : scratch_.top) {
    for (int i = 0; i < c->numFrontals(); ++i) top_keys->push_back(c->frontal(i));
  }
}

void BayesTree::removeTop(const std::vector<Key>& keys, std::vector<Key>* top_keys,
                          std::vector<std::unique_ptr<Clique>>* orphans) {
  topOf(keys);
  const std::vector<Clique*>& order = scratch_.top;
  auto inTop = [&](const Clique* c) { return scratch_.seen.contains(c->frontal(0)); };
  // Orphans: children of removed cliques that are not removed themselves. Every removed
  // clique is moved from its owner (a removed clique or the root list) into the spare
  // cliques.
  num_cliques_ -= static_cast<int>(order.size());
  std::vector<std::unique_ptr<Clique>>& dead = spare_;
  for (Clique* c : order) {
    for (int i = 0; i < c->numFrontals(); ++i) {
      top_keys->push_back(c->frontal(i));
      clique_of_[c->frontal(i)] = nullptr;
    }
    num_keys_ -= static_cast<std::size_t>(c->numFrontals());
    for (auto& child : c->children) {
      if (!inTop(child.get())) {
        child->parent = nullptr;
        orphans->push_back(std::move(child));
      } else {
        dead.push_back(std::move(child));
      }
    }
    c->children.clear();
  }
  for (auto& r : roots_) {
    if (inTop(r.get())) dead.push_back(std::move(r));
  }
  roots_.erase(std::remove(roots_.begin(), roots_.end(), nullptr), roots_.end());
  for (auto& c : dead) c->parent = nullptr;
}

std::unique_ptr<Clique> BayesTree::takeSpareClique() {
  if (spare_.empty()) return std::make_unique<Clique>();
  std::unique_ptr<Clique> c = std::move(spare_.back());
  spare_.pop_back();
  return c;
}

void BayesTree::recycle(std::unique_ptr<Clique> subtree) {
  const std::size_t first = spare_.size();
  spare_.push_back(std::move(subtree));
  for (std::size_t i = first; i < spare_.size(); ++i) {
    Clique* c = spare_[i].get();
    c->parent = nullptr;
    for (auto& child : c->children) spare_.push_back(std::move(child));
    c->children.clear();
  }
}

Clique* BayesTree::attach(std::unique_ptr<Clique> clique, Clique* parent) {
  Clique* raw = clique.get();
  raw->parent = parent;
  if (parent == nullptr) {
    roots_.push_back(std::move(clique));
  } else {
    parent->children.push_back(std::move(clique));
  }
  return raw;
}

std::unique_ptr<Clique> BayesTree::detach(Clique* clique) {
  std::vector<std::unique_ptr<Clique>>& siblings =
      clique->parent == nullptr ? roots_ : clique->parent->children;
  auto it = std::find_if(siblings.begin(), siblings.end(),
                         [clique](const std::unique_ptr<Clique>& c) { return c.get() == clique; });
  // Internal invariant: callers detach cliques they found in this tree.
  CANOPY_CHECK(it != siblings.end()) << "detach: the clique is not in the tree";
  std::unique_ptr<Clique> owned = std::move(*it);
  siblings.erase(it);
  owned->parent = nullptr;
  // The walks' scratch stack (never in use here: detach is not called during a walk), so
  // that detaching allocates nothing once warm.
  std::vector<const Clique*>& stack = scratch_.stack;
  stack.assign(1, owned.get());
  while (!stack.empty()) {
    const Clique* c = stack.back();
    stack.pop_back();
    --num_cliques_;
    for (int i = 0; i < c->numFrontals(); ++i) key_nodes_.erase(&clique_of_, c->frontal(i));
    num_keys_ -= static_cast<std::size_t>(c->numFrontals());
    for (const auto& child : c->children) stack.push_back(child.get());
  }
  return owned;
}

void BayesTree::registerFrontals(Clique* clique) {
  ++num_cliques_;
  for (int i = 0; i < clique->numFrontals(); ++i) {
    const auto [it, inserted] = key_nodes_.tryEmplace(&clique_of_, clique->frontal(i));
    Clique*& entry = it->second;
    if (inserted) entry = nullptr;  // a kept node holds its last key's clique
    if (entry == nullptr) ++num_keys_;
    entry = clique;
  }
}

void BayesTree::forget(Key key) {
  auto it = clique_of_.find(key);
  if (it != clique_of_.end() && it->second == nullptr) key_nodes_.erase(&clique_of_, it);
}

void solveClique(const Clique& clique, BayesTree::DeltaMap* delta, Eigen::VectorXd* rhs_ws) {
  const CliqueLayout& L = clique.layout;
  const int nf = L.frontalDim();
  const int n = L.dim();
  // rhs = d - R_FS·δ_S, in the head of the workspace (which only grows: cliques of every size
  // pass through it).
  if (rhs_ws->size() < nf) rhs_ws->resize(nf);
  auto rhs = rhs_ws->head(nf);
  rhs = clique.conditional.matrix().col(n);
  for (std::size_t k = L.num_frontals; k < L.keys.size(); ++k) {
    const Eigen::VectorXd& ds = delta->at(L.keys[k]);
    rhs.noalias() -= clique.conditional.matrix().middleCols(L.offsets[k], ds.size()) * ds;
  }
  clique.conditional.matrix().leftCols(nf).triangularView<Eigen::Upper>().solveInPlace(rhs);
  for (int k = 0; k < L.num_frontals; ++k) {
    (*delta)[L.keys[k]] = rhs.segment(L.offsets[k], L.offsets[k + 1] - L.offsets[k]);
  }
}

int BayesTree::backSubstitute(const std::vector<Clique*>& replaced, double threshold,
                              DeltaMap* delta, std::vector<Key>* solved_keys) const {
  // The replaced cliques by their first frontal key (a key is frontal in one clique only).
  KeyTable& is_replaced = scratch_.seen;
  is_replaced.clear(2 * replaced.size());
  for (const Clique* c : replaced) is_replaced.insert(c->frontal(0), 0);
  KeyTable& moved = scratch_.moved;  // keys whose δ changed by more than the threshold
  moved.clear(2 * clique_of_.size());
  int solved = 0;
  std::vector<const Clique*>& stack = scratch_.stack;
  stack.clear();
  for (const auto& r : roots_) stack.push_back(r.get());
  Eigen::VectorXd& before = scratch_.before;
  std::vector<int>& before_size = scratch_.before_size;
  while (!stack.empty()) {
    const Clique* c = stack.back();
    stack.pop_back();
    bool needed = is_replaced.contains(c->frontal(0));
    for (std::size_t k = c->layout.num_frontals; !needed && k < c->layout.keys.size(); ++k) {
      needed = moved.contains(c->layout.keys[k]);
    }
    if (!needed) continue;  // wildfire: this subtree is left as it is
    // Remember the frontals' δ to measure the change (size 0: none yet).
    const int nf = c->numFrontals();
    before_size.assign(nf, 0);
    if (before.size() < c->layout.frontalDim()) before.resize(c->layout.frontalDim());
    for (int i = 0; i < nf; ++i) {
      auto it = delta->find(c->frontal(i));
      if (it == delta->end()) continue;
      before_size[i] = static_cast<int>(it->second.size());
      if (before_size[i] == c->layout.offsets[i + 1] - c->layout.offsets[i]) {
        before.segment(c->layout.offsets[i], before_size[i]) = it->second;
      }
    }
    solveClique(*c, delta, &scratch_.rhs);
    ++solved;
    for (int i = 0; i < nf; ++i) {
      const Eigen::VectorXd& now = delta->at(c->frontal(i));
      const bool is_new = before_size[i] != now.size();
      if (is_new ||
          (now - before.segment(c->layout.offsets[i], now.size())).cwiseAbs().maxCoeff() >
              threshold) {
        moved.insert(c->frontal(i), 0);
      }
      if (solved_keys != nullptr) solved_keys->push_back(c->frontal(i));
    }
    for (const auto& child : c->children) stack.push_back(child.get());
  }
  return solved;
}

void BayesTree::solveAll(DeltaMap* delta) const {
  for (const Clique* c : cliquesTopDown()) solveClique(*c, delta, &scratch_.rhs);
}

std::vector<const Clique*> BayesTree::cliquesTopDown() const {
  std::vector<const Clique*> out;
  for (const auto& r : roots_) out.push_back(r.get());
  for (std::size_t i = 0; i < out.size(); ++i) {
    for (const auto& child : out[i]->children) out.push_back(child.get());
  }
  return out;
}

Status BayesTree::marginalCovariance(Key key, Eigen::MatrixXd* covariance) const {
  return jointMarginalCovariance({key}, covariance);
}

Status BayesTree::jointMarginalCovariance(const std::vector<Key>& keys,
                                          Eigen::MatrixXd* covariance) const {
  // Keys in different trees are independent: zero cross blocks, each tree on its own.
  std::vector<const Clique*> root_of(keys.size(), nullptr);
  std::vector<int> dims(keys.size(), 0), offsets(keys.size() + 1, 0);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const Clique* c = cliqueOf(keys[i]);
    if (c == nullptr) {
      return Status(StatusCode::kNotFound, "key " + keys[i].toString() + " is not in the tree");
    }
    while (c->parent != nullptr) c = c->parent;
    root_of[i] = c;
    const Clique* own = cliqueOf(keys[i]);
    const int pos = own->layout.find(keys[i]);
    dims[i] = own->layout.offsets[pos + 1] - own->layout.offsets[pos];
    offsets[i + 1] = offsets[i] + dims[i];
  }
  std::vector<const Clique*> roots_seen;
  for (const Clique* r : root_of) {
    if (std::find(roots_seen.begin(), roots_seen.end(), r) == roots_seen.end())
      roots_seen.push_back(r);
  }
  if (roots_seen.size() > 1) {
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(offsets.back(), offsets.back());
    for (const Clique* r : roots_seen) {
      std::vector<Key> group;
      std::vector<std::size_t> at;
      for (std::size_t i = 0; i < keys.size(); ++i) {
        if (root_of[i] == r) {
          group.push_back(keys[i]);
          at.push_back(i);
        }
      }
      Eigen::MatrixXd part;
      CANOPY_RETURN_IF_ERROR(jointMarginalCovariance(group, &part));
      int pa = 0;
      for (std::size_t a = 0; a < at.size(); ++a) {
        int pb = 0;
        for (std::size_t b = 0; b < at.size(); ++b) {
          out.block(offsets[at[a]], offsets[at[b]], dims[at[a]], dims[at[b]]) =
              part.block(pa, pb, dims[at[a]], dims[at[b]]);
          pb += dims[at[b]];
        }
        pa += dims[at[a]];
      }
    }
    *covariance = out;
    return Status::ok();
  }
  // One tree: the deepest of the keys' cliques; all of them must be on its path to the root.
  const Clique* target = nullptr;
  int target_depth = -1;
  for (Key k : keys) {
    const Clique* c = cliqueOf(k);
    if (c == nullptr)
      return Status(StatusCode::kNotFound, "key " + k.toString() + " is not in the tree");
    int depth = 0;
    for (const Clique* p = c->parent; p != nullptr; p = p->parent) ++depth;
    if (depth > target_depth) {
      target = c;
      target_depth = depth;
    }
  }
  if (target == nullptr) return Status(StatusCode::kInvalidArgument, "no keys");
  std::vector<const Clique*> path;
  for (const Clique* c = target; c != nullptr; c = c->parent) path.push_back(c);
  for (Key k : keys) {
    if (std::find(path.begin(), path.end(), cliqueOf(k)) == path.end()) {
      return Status(StatusCode::kInvalidArgument,
                    "joint marginal covariance: " + k.toString() + " and " +
                        target->frontal(0).toString() +
                        " are not on one path from the root of the Bayes tree");
    }
  }
  std::reverse(path.begin(), path.end());

  // Σ over the kept keys K (with their dimensions), built down the path.
  std::vector<Key> K;
  std::vector<int> Kdim;
  Eigen::MatrixXd Sigma;
  auto offsetsOf = [&](const std::vector<Key>& keys, std::vector<int>* idx) {
    // Scalar indices into Σ of the given keys, in order.
    idx->clear();
    for (Key k : keys) {
      int off = 0;
      std::size_t p = 0;
      for (; p < K.size() && K[p] != k; ++p) off += Kdim[p];
      // Internal invariant: a separator is a subset of the parent's keys, kept on the path.
      CANOPY_CHECK(p < K.size()) << "separator key " << k << " missing on the path";
      for (int d = 0; d < Kdim[p]; ++d) idx->push_back(off + d);
    }
  };
  std::vector<int> sep_idx;
  for (std::size_t step = 0; step < path.size(); ++step) {
    const Clique& c = *path[step];
    const int nf = c.layout.frontalDim();
    const int ns = c.layout.separatorDim();
    const auto R = c.conditional.matrix().leftCols(nf).triangularView<Eigen::Upper>();
    const std::vector<Key> sep(c.layout.keys.begin() + c.layout.num_frontals, c.layout.keys.end());
    offsetsOf(sep, &sep_idx);
    const int nk = static_cast<int>(Sigma.rows());
    // Rinv·Rinvᵀ, and G = R⁻¹·R_FS.
    Eigen::MatrixXd Rinv = Eigen::MatrixXd::Identity(nf, nf);
    R.solveInPlace(Rinv);
    Eigen::MatrixXd Sigma_FF = Rinv * Rinv.transpose();
    Eigen::MatrixXd Sigma_FK = Eigen::MatrixXd::Zero(nf, nk);
    if (ns > 0) {
      Eigen::MatrixXd G = c.conditional.matrix().middleCols(nf, ns);
      R.solveInPlace(G);
      Eigen::MatrixXd Sigma_SK(ns, nk);
      for (int i = 0; i < ns; ++i) Sigma_SK.row(i) = Sigma.row(sep_idx[i]);
      Eigen::MatrixXd Sigma_SS(ns, ns);
      for (int j = 0; j < ns; ++j) Sigma_SS.col(j) = Sigma_SK.col(sep_idx[j]);
      Sigma_FK = -G * Sigma_SK;
      Sigma_FF += G * Sigma_SS * G.transpose();
    }
    Eigen::MatrixXd grown(nk + nf, nk + nf);
    grown.topLeftCorner(nk, nk) = Sigma;
    grown.bottomLeftCorner(nf, nk) = Sigma_FK;
    grown.topRightCorner(nk, nf) = Sigma_FK.transpose();
    grown.bottomRightCorner(nf, nf) = Sigma_FF;
    for (int i = 0; i < c.numFrontals(); ++i) {
      K.push_back(c.frontal(i));
      Kdim.push_back(c.layout.offsets[i + 1] - c.layout.offsets[i]);
    }
    Sigma = std::move(grown);
    // Keep only what the rest of the path (or the answer) needs.
    std::unordered_set<Key> needed(keys.begin(), keys.end());
    for (std::size_t later = step + 1; later < path.size(); ++later) {
      const CliqueLayout& L = path[later]->layout;
      needed.insert(L.keys.begin() + L.num_frontals, L.keys.end());
    }
    std::vector<Key> keepK;
    std::vector<int> keepDim;
    for (std::size_t p = 0; p < K.size(); ++p) {
      if (needed.count(K[p]) != 0) {
        keepK.push_back(K[p]);
        keepDim.push_back(Kdim[p]);
      }
    }
    if (keepK.size() != K.size()) {
      std::vector<int> idx;
      offsetsOf(keepK, &idx);
      Eigen::MatrixXd pruned(idx.size(), idx.size());
      for (std::size_t a = 0; a < idx.size(); ++a) {
        for (std::size_t b = 0; b < idx.size(); ++b) pruned(a, b) = Sigma(idx[a], idx[b]);
      }
      Sigma = std::move(pruned);
      K = std::move(keepK);
      Kdim = std::move(keepDim);
    }
  }
  std::vector<int> idx;
  offsetsOf(keys, &idx);
  Eigen::MatrixXd out(idx.size(), idx.size());
  for (std::size_t a = 0; a < idx.size(); ++a) {
    for (std::size_t b = 0; b < idx.size(); ++b) out(a, b) = Sigma(idx[a], idx[b]);
  }
  *covariance = 0.5 * (out + out.transpose());
  return Status::ok();
}

BayesTreeStats BayesTree::stats() const {
  BayesTreeStats s;
  std::vector<std::pair<const Clique*, int>> stack;
  for (const auto& r : roots_) stack.push_back({r.get(), 1});
  while (!stack.empty()) {
    auto [c, depth] = stack.back();
    stack.pop_back();
    ++s.cliques;
    s.max_clique_frontals = std::max(s.max_clique_frontals, c->numFrontals());
    s.max_clique_dim = std::max(s.max_clique_dim, c->layout.dim());
    s.height = std::max(s.height, depth);
    for (const auto& child : c->children) stack.push_back({child.get(), depth + 1});
  }
  return s;
}

std::string BayesTree::checkInvariants() const {
  std::ostringstream err;
  std::unordered_set<Key> seen;
  for (const Clique* c : cliquesTopDown()) {
    const CliqueLayout& L = c->layout;
    if (L.num_frontals <= 0) err << "a clique without frontals; ";
    if (static_cast<int>(c->conditional.rows()) != L.frontalDim() ||
        static_cast<int>(c->conditional.cols()) != L.dim() + 1) {
      err << "conditional of " << c->frontal(0) << " has the wrong shape; ";
    }
    for (int i = 0; i < L.num_frontals; ++i) {
      if (!seen.insert(L.keys[i]).second) err << L.keys[i] << " is frontal twice; ";
      if (cliqueOf(L.keys[i]) != c) err << L.keys[i] << " maps to another clique; ";
    }
    for (const auto& child : c->children) {
      if (child->parent != c) err << "child of " << c->frontal(0) << " has a wrong parent; ";
    }
    if (c->parent == nullptr) {
      if (L.num_frontals != static_cast<int>(L.keys.size()))
        err << "root of " << c->frontal(0) << " has a separator; ";
      continue;
    }
    for (std::size_t k = L.num_frontals; k < L.keys.size(); ++k) {
      if (c->parent->layout.find(L.keys[k]) < 0) {
        err << "separator key " << L.keys[k] << " of " << c->frontal(0)
            << " is not in its parent; ";
      }
    }
  }
  if (seen.size() != num_keys_)
    err << "key map has " << num_keys_ << " keys, tree " << seen.size() << "; ";
  std::size_t mapped = 0;
  for (const auto& [key, clique] : clique_of_) mapped += clique != nullptr ? 1 : 0;
  if (mapped != num_keys_)
    err << "key map counts " << num_keys_ << " keys, holds " << mapped << "; ";
  return err.str();
}

}  // namespace canopy
