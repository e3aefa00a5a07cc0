// Grow-with-headroom sizes for storage kept across updates (STYLE.md §5, issue 14): a buffer
// re-shaped a little larger every keyframe (a smart factor's Schur blocks, which gain a view
// per keyframe; a recycled clique's marginal) that grew to exactly what it needs would
// reallocate at each step. Growing by half again what is needed, it reallocates every few
// steps, and never once it has held its largest shape.
#pragma once

#include <vector>

namespace canopy {

// The size to give storage of size `have` that must hold `need`: `have` when it is enough,
// else need + need / 2.
template <class Size>
Size grownSize(Size have, Size need) {
  return have >= need ? have : need + need / 2;
}

// *to = from, its capacity grown by grownSize when too small.
template <class T>
void assignGrowing(const std::vector<T>& from, std::vector<T>* to) {
  to->reserve(grownSize(to->capacity(), from.size()));
  to->assign(from.begin(), from.end());
}

}  // namespace canopy
