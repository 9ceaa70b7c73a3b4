// Shared by the panel tests: whether two screen rectangles overlap (touching edges do not).
#pragma once

#include "renderers/views/view_common.hpp"

inline bool overlaps(const td::render::Rect& a, const td::render::Rect& b) {
  return a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h;
}
