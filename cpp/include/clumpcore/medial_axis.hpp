// Medial axis and maximum inscribed circle of a simple polygon, from CGAL's segment Voronoi
// diagram (segment Delaunay graph) of the polygon's edges.
#pragma once

#include <cmath>
#include <utility>
#include <vector>

#include "clumpcore/geometry.hpp"

namespace clumpcore {

/// Interior part of the segment Voronoi diagram. Vertices are Voronoi vertices strictly inside
/// the polygon, each with its clearance (distance to the boundary, recomputed on the polygon
/// itself rather than trusted from the diagram). Edges join vertices whose Voronoi edge lies
/// inside; curved (parabolic) edges are represented by their end points.
struct MedialAxis {
  std::vector<Vec2> vertices;
  std::vector<double> radius;
  std::vector<std::pair<int, int>> edges;
  Circle mic;  // maximum inscribed circle
};

/// Medial axis of a validated polygon (see validate_polygon). Throws ComputeError if the
/// diagram yields no interior vertex.
MedialAxis medial_axis(const Polygon& poly, bool with_edges = true);

/// Approximate medial axis from the ordinary Voronoi diagram (CGAL's Delaunay triangulation) of
/// the polygon's vertices, with edges longer than `spacing` subdivided (spacing <= 0: 1/128 of
/// the polygon's extent). Its interior vertices approach the medial axis as the boundary samples
/// get denser (they lie within about half a sample spacing of it); each clearance is still the
/// exact distance to the polygon. Some 10x cheaper than medial_axis on pixel outlines. `mic` is
/// its vertex of largest clearance, within about half a spacing of max_inscribed_circle.
/// Vertices of clearance below `min_radius` are left out (with their edges); with min_radius > 0
/// the result may be empty, otherwise an outline without an interior vertex is a ComputeError.
MedialAxis sampled_medial_axis(const Polygon& poly, double spacing = 0, double min_radius = 0);

/// Maximum inscribed circle of a validated polygon, exact to rounding (see mic.cpp): a branch
/// and bound on the clearance isolates the cells that can hold the maximum, and each is solved
/// exactly as the best Voronoi vertex of the few edges and reflex vertices that can be nearest
/// there. The reported radius is the true clearance of the reported centre.
Circle max_inscribed_circle(const Polygon& poly);

/// The same circle read off the segment Voronoi diagram (medial_axis): slower, kept as a second
/// method for tests and benchmarks. Known defect: on some scaled pixel outlines it misses the
/// maximum by a few per cent (the diagram's vertex there is lost among degenerate faces).
Circle max_inscribed_circle_sdg(const Polygon& poly);

/// Distance from q to the polygon boundary using a bucket grid; for many queries on one polygon.
class BoundaryDistance {
 public:
  explicit BoundaryDistance(const Polygon& poly);
  /// `upper`: a known bound (the distance to some boundary point), which prunes the search; the
  /// result is min(upper, true distance).
  double operator()(const Vec2& q, double upper = INFINITY) const;
  /// Indices (sorted, unique) of the edges within distance rho of q, appended to out.
  void near(const Vec2& q, double rho, std::vector<int>& out) const;

 private:
  const Polygon& p_;
  Vec2 lo_;
  double h_ = 1.0;
  int nx_ = 1, ny_ = 1;
  std::vector<int> start_, items_;
};

}  // namespace clumpcore
