// resetKeepingStorage: a result struct reset for reuse between updates (STYLE.md §5, no
// allocation in a steady-state update). Every member becomes as in a default-constructed
// struct; the listed members (containers, or structs with their own clear()) are cleared and
// keep their storage, so the next update fills them without allocating.
#pragma once

#include <utility>

namespace canopy {

template <class S, class... Members>
void resetKeepingStorage(S* s, Members S::*... kept) {
  S fresh;
  using std::swap;
  (((s->*kept).clear(), swap(fresh.*kept, s->*kept)), ...);
  *s = std::move(fresh);
}

}  // namespace canopy
