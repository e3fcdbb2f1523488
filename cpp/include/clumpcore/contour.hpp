// Outline of a binary grain mask by marching squares.
#pragma once

#include <cstdint>

#include "clumpcore/geometry.hpp"

namespace clumpcore {

/// Outer outline of the foreground (nonzero) pixels of a row-major h×w mask, traced by marching
/// squares at the 0.5 level between pixel centres. Pixel (row i, column j) has its centre at
/// (x, y) = (j, i). Diagonal neighbours are joined (8-connectivity), so the outline of a single
/// 8-connected component is one loop. Returns the loop of largest area, positively oriented in
/// the (x, y) frame, with exactly collinear vertices merged. Throws InputError if the mask has
/// no foreground.
/// With tolerance > 0 the loop is simplified (Douglas–Peucker) to within that many pixels.
Polygon trace_outline(const std::uint8_t* mask, int h, int w, double tolerance = 0.0);

/// Number of closed loops the marching-squares outline of the mask has (outer boundaries and
/// holes); a simply connected single component has exactly one.
int count_loops(const std::uint8_t* mask, int h, int w);

}  // namespace clumpcore
