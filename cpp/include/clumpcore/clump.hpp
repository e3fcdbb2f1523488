// Clumps: rigid sets of overlapping circles. Exact mass properties of a union of circles, and
// the corner-preserving clump generator (corner circles + medial-axis circles).
#pragma once

#include <vector>

#include "clumpcore/geometry.hpp"
#include "clumpcore/shape.hpp"

namespace clumpcore {

/// Area, centroid and polar second moment (about the centroid, ∫|x - c|² dA) of the union.
struct UnionProps {
  double area = 0;
  Vec2 centroid{0, 0};
  double polar = 0;
};

/// Exact properties of the union of circles: the boundary is made of the uncovered arcs of
/// each circle, and Green's theorem turns the area integrals into arc integrals (evaluated
/// by 20-point Gauss–Legendre, exact to rounding for these trigonometric polynomials).
UnionProps union_properties(const std::vector<Circle>& circles);

/// Outer outline of a union of circles: marching squares on a raster with `px` pixels per unit
/// (same convention as the Python union_outline: pixel centres at lo + (j − 2, i − 2)/px, where
/// lo is the low corner of the circles' bounding box), in the circles' own units.
Polygon union_outline(const std::vector<Circle>& circles, double px);

/// Points on the union's boundary (uncovered arcs), about `spacing` apart.
std::vector<Vec2> union_boundary_points(const std::vector<Circle>& circles, double spacing);

struct ClumpParams {
  double ar = 0.995;  // stop when clump area / grain area reaches this
  double max_dev = 0;        // ... or when the Hausdorff deviation (units of d) is below this (0: off)
  int max_circles = 400;     // hard cap
  double grid = 1.0 / 100;   // coverage sample spacing (units of d)
  void check() const;
};

struct Clump {
  std::vector<Circle> circles;   // normalised frame: centroid at 0, principal axis along x, d = 1
  std::vector<char> is_corner;
  int n_corner = 0;
  double grain_area = 0;         // normalised (pi/4 for d = 1)
  double clump_area = 0;         // exact union area (normalised)
  double ar = 0;                 // clump_area / grain_area
  double polar = 0;              // polar second moment of the union about its centroid (normalised)
  Vec2 offset{0, 0};             // union centroid in the normalised frame (≈ 0)
  double hausdorff = 0, mean_dev = 0;  // boundary deviation, units of d
  double protrusion = 0;         // how far the worst circle reaches outside the grain (units of d)
  double scale = 1;              // input units per normalised unit (= grain d)
  double angle = 0;              // rotation applied: input frame → normalised frame
  Vec2 origin{0, 0};             // grain centroid in input coordinates
  double R = 0, S = 0;           // the grain's roundness and sphericity (from its measurement)
};

/// Corner-preserving clump of a grain outline (input units, e.g. pixels).
Clump make_clump(const Polygon& outline, const ClumpParams& cp = {},
                 const RoundnessParams& rp = {});

}  // namespace clumpcore
