// Plane geometry on closed polygons: areas, moments, hulls, bounding shapes, distances.
#pragma once

#include <cmath>
#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

namespace clumpcore {

using Vec2 = Eigen::Vector2d;
// A closed polygon; the last vertex connects back to the first. Positive (counter-clockwise in
// a y-up frame) orientation after validate_polygon().
using Polygon = std::vector<Vec2>;

/// Bad input from the caller (translated to Python ValueError).
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A computation that could not finish on valid input (translated to Python RuntimeError).
class ComputeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Circle {
  Vec2 c{0.0, 0.0};
  double r = 0.0;
};

/// Area, centroid and central second moments (Ixx = ∫y², Iyy = ∫x², Ixy = ∫xy about centroid).
struct Moments {
  double area = 0.0;
  Vec2 centroid{0.0, 0.0};
  double ixx = 0.0, iyy = 0.0, ixy = 0.0;
};

/// Rectangle with centre, side lengths (length ≥ width) and the angle of its long side.
struct Rect {
  Vec2 center{0.0, 0.0};
  double length = 0.0, width = 0.0, angle = 0.0;
};

inline double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

double signed_area(const Polygon& p);
double perimeter(const Polygon& p);
Moments moments(const Polygon& p);

/// Checks a polygon and returns a clean copy: finite coordinates, ≥ 3 distinct vertices,
/// nonzero area, no self-intersection; consecutive duplicates removed, orientation positive.
/// Throws InputError naming the problem.
Polygon validate_polygon(const Polygon& p);

/// Index pair of two non-adjacent edges that cross or touch, or (-1,-1) when simple.
std::pair<int, int> find_self_intersection(const Polygon& p);

/// Convex hull (Andrew's monotone chain), positive orientation, no collinear vertices.
Polygon convex_hull(const Polygon& p);

/// Minimum-area enclosing rectangle by rotating calipers over the hull edges.
Rect min_area_rect(const Polygon& hull);

/// Width/length of the bounding rectangles of a convex hull (counter-clockwise, as from
/// convex_hull) averaged over their orientation theta in [0, pi/2) with weight
/// exp(-(A(theta) - A_min) / (sigma * P_min)), where A_min and P_min are the area and perimeter
/// of the minimum-area rectangle: rectangles whose area exceeds the minimum by less than a strip
/// sigma wide around it count as near ties. Rotating calipers split theta into pieces with fixed
/// extreme vertices (there the area is a sinusoid in 2·theta without interior minimum); each is
/// split where width and length swap (a kink of width/length) and integrated by 5-point
/// Gauss–Legendre quadrature on sub-pieces short enough for the weight to change by at most a
/// factor e. O(h log h + quadrature points). sigma = 0 gives the minimum rectangle's width/length.
double tie_averaged_sphericity(const Polygon& hull, double sigma);

/// Krumbein–Sloss width/length averaged over the candidate rectangles: the local minima of the
/// rectangle area over the rotation angle (each at a rotating-calipers event), each weighted by
/// exp(-(A - A_min) / (sigma · perimeter of the minimum rectangle)) and counted once however
/// wide its basin in angle. Minima that a barrier lower than that strip separates are one
/// candidate (the lower one): pixel ripples inside a basin do not multiply it. Unlike the
/// angle-weighted average, a cusp minimum (a rectangle flush with a hull edge, narrow in angle)
/// is not outweighed by a broad, slightly larger basin. sigma = 0 gives the minimum rectangle.
double candidate_sphericity(const Polygon& hull, double sigma);

/// Smallest enclosing circle (Welzl's algorithm, iterative, deterministic order).
Circle min_enclosing_circle(const Polygon& pts);

/// Even-odd point-in-polygon test.
bool point_in_polygon(const Polygon& p, const Vec2& q);

/// Squared distance from q to the segment ab.
inline double dist2_point_segment(const Vec2& q, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double l2 = ab.squaredNorm();
  double t = l2 > 0 ? (q - a).dot(ab) / l2 : 0.0;
  t = t < 0 ? 0.0 : (t > 1 ? 1.0 : t);
  return (a + t * ab - q).squaredNorm();
}

inline double dist_point_segment(const Vec2& q, const Vec2& a, const Vec2& b) {
  return std::sqrt(dist2_point_segment(q, a, b));
}

/// Distance from p to the line through a and b (to a when a == b).
double dist_point_line(const Vec2& p, const Vec2& a, const Vec2& b);

/// Point-in-polygon queries against one polygon in O(n / bands) each: edges are bucketed
/// into horizontal bands, and the even-odd ray test only visits the query's band.
class InsideTest {
 public:
  explicit InsideTest(const Polygon& p);
  bool operator()(const Vec2& q) const;

 private:
  const Polygon& p_;
  double y0_ = 0, h_ = 1;
  int nb_ = 1;
  std::vector<int> start_, items_;
};

/// Distance from q to the polygon boundary (brute force over edges).
double dist_to_boundary(const Polygon& p, const Vec2& q);

/// Polygon resampled at (nearly) equal arc-length spacing, n points, starting at vertex 0.
Polygon resample_uniform(const Polygon& p, int n);

/// Copy without vertices that lie exactly on the segment joining their neighbours.
Polygon merge_collinear(const Polygon& p);

/// Closed-curve Douglas–Peucker: sorted indices of the vertices kept at tolerance tol.
std::vector<int> douglas_peucker_closed(const Polygon& pts, double tol);

/// Polygon of the Douglas–Peucker vertices (every dropped vertex within tol of the result).
Polygon simplify_closed(const Polygon& p, double tol);

}  // namespace clumpcore
