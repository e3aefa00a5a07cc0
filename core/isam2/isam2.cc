#include "core/isam2/isam2.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <tuple>
#include <unordered_set>

#include "core/bayes_tree/symbolic_elimination.h"
#include "core/common/grow_capacity.h"
#include "core/common/reset_keeping_storage.h"
#include "core/common/timing.h"
#include "core/inference/ordering.h"
#include "core/isam2/isam2_staged.h"
#include "core/isam2/linearize_for.h"

namespace canopy {
namespace {

using Clock = SteadyClock;

const std::vector<FactorSlot> kNoSlots;

// Counting sort of the items 0..n-1 by their group (group_of[i] in [0, num_groups), or -1
// for none): the items of group g are (*items)[(*begin)[g] .. (*begin)[g + 1]), increasing.
void groupBy(const std::vector<int>& group_of, int num_groups, std::vector<int>* begin,
             std::vector<int>* items) {
  std::vector<int>& b = *begin;
  b.assign(num_groups + 1, 0);
  for (int g : group_of) {
    if (g >= 0) ++b[g + 1];
  }
  for (int g = 0; g < num_groups; ++g) b[g + 1] += b[g];
  items->resize(b.back());
  // Placing item i advances b[g] to the end of group g; then shift the ends back to starts.
  for (int i = 0; i < static_cast<int>(group_of.size()); ++i) {
    if (group_of[i] >= 0) (*items)[b[group_of[i]]++] = i;
  }
  for (int g = num_groups; g > 0; --g) b[g] = b[g - 1];
  b[0] = 0;
}

}  // namespace

Isam2::Isam2(const Isam2Options& options)
    : options_(options),
      dogleg_delta_(options.dogleg.initial_delta),
      staged_(std::make_unique<Staged>()) {
  graph_.setReuseSlots(options_.find_unused_factor_slots);
  if (options_.threads > 1) pool_ = std::make_unique<ThreadPool>(options_.threads);
}

Isam2::~Isam2() = default;
Isam2::Isam2(Isam2&&) noexcept = default;
Isam2& Isam2::operator=(Isam2&&) noexcept = default;

const std::vector<FactorSlot>& Isam2::factorsOf(Key key) const {
  auto it = variable_index_.find(key);
  return it == variable_index_.end() ? kNoSlots : it->second;
}

Status Isam2::checkThreshold(Key key, int dim) const {
  if (options_.relinearize_thresholds.empty()) return Status::ok();
  auto it = options_.relinearize_thresholds.find(key.chr());
  if (it == options_.relinearize_thresholds.end()) {
    return Status(StatusCode::kInvalidArgument,
                  "no relinearization threshold for key " + key.toString() + " (character '" +
                      std::string(1, key.chr()) + "' is not in relinearize_thresholds)");
  }
  if (it->second.size() != dim) {
    return Status(StatusCode::kInvalidArgument,
                  "relinearization threshold for '" + std::string(1, key.chr()) + "' has " +
                      std::to_string(it->second.size()) + " entries, key " + key.toString() +
                      " has dimension " + std::to_string(dim));
  }
  return Status::ok();
}

bool Isam2::aboveThreshold(Key key, const Eigen::VectorXd& d) const {
  if (options_.relinearize_thresholds.empty()) {
    return d.size() > 0 && d.cwiseAbs().maxCoeff() > options_.relinearize_threshold;
  }
  // Every key's character and dimension were checked when its value was new.
  const Eigen::VectorXd& thr = options_.relinearize_thresholds.find(key.chr())->second;
  return (d.cwiseAbs().array() > thr.array()).any();
}

Status Isam2::validate(const FactorGraph& new_factors, const Values& new_values,
                       const Isam2UpdateParams& params) const {
  // Scratch sets from the reused staging (validate runs before staging starts).
  KeyTable& used_new = staged_->used_new;
  used_new.clear(new_values.size());
  for (const auto& [key, value] : new_values) {
    if (theta_.exists(key)) {
      return Status(StatusCode::kAlreadyExists,
                    "new value for " + key.toString() + ", which the solver already has");
    }
  }
  for (FactorSlot s = 0; s < new_factors.numSlots(); ++s) {
    const NonlinearFactor* f = new_factors.at(s);
    if (f == nullptr) continue;
    if (f->keys().empty()) {
      return Status(StatusCode::kInvalidArgument,
                    "new factor " + std::to_string(s) + " has no keys");
    }
    if (!f->construction().isOk()) {
      return Status(f->construction().code(),
                    "new factor " + std::to_string(s) + ": " + f->construction().message());
    }
    for (Key k : f->keys()) {
      if (new_values.exists(k)) {
        used_new.insert(k, 0);
      } else if (!theta_.exists(k)) {
        return Status(StatusCode::kNotFound, "new factor " + std::to_string(s) + " uses key " +
                                                 k.toString() + ", which has no value");
      }
    }
  }
  KeyTable& marg = staged_->marg_check;
  marg.clear(params.marginalize_keys.size());
  for (Key k : params.marginalize_keys) {
    if (!theta_.exists(k) && !new_values.exists(k)) {
      return Status(StatusCode::kNotFound, "cannot marginalize " + k.toString() +
                                               ": it is neither in the solver nor new");
    }
    if (!marg.insert(k, 0).second) {
      return Status(StatusCode::kInvalidArgument,
                    "cannot marginalize " + k.toString() + " twice in one update");
    }
  }
  for (const auto& [s, k] : params.extended_factor_keys) {
    auto refuse = [&, s = s, k = k](StatusCode code, const char* why) {
      return Status(code, "extended factor slot " + std::to_string(s) + ", key " + k.toString() +
                              ": " + why);
    };
    const NonlinearFactor* f = graph_.at(s);
    if (f == nullptr) return refuse(StatusCode::kNotFound, "the slot is empty");
    if (std::find(f->keys().begin(), f->keys().end(), k) == f->keys().end()) {
      return refuse(StatusCode::kInvalidArgument, "the factor has no such key");
    }
    const std::vector<FactorSlot>& indexed = factorsOf(k);
    if (std::find(indexed.begin(), indexed.end(), s) != indexed.end()) {
      return refuse(StatusCode::kInvalidArgument, "the key is not new to the factor");
    }
    if (std::find(params.remove_factor_slots.begin(), params.remove_factor_slots.end(), s) !=
        params.remove_factor_slots.end()) {
      return refuse(StatusCode::kInvalidArgument, "the slot is also removed");
    }
    if (marg.contains(k)) {
      return refuse(StatusCode::kInvalidArgument, "the key is also marginalized");
    }
    if (new_values.exists(k)) {
      used_new.insert(k, 0);
    } else if (!theta_.exists(k)) {
      return refuse(StatusCode::kNotFound, "the key has no value");
    }
  }
  for (const auto& [key, value] : new_values) {
    if (!used_new.contains(key)) {
      return Status(StatusCode::kInvalidArgument,
                    "new value for " + key.toString() + " is not used by any new factor");
    }
  }
  std::vector<char>& seen = staged_->remove_seen;
  if (seen.size() < graph_.numSlots()) seen.resize(graph_.numSlots(), 0);
  Status removal = Status::ok();
  for (FactorSlot s : params.remove_factor_slots) {
    if (graph_.at(s) == nullptr) {
      removal = Status(StatusCode::kNotFound,
                       "cannot remove factor slot " + std::to_string(s) + ": it is empty");
      break;
    }
    if (seen[s] != 0) {
      removal = Status(StatusCode::kInvalidArgument,
                       "factor slot " + std::to_string(s) + " is removed twice");
      break;
    }
    seen[s] = 1;
  }
  for (FactorSlot s : params.remove_factor_slots) {
    if (s < seen.size()) seen[s] = 0;
  }
  CANOPY_RETURN_IF_ERROR(removal);
  if (params.unconstrained_group < 0) {
    return Status(
        StatusCode::kInvalidArgument,
        "unconstrained_group is negative (" + std::to_string(params.unconstrained_group) + ")");
  }
  for (const auto& [key, group] : params.constrained_keys) {
    if (group < 0) {
      return Status(
          StatusCode::kInvalidArgument,
          "constrained key " + key.toString() + " has negative group " + std::to_string(group));
    }
  }
  // The thresholds are fixed options: the keys already in θ passed this check when new.
  for (const auto& [key, value] : new_values) {
    CANOPY_RETURN_IF_ERROR(checkThreshold(key, tangentDim(value)));
  }
  return Status::ok();
}

void Isam2Result::clear() {
  resetKeepingStorage(this, &Isam2Result::new_factor_slots, &Isam2Result::keys_with_removed_factors,
                      &Isam2Result::unused_keys, &Isam2Result::marginalized_keys,
                      &Isam2Result::marginal_factor_slots, &Isam2Result::marginalized_factor_slots,
                      &Isam2Result::detail);
}

Isam2Result Isam2::update(FactorGraph&& new_factors, const Values& new_values,
                          const Isam2UpdateParams& params) {
  Isam2Result result;
  (void)update(std::move(new_factors), new_values, params, &result);
  return result;
}

Status Isam2::update(FactorGraph&& new_factors, const Values& new_values,
                     const Isam2UpdateParams& params, Isam2Result* result_ptr) {
  const auto t0 = Clock::now();
  Isam2Result& result = *result_ptr;
  result.clear();
  result.status = validate(new_factors, new_values, params);
  if (!result.status.isOk()) return result.status;
  if (options_.evaluate_nonlinear_error) {
    double e = 0.0;
    if (graph_.error(calculateEstimate(), &e).isOk()) result.error_before = e;
  }

  // The update's staging, reused: cleared before it returns (the dropped factors of a
  // failed update go then).
  Staged& staged = *staged_;
  staged.params = &params;
  staged.new_values = &new_values;
  // The caller's graph is drained: its emptied slots need no free list (which would
  // allocate in it every update).
  new_factors.setReuseSlots(false);
  for (FactorSlot s = 0; s < new_factors.numSlots(); ++s) {
    std::unique_ptr<NonlinearFactor> f;
    if (new_factors.remove(s, &f).isOk()) staged.new_factors.push_back(std::move(f));
  }
  for (const auto& [key, value] : new_values) staged.new_keys.push_back(key);
  staged.removed.insert(params.remove_factor_slots.begin(), params.remove_factor_slots.end());
  for (const auto& [s, k] : params.extended_factor_keys) staged.extended.push_back(s);
  std::sort(staged.extended.begin(), staged.extended.end());
  staged.extended.erase(std::unique(staged.extended.begin(), staged.extended.end()),
                        staged.extended.end());

  // Fluid relinearization (§C.9): variables whose δ is over the threshold.
  const auto t_relin = Clock::now();
  const bool check_relin = options_.enable_relinearization && !params.skip_relinearization &&
                           (params.force_relinearize || options_.relinearize_skip <= 1 ||
                            update_count_ % options_.relinearize_skip == 0);
  if (check_relin) {
    const std::unordered_set<Key>* frozen = params.no_relin_keys;
    for (const auto& [key, d] : delta_) {
      if ((frozen == nullptr || frozen->count(key) == 0) && aboveThreshold(key, d)) {
        staged.relin.push_back(key);
        staged.relin_set.insert(key, 0);
      }
    }
  }
  result.seconds_relinearize += secondsSince(t_relin);

  result.status = stageAndEliminate(&staged);
  if (result.status.isOk() && !params.marginalize_keys.empty()) {
    // The keys to marginalize, less those the update leaves with no factor (GTSAM #2479).
    for (Key k : params.marginalize_keys) {
      if (!std::binary_search(staged.unused_keys.begin(), staged.unused_keys.end(), k))
        staged.marg.push_back(k);
    }
    std::sort(staged.marg.begin(), staged.marg.end());
    result.status = stageMarginalization(&staged);
  }
  if (!result.status.isOk()) {
    rollback(&staged);
    recycleLinear(&staged);
    for (auto& c : staged.cliques) {
      if (c != nullptr) tree_.recycle(std::move(c));
    }
    staged.clear();
    return result.status;
  }
  commit(&staged, &result);
  recycleLinear(&staged);
  staged.clear();
  ++update_count_;
  if (options_.evaluate_nonlinear_error) {
    double e = 0.0;
    if (graph_.error(calculateEstimate(), &e).isOk()) result.error_after = e;
  }
  result.seconds_total = secondsSince(t0);
  return result.status;
}

CachedLinearization Isam2::takeSpareLinear(const NonlinearFactor& factor) {
  const CachedLinearization::Form form = detail::linearFormFor(factor, options_.factorization);
  if (form == CachedLinearization::Form::kSchur && !schur_spare_.empty()) {
    // Schur buffers differ in size as the tracks do (a smart factor grows by a view each
    // keyframe): the smallest one it fits in, else the largest (which grows least), so that
    // a steady state reuses them without reallocating, and a small factor does not take
    // (and keep) a long track's storage.
    int cols = 0;
    for (Key k : factor.keys()) cols += theta_.dim(k);
    auto it = schur_spare_.lower_bound(cols);
    if (it == schur_spare_.end()) it = std::prev(it);
    SchurSpares::node_type node = schur_spare_.extract(it);
    CachedLinearization l = std::move(node.mapped());
    schur_spare_nodes_.push_back(std::move(node));
    return l;
  }
  std::vector<CachedLinearization>& spare = linear_spare_[static_cast<int>(form)];
  if (form == CachedLinearization::Form::kSchur || spare.empty()) {
    CachedLinearization fresh;
    fresh.form = form;
    return fresh;
  }
  CachedLinearization l = std::move(spare.back());
  spare.pop_back();
  return l;
}

void Isam2::recycleLinear(Staged* staged) {
  auto recycle = [&](CachedLinearization* l) {
    if (l->form != CachedLinearization::Form::kSchur) {
      linear_spare_[static_cast<int>(l->form)].push_back(std::move(*l));
      return;
    }
    const int capacity = l->schur.capacity();
    if (schur_spare_nodes_.empty()) {
      schur_spare_.emplace(capacity, std::move(*l));
      return;
    }
    SchurSpares::node_type node = std::move(schur_spare_nodes_.back());
    schur_spare_nodes_.pop_back();
    node.key() = capacity;
    node.mapped() = std::move(*l);
    schur_spare_.insert(std::move(node));
  };
  // Only the fresh top slots hold a buffer (the others' stay empty).
  for (std::size_t i = 0; i < staged->top_slot_linear.size(); ++i) {
    if (staged->top_slot_fresh[i]) recycle(&staged->top_slot_linear[i]);
  }
  for (CachedLinearization& l : staged->new_linear) recycle(&l);
  for (CachedLinearization& l : staged->marginal_linear) recycle(&l);
  staged->top_slot_linear.clear();
  staged->new_linear.clear();
  staged->marginal_linear.clear();
}

void Isam2::rollback(Staged* staged) {
  for (auto& [key, value] : staged->theta_undo) theta_.insertOrAssign(key, value);
  for (Key k : staged->new_keys) theta_.erase(k);
}

Status Isam2::stageAndEliminate(Staged* st) {
  const auto t_relin = Clock::now();
  // Marked variables: touched by new or removed factors, relinearized, or asked for, plus
  // every variable sharing a factor with a relinearized one (those factors change).
  TopWorkspace& ws = top_ws_;
  ws.observed.clear(2 * theta_.size());
  for (const auto& f : st->new_factors) {
    for (Key k : f->keys()) {
      if (ws.observed.insert(k, 0).second) st->observed.push_back(k);
    }
  }
  // An extended factor is as if removed and added anew: all its keys are observed.
  for (FactorSlot s : st->extended) {
    for (Key k : graph_.at(s)->keys()) {
      if (ws.observed.insert(k, 0).second) st->observed.push_back(k);
    }
  }
  std::vector<Key>& marked = st->marked;
  ws.marked.clear(2 * theta_.size());
  auto mark = [&](Key k) {
    if (ws.marked.insert(k, 0).second) marked.push_back(k);
  };
  for (Key k : st->observed) mark(k);
  for (FactorSlot s : st->removed) {
    for (Key k : graph_.at(s)->keys()) mark(k);
  }
  for (Key k : st->relin) {
    mark(k);
    for (FactorSlot s : factorsOf(k)) {
      for (Key j : graph_.at(s)->keys()) mark(j);
    }
  }
  for (Key k : st->params->extra_reelim_keys) {
    if (theta_.exists(k)) mark(k);
  }

  // The affected top: every clique on a path from a marked variable to the root (§C.8).
  std::vector<Key>& top_keys = st->top_keys;
  tree_.collectTop(st->marked, &top_keys);
  ws.affected.clear(2 * theta_.size());
  auto affect = [&](Key k) {
    if (ws.affected.insert(k, 0).second) st->affected.push_back(k);
  };
  for (Key k : top_keys) affect(k);
  for (Key k : st->new_keys) affect(k);
  const std::size_t total = theta_.size() + st->new_keys.size();
  if (static_cast<double>(st->affected.size()) > options_.full_reelimination_fraction * total) {
    st->full = true;
  }
  if (st->full) {
    st->marked.clear();
    for (const auto& [key, value] : theta_) {
      st->marked.push_back(key);
      affect(key);
    }
  }

  // Relinearize: θ ← θ ⊞ δ for the relinearized variables (undone on failure).
  for (Key k : st->relin) {
    st->theta_undo.emplace_back(k, *theta_.findValue(k));
    (void)theta_.boxplusInPlace(k, delta_.at(k).data());  // k has a δ, so it is in θ
  }
  for (const auto& [key, value] : *st->new_values) theta_.insertOrAssign(key, value);

  // Orphans: children of top cliques that are not in the top themselves.
  if (!st->full) {
    // A clique is known by its first frontal key (a key is frontal in one clique only).
    KeyTable& top = st->top_cliques;
    top.clear(top_keys.size());
    for (Key k : top_keys) top.insert(tree_.cliqueOf(k)->frontal(0), 0);
    for (Key k : top_keys) {
      const Clique* c = tree_.cliqueOf(k);
      if (c->frontal(0) != k) continue;  // each top clique once, from its first frontal
      for (const auto& child : c->children) {
        if (!top.contains(child->frontal(0))) st->orphans.push_back(child.get());
      }
    }
    // In key order, not in the set's pointer order: where the cliques were allocated must
    // not change the ordering's input or the order in which marginals are summed.
    std::sort(st->orphans.begin(), st->orphans.end(),
              [](const Clique* a, const Clique* b) { return a->frontal(0) < b->frontal(0); });
  }

  // Factors of the top: those whose variables are all affected (the others' information is
  // inside the orphans' cached marginals). Each is met once, from its first key.
  for (Key k : st->affected) {
    for (FactorSlot s : factorsOf(k)) {
      const std::vector<Key>& keys = graph_.at(s)->keys();
      if (keys.front() != k || st->removed.count(s) != 0) continue;
      bool inside = true;
      for (Key j : keys) inside = inside && ws.affected.contains(j);
      if (inside) st->top_slots.push_back(s);
    }
  }
  std::sort(st->top_slots.begin(), st->top_slots.end());  // deterministic order
  st->top_slot_linear.resize(st->top_slots.size());
  st->top_slot_fresh.assign(st->top_slots.size(), 0);
  // The factors to linearize: stale top slots (their variables moved, or no cache), then the
  // new factors (at θ, which now holds the new values). Independent of each other, so they
  // may run on several threads; the first failure in this order is reported.
  std::vector<int>& work = ws.linearize;
  work.clear();
  for (std::size_t i = 0; i < st->top_slots.size(); ++i) {
    const FactorSlot s = st->top_slots[i];
    bool stale = !options_.cache_linearized_factors || s >= linear_valid_.size() ||
                 !linear_valid_[s] ||
                 std::binary_search(st->extended.begin(), st->extended.end(), s);
    for (Key k : graph_.at(s)->keys()) stale = stale || st->relin_set.contains(k);
    if (!stale) continue;
    st->top_slot_fresh[i] = 1;
    st->top_slot_linear[i] = takeSpareLinear(*graph_.at(s));
    work.push_back(static_cast<int>(i));
  }
  const int num_stale = static_cast<int>(work.size());
  st->new_linear.reserve(st->new_factors.size());
  for (std::size_t i = 0; i < st->new_factors.size(); ++i) {
    st->new_linear.push_back(takeSpareLinear(*st->new_factors[i]));
    work.push_back(static_cast<int>(i));
  }
  ws.linearize_status.assign(work.size(), Status::ok());
  auto linearizeOne = [&](int w) {
    const int i = work[w];
    const bool existing = w < num_stale;
    const NonlinearFactor& f = existing ? *graph_.at(st->top_slots[i]) : *st->new_factors[i];
    CachedLinearization* out = existing ? &st->top_slot_linear[i] : &st->new_linear[i];
    ws.linearize_status[w] = detail::linearizeFor(f, theta_, st->params->first_estimates,
                                                  options_.factorization, out);
  };
  if (pool_ != nullptr) {
    pool_->parallelFor(static_cast<int>(work.size()), linearizeOne);
  } else {
    for (int w = 0; w < static_cast<int>(work.size()); ++w) linearizeOne(w);
  }
  for (std::size_t w = 0; w < work.size(); ++w) {
    const Status& ls = ws.linearize_status[w];
    if (ls.isOk()) continue;
    return Status(ls.code(), (static_cast<int>(w) < num_stale
                                  ? "factor slot " + std::to_string(st->top_slots[work[w]])
                                  : "new factor " + std::to_string(work[w])) +
                                 ": " + ls.message());
  }
  st->factors_recalculated = static_cast<int>(work.size());
  st->seconds_relinearize = secondsSince(t_relin);
  return eliminateTop(st);
}

Status Isam2::eliminateInParallel(int num_cliques,
                                  const std::function<Status(int)>& eliminate_one) {
  // Cliques are numbered children first, and the pool hands indices out in increasing
  // order: a clique waits for its children, which are already taken by running threads, so
  // independent subtrees proceed side by side and nothing deadlocks. The reported failure
  // is the lowest failing clique, as the sequential loop would report; a clique whose child
  // failed is skipped.
  TopWorkspace& ws = top_ws_;
  ws.clique_state.assign(num_cliques, 0);  // 0 pending, 1 done, 2 failed or skipped
  ws.clique_status.assign(num_cliques, Status::ok());
  std::mutex mutex;
  std::condition_variable finished;
  pool_->parallelFor(num_cliques, [&](int c) {
    bool children_ok = true;
    {
      std::unique_lock<std::mutex> lock(mutex);
      for (int i = ws.children_begin[c]; i < ws.children_begin[c + 1]; ++i) {
        const int child = ws.children[i];
        finished.wait(lock, [&] { return ws.clique_state[child] != 0; });
        children_ok = children_ok && ws.clique_state[child] == 1;
      }
    }
    Status st = children_ok ? eliminate_one(c) : Status::ok();
    {
      std::lock_guard<std::mutex> lock(mutex);
      ws.clique_state[c] = children_ok && st.isOk() ? 1 : 2;
      ws.clique_status[c] = std::move(st);
    }
    finished.notify_all();
  });
  for (int c = 0; c < num_cliques; ++c) {
    if (!ws.clique_status[c].isOk()) return ws.clique_status[c];
  }
  return Status::ok();
}

void Isam2::timeGroups(const std::unordered_map<Key, std::int64_t>& times,
                       const std::vector<int>& user_groups, std::vector<int>* groups) {
  // Rank of (user group, time) among the top's variables; no time sorts after every time.
  TopWorkspace& ws = top_ws_;
  const int n = static_cast<int>(ws.vars.size());
  ws.time_rank.resize(n);
  for (int v = 0; v < n; ++v) {
    const auto it = times.find(ws.vars[v]);
    const std::int64_t t =
        it == times.end() ? std::numeric_limits<std::int64_t>::max() : it->second;
    ws.time_rank[v] = {user_groups[v], t, v};
  }
  std::sort(ws.time_rank.begin(), ws.time_rank.end());
  int rank = -1;
  for (int i = 0; i < n; ++i) {
    const auto& [g, t, v] = ws.time_rank[i];
    if (i == 0 || g != std::get<0>(ws.time_rank[i - 1]) || t != std::get<1>(ws.time_rank[i - 1]))
      ++rank;
    (*groups)[v] = rank;
  }
}

Status Isam2::eliminateTop(Staged* st) {
  const auto t_order = Clock::now();
  // The top problem: its factors (existing, new, and the orphans' marginals) as lists of
  // local variable indices, the variables numbered in the order they are first mentioned.
  TopWorkspace& ws = top_ws_;
  std::vector<Key>& vars = ws.vars;
  vars.clear();
  ws.local.clear(2 * (theta_.size() + st->new_keys.size()));
  auto localOf = [&](Key k) {
    const auto [v, inserted] = ws.local.insert(k, static_cast<int>(vars.size()));
    if (inserted) vars.push_back(k);
    return v;
  };
  std::vector<std::vector<int>>& lists = ws.lists;
  const std::size_t num_lists = st->top_slots.size() + st->new_factors.size() + st->orphans.size();
  // Lists move to and from a pool, keeping their capacity.
  while (lists.size() > num_lists) {
    ws.spare_lists.push_back(std::move(lists.back()));
    lists.pop_back();
  }
  while (lists.size() < num_lists) {
    if (ws.spare_lists.empty()) {
      lists.emplace_back();
    } else {
      lists.push_back(std::move(ws.spare_lists.back()));
      ws.spare_lists.pop_back();
    }
  }
  std::size_t next_list = 0;
  auto addList = [&](const std::vector<Key>& keys, std::size_t begin) {
    std::vector<int>& l = lists[next_list++];
    l.clear();
    for (std::size_t i = begin; i < keys.size(); ++i) l.push_back(localOf(keys[i]));
  };
  for (FactorSlot s : st->top_slots) addList(graph_.at(s)->keys(), 0);
  for (const auto& f : st->new_factors) addList(f->keys(), 0);
  for (const Clique* o : st->orphans) addList(o->layout.keys, o->layout.num_frontals);
  // Affected variables that no factor mentions any more are dropped from the system.
  for (Key k : st->affected) {
    if (!ws.local.contains(k)) st->unused_keys.push_back(k);
  }
  std::sort(st->unused_keys.begin(), st->unused_keys.end());
  const int n = static_cast<int>(vars.size());

  // Constrained ordering: user groups first, and inside each group either the variables'
  // times (params.order_by_time; also what cliques may not mix) or the variables touched by
  // new factors last, so that they end up near the root where the next update will touch
  // them again (Kaess et al. 2012, §4.1).
  std::vector<int>& groups = st->groups;
  groups.assign(n, 0);
  std::vector<int>& user_groups = st->user_groups;
  user_groups.assign(n, 0);
  for (int v = 0; v < n; ++v) {
    auto it = st->params->constrained_keys.find(vars[v]);
    user_groups[v] =
        it == st->params->constrained_keys.end() ? st->params->unconstrained_group : it->second;
  }
  if (st->params->order_by_time != nullptr) {
    timeGroups(*st->params->order_by_time, user_groups, &groups);
    user_groups = groups;
  } else {
    for (int v = 0; v < n; ++v) {
      groups[v] = 2 * user_groups[v] + (ws.observed.contains(vars[v]) ? 1 : 0);
    }
  }
  // CCOLAMD wants groups in [0, n): compress them, keeping their order.
  std::vector<int>& distinct = st->distinct_groups;
  distinct.assign(groups.begin(), groups.end());
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  for (int& g : groups) {
    g = static_cast<int>(std::lower_bound(distinct.begin(), distinct.end(), g) - distinct.begin());
  }
  std::vector<int>& order = st->ccolamd_order;
  CANOPY_RETURN_IF_ERROR(ccolamdOrdering(n, lists, groups, &st->ordering_ws, &order));
  std::vector<int>& position = st->position;
  position.resize(n);
  for (int p = 0; p < n; ++p) position[order[p]] = p;
  st->order.resize(n);
  for (int v = 0; v < n; ++v) st->order[position[v]] = vars[v];
  for (auto& l : lists) {
    for (int& v : l) v = position[v];
  }
  std::vector<int>& merge_groups = st->merge_groups;
  merge_groups.resize(n);
  for (int v = 0; v < n; ++v) merge_groups[position[v]] = user_groups[v];
  eliminateSymbolic(n, lists, &merge_groups, &ws.symbolic_ws, &ws.symbolic);
  const SymbolicBayesTree& symbolic = ws.symbolic;
  st->seconds_ordering = secondsSince(t_order);

  // Numeric elimination, children before parents (§C.27).
  const auto t_elim = Clock::now();
  const std::size_t num_top = st->top_slots.size();
  const std::size_t num_new = st->new_factors.size();
  const int num_cliques = static_cast<int>(symbolic.cliques.size());
  // The factors of each clique and the children of each clique, as ranges of flat arrays.
  ws.parents.resize(num_cliques);
  for (int c = 0; c < num_cliques; ++c) ws.parents[c] = symbolic.cliques[c].parent;
  groupBy(symbolic.clique_of_factor, num_cliques, &ws.factors_begin, &ws.factors);
  groupBy(ws.parents, num_cliques, &ws.children_begin, &ws.children);
  st->cliques.resize(num_cliques);
  st->clique_parent.resize(num_cliques);
  // One clique: its layout, its gathered factors (the linear factors that start there, the
  // orphans' cached marginals, its children's marginals), and its elimination.
  // The cliques come from the tree's spares (storage kept), taken here on one thread.
  for (int c = 0; c < num_cliques; ++c) st->cliques[c] = tree_.takeSpareClique();
  auto eliminateOne = [&](int c) {
    const SymbolicClique& sc = symbolic.cliques[c];
    Clique* clique = st->cliques[c].get();
    CliqueLayout& L = clique->layout;
    L.keys.clear();
    L.offsets.clear();
    L.num_frontals = static_cast<int>(sc.frontals.size());
    // With headroom: the recycled cliques come in any order, so a clique's storage is
    // often another's (grow_capacity.h).
    const std::size_t num_keys = sc.frontals.size() + sc.separator.size();
    L.keys.reserve(grownSize(L.keys.capacity(), num_keys));
    L.offsets.reserve(grownSize(L.offsets.capacity(), num_keys + 1));
    L.offsets.push_back(0);
    auto addKey = [&](int p) {
      L.keys.push_back(st->order[p]);
      L.offsets.push_back(L.offsets.back() + theta_.dim(st->order[p]));
    };
    for (int p : sc.frontals) addKey(p);
    for (int p : sc.separator) addKey(p);
    thread_local std::vector<GatheredFactor> gathered_factors;
    gathered_factors.clear();
    for (int i = ws.factors_begin[c]; i < ws.factors_begin[c + 1]; ++i) {
      const int f = ws.factors[i];
      GatheredFactor g;
      if (static_cast<std::size_t>(f) < num_top) {
        g = st->top_slot_fresh[f] ? st->top_slot_linear[f].gathered()
                                  : linear_cache_[st->top_slots[f]].gathered();
      } else if (static_cast<std::size_t>(f) < num_top + num_new) {
        g = st->new_linear[f - num_top].gathered();
      } else {
        g = gathered(st->orphans[f - num_top - num_new]->marginal);
      }
      gathered_factors.push_back(g);
    }
    for (int i = ws.children_begin[c]; i < ws.children_begin[c + 1]; ++i) {
      gathered_factors.push_back(gathered(st->cliques[ws.children[i]]->marginal));
    }
    return eliminateClique(L, gathered_factors, options_.factorization, &clique->conditional,
                           &clique->marginal);
  };
  for (int c = 0; c < num_cliques; ++c) st->clique_parent[c] = symbolic.cliques[c].parent;
  if (pool_ == nullptr || num_cliques < 2) {
    for (int c = 0; c < num_cliques; ++c) CANOPY_RETURN_IF_ERROR(eliminateOne(c));
  } else {
    CANOPY_RETURN_IF_ERROR(eliminateInParallel(num_cliques, eliminateOne));
  }
  st->orphan_parent.resize(st->orphans.size());
  for (std::size_t o = 0; o < st->orphans.size(); ++o) {
    st->orphan_parent[o] = symbolic.clique_of_factor[num_top + num_new + o];
  }
  st->seconds_eliminate = secondsSince(t_elim);
  return Status::ok();
}

void Isam2::removeFromVariableIndex(const std::unordered_set<FactorSlot>& slots,
                                    std::vector<Key>* keys) {
  // One pass over each key's slot list, however many of its factors go (a removed smart
  // factor leaves every pose of its track at once).
  std::vector<char>& gone = top_ws_.slot_removed;
  if (gone.size() < graph_.numSlots()) gone.resize(graph_.numSlots(), 0);
  KeyTable& seen = top_ws_.removed_keys;
  seen.clear(2 * theta_.size());
  keys->clear();
  for (FactorSlot s : slots) {
    gone[s] = 1;
    for (Key k : graph_.at(s)->keys()) {
      if (seen.insert(k, 0).second) keys->push_back(k);
    }
  }
  for (Key k : *keys) {
    std::vector<FactorSlot>& list = variable_index_[k];
    list.erase(std::remove_if(list.begin(), list.end(), [&](FactorSlot s) { return gone[s] != 0; }),
               list.end());
  }
  for (FactorSlot s : slots) gone[s] = 0;
  std::sort(keys->begin(), keys->end());
}

std::vector<FactorSlot>& Isam2::indexedSlots(Key key) {
  const auto [it, inserted] = index_nodes_.tryEmplace(&variable_index_, key);
  if (inserted) it->second.clear();  // a kept node holds its last key's slots
  return it->second;
}

void Isam2::eraseKeyNodes(Key key) {
  delta_nodes_.erase(&delta_, key);
  newton_nodes_.erase(&newton_, key);
  index_nodes_.erase(&variable_index_, key);
}

void Isam2::deleteFactor(FactorSlot slot) {
  std::unique_ptr<NonlinearFactor> factor;
  (void)graph_.remove(slot, &factor);
  if (slot < own_marginal_.size() && own_marginal_[slot] != 0) {
    own_marginal_[slot] = 0;
    keepMarginal(std::move(factor));
  } else if (removed_factor_sink_ && factor != nullptr) {
    removed_factor_sink_(std::move(factor));
  }
}

void Isam2::commit(Staged* st, Isam2Result* result) {
  // Factors: removals, then additions (which may reuse the freed slots).
  removeFromVariableIndex(st->removed, &result->keys_with_removed_factors);
  for (FactorSlot s : st->removed) {
    linear_valid_[s] = 0;
    deleteFactor(s);
  }
  for (const auto& [s, k] : st->params->extended_factor_keys) indexedSlots(k).push_back(s);
  for (std::size_t i = 0; i < st->top_slots.size(); ++i) {
    // Swapped: the replaced linearization's storage goes back to the spare buffers.
    if (st->top_slot_fresh[i]) std::swap(linear_cache_[st->top_slots[i]], st->top_slot_linear[i]);
    linear_valid_[st->top_slots[i]] = 1;
  }
  for (std::size_t i = 0; i < st->new_factors.size(); ++i) {
    const FactorSlot s = graph_.add(std::move(st->new_factors[i]));
    for (Key k : graph_.at(s)->keys()) indexedSlots(k).push_back(s);
    if (linear_cache_.size() <= s) {
      linear_cache_.resize(s + 1);
      linear_valid_.resize(s + 1, 0);
    }
    std::swap(linear_cache_[s], st->new_linear[i]);
    linear_valid_[s] = 1;
    result->new_factor_slots.push_back(s);
  }

  // The tree: replace the top by the new cliques and hang the orphans under them.
  TopWorkspace& ws = top_ws_;
  ws.top_keys.clear();
  ws.orphan_trees.clear();
  if (st->full) {
    tree_.clear();
  } else {
    tree_.removeTop(st->marked, &ws.top_keys, &ws.orphan_trees);
  }
  std::vector<Clique*>& raw = ws.fresh;
  raw.assign(st->cliques.size(), nullptr);
  for (std::size_t c = st->cliques.size(); c-- > 0;) {
    Clique* parent = st->clique_parent[c] >= 0 ? raw[st->clique_parent[c]] : nullptr;
    raw[c] = tree_.attach(std::move(st->cliques[c]), parent);
    tree_.registerFrontals(raw[c]);
  }
  // Orphans by their first frontal key (a key is frontal in one clique only).
  ws.orphan_index.clear(2 * st->orphans.size());
  for (std::size_t o = 0; o < st->orphans.size(); ++o) {
    ws.orphan_index.insert(st->orphans[o]->frontal(0), static_cast<int>(o));
  }
  for (auto& o : ws.orphan_trees) {
    const int idx = ws.orphan_index.find(o->frontal(0));
    tree_.attach(std::move(o), raw[st->orphan_parent[idx]]);
  }
  ws.orphan_trees.clear();

  // Variables: drop the unused ones, zero δ where θ moved or is new.
  const bool dogleg = options_.optimizer == Isam2Options::Optimizer::kDogleg;
  BayesTree::DeltaMap& newton = dogleg ? newton_ : delta_;
  for (Key k : st->relin) {
    delta_[k].setZero();
    if (dogleg) newton_[k].setZero();
  }
  // After the relinearized keys: a key can be both (relinearized, then all its factors
  // removed), and must not come back.
  for (Key k : st->unused_keys) {
    tree_.forget(k);
    theta_.erase(k);
    estimate_.erase(k);
    eraseKeyNodes(k);
  }
  result->unused_keys = st->unused_keys;
  for (Key k : st->new_keys) {
    // Into a kept node: its vector reallocates only if its size differs.
    Eigen::VectorXd& d = delta_nodes_.tryEmplace(&delta_, k).first->second;
    d.setZero(theta_.dim(k));
    if (dogleg) newton_nodes_.tryEmplace(&newton_, k).first->second = d;
  }

  const auto t_back = Clock::now();
  std::vector<Key>& changed = solved_keys_;
  changed.clear();
  result->cliques_solved =
      tree_.backSubstitute(raw,
                           dogleg ? options_.dogleg.wildfire_threshold : options_.wildfire_threshold,
                           &newton, dogleg ? nullptr : &changed);
  // θ ⊞ δ moved where δ was re-solved; that includes every key whose θ moved or is new, since
  // those are in the re-eliminated top, whose cliques are always solved. The dog-leg step
  // rewrites all of δ.
  if (dogleg) {
    doglegStep(result);
    for (const auto& [key, d] : delta_) changed.push_back(key);
  }
  refreshEstimate(changed);
  result->seconds_backsubstitute = secondsSince(t_back);
  commitMarginalization(st, raw, result);

  result->variables_relinearized = static_cast<int>(st->relin.size());
  result->variables_reeliminated = static_cast<int>(st->order.size());
  result->factors_recalculated = st->factors_recalculated;
  result->cliques_reeliminated = static_cast<int>(raw.size());
  result->cliques = tree_.numCliques();
  result->full_reelimination = st->full;
  result->seconds_relinearize += st->seconds_relinearize;
  result->seconds_ordering = st->seconds_ordering;
  result->seconds_eliminate = st->seconds_eliminate;
  if (options_.enable_detailed_results) {
    for (Key k : st->new_keys) result->detail[k].is_new = true;
    for (Key k : st->relin) {
      result->detail[k].above_relin_threshold = true;
      result->detail[k].relinearized = true;
    }
    for (Key k : st->order) result->detail[k].reeliminated = true;
    for (Key k : st->observed) result->detail[k].observed = true;
  }
}

std::string Isam2::checkInvariants() const {
  std::ostringstream err;
  err << tree_.checkInvariants();
  if (tree_.numKeys() != theta_.size())
    err << "tree has " << tree_.numKeys() << " keys, theta " << theta_.size() << "; ";
  if (delta_.size() != theta_.size())
    err << "delta has " << delta_.size() << " keys, theta " << theta_.size() << "; ";
  if (estimate_.size() != theta_.size())
    err << "estimate has " << estimate_.size() << " keys, theta " << theta_.size() << "; ";
  for (const auto& [key, value] : theta_) {
    const Value* e = estimate_.findValue(key);
    auto d = delta_.find(key);
    if (e == nullptr || d == delta_.end() || d->second.size() != tangentDim(value)) continue;
    Value fresh = value;
    boxplusInPlace(&fresh, d->second.data());
    if (!identical(fresh, *e)) err << "estimate of " << key << " is not θ ⊞ δ; ";
  }
  for (const auto& [key, value] : theta_) {
    auto d = delta_.find(key);
    if (d == delta_.end() || d->second.size() != tangentDim(value))
      err << "bad delta of " << key << "; ";
    if (tree_.cliqueOf(key) == nullptr) err << key << " is in no clique; ";
  }
  for (const Clique* c : tree_.cliquesTopDown()) {
    for (Key k : c->layout.keys) {
      if (!theta_.exists(k)) err << "clique key " << k << " has no value; ";
    }
  }
  for (FactorSlot s = 0; s < graph_.numSlots(); ++s) {
    const NonlinearFactor* f = graph_.at(s);
    if (f == nullptr) continue;
    if (s >= linear_valid_.size() || !linear_valid_[s])
      err << "slot " << s << " has no cached linearization; ";
    for (Key k : f->keys()) {
      if (!theta_.exists(k)) err << "factor " << s << " uses " << k << ", which has no value; ";
      const auto& slots = factorsOf(k);
      if (std::find(slots.begin(), slots.end(), s) == slots.end())
        err << "factor " << s << " is not indexed under " << k << "; ";
    }
  }
  for (const auto& [key, slots] : variable_index_) {
    if (!theta_.exists(key)) err << "variable index holds " << key << ", which has no value; ";
    for (FactorSlot s : slots) {
      const NonlinearFactor* f = graph_.at(s);
      if (f == nullptr || std::find(f->keys().begin(), f->keys().end(), key) == f->keys().end())
        err << "variable index of " << key << " lists slot " << s << " wrongly; ";
    }
  }
  return err.str();
}

Status Isam2::calculateEstimate(Key key, Value* out) const {
  const Value* v = estimate_.findValue(key);
  if (v == nullptr)
    return Status(StatusCode::kNotFound, "key " + key.toString() + " is not in the solver");
  *out = *v;
  return Status::ok();
}

template <class Keys>
void Isam2::refreshEstimate(const Keys& keys) {
  for (Key k : keys) {
    Value v = *theta_.findValue(k);
    boxplusInPlace(&v, delta_.at(k).data());
    estimate_.insertOrAssign(k, v);
  }
}

Values Isam2::calculateBestEstimate() const {
  BayesTree::DeltaMap full = delta_;
  tree_.solveAll(&full);
  Values out = theta_;
  for (const auto& [key, d] : full) (void)out.boxplusInPlace(key, d.data());  // δ's keys are θ's
  return out;
}

Status Isam2::marginalCovariance(Key key, Eigen::MatrixXd* covariance) const {
  if (tree_.cliqueOf(key) == nullptr) {
    return Status(StatusCode::kNotFound, "key " + key.toString() + " is not in the solver");
  }
  return tree_.marginalCovariance(key, covariance);
}

}  // namespace canopy
