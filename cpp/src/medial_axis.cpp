#include "clumpcore/medial_axis.hpp"

#include <CGAL/Segment_Delaunay_graph_2.h>
#include <CGAL/Segment_Delaunay_graph_filtered_traits_2.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <numeric>

namespace clumpcore {

namespace {

using K = CGAL::Simple_cartesian<double>;
// CGAL's default filtered traits: interval arithmetic first, exact rationals (GMP) when the
// filter fails. (GMP floats, Gmpzf, were faster on pixel outlines but abort the process with
// SIGFPE on some inputs: a non-finite intermediate reaches mpz_set_d.)
using Gt = CGAL::Segment_Delaunay_graph_filtered_traits_without_intersections_2<
    K, CGAL::Field_with_sqrt_tag>;
using SDG = CGAL::Segment_Delaunay_graph_2<Gt>;

}  // namespace

BoundaryDistance::BoundaryDistance(const Polygon& poly) : p_(poly) {
  const int n = static_cast<int>(poly.size());
  Vec2 hi = poly[0];
  lo_ = poly[0];
  double len = 0;
  for (int i = 0; i < n; ++i) {
    lo_ = lo_.cwiseMin(poly[i]);
    hi = hi.cwiseMax(poly[i]);
    len += (poly[(i + 1) % n] - poly[i]).norm();
  }
  // cells at least four mean edge lengths wide and 1/16 of the extent (empty interior cells are
  // cheap to skip; edges in cells beyond the best distance are never looked at)
  const Vec2 ext = hi - lo_;
  h_ = std::max({4.0 * len / n, ext.maxCoeff() / 16.0, 1e-300});
  nx_ = std::max(1, static_cast<int>(std::ceil(ext.x() / h_)) + 1);
  ny_ = std::max(1, static_cast<int>(std::ceil(ext.y() / h_)) + 1);
  std::vector<std::vector<int>> cells(static_cast<size_t>(nx_) * ny_);
  for (int i = 0; i < n; ++i) {
    const Vec2 &a = poly[i], &b = poly[(i + 1) % n];
    const int x0 = static_cast<int>((std::min(a.x(), b.x()) - lo_.x()) / h_);
    const int x1 = static_cast<int>((std::max(a.x(), b.x()) - lo_.x()) / h_);
    const int y0 = static_cast<int>((std::min(a.y(), b.y()) - lo_.y()) / h_);
    const int y1 = static_cast<int>((std::max(a.y(), b.y()) - lo_.y()) / h_);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) cells[static_cast<size_t>(y) * nx_ + x].push_back(i);
  }
  start_.assign(cells.size() + 1, 0);
  for (size_t c = 0; c < cells.size(); ++c) start_[c + 1] = start_[c] + cells[c].size();
  items_.reserve(start_.back());
  for (auto& c : cells) items_.insert(items_.end(), c.begin(), c.end());
}

double BoundaryDistance::operator()(const Vec2& q, double upper) const {
  // search rings of cells outward until the ring's inner distance exceeds the best found
  const int n = static_cast<int>(p_.size());
  const int cx = std::clamp(static_cast<int>((q.x() - lo_.x()) / h_), 0, nx_ - 1);
  const int cy = std::clamp(static_cast<int>((q.y() - lo_.y()) / h_), 0, ny_ - 1);
  // distance from q to the grid's box (q may lie outside it)
  const double ox = std::max({lo_.x() - q.x(), q.x() - (lo_.x() + nx_ * h_), 0.0});
  const double oy = std::max({lo_.y() - q.y(), q.y() - (lo_.y() + ny_ * h_), 0.0});
  const double outside = std::hypot(ox, oy);
  double best = upper;
  // the edges filed in cell (x, y), unless its box is already farther than the best edge
  auto scan = [&](int x, int y) {
    const size_t c = static_cast<size_t>(y) * nx_ + x;
    if (start_[c] == start_[c + 1]) return;
    const double bx = lo_.x() + x * h_, by = lo_.y() + y * h_;
    const double dx = std::max({bx - q.x(), q.x() - bx - h_, 0.0});
    const double dy = std::max({by - q.y(), q.y() - by - h_, 0.0});
    if (dx * dx + dy * dy > best * best) return;
    double b2 = best * best;
    for (int k = start_[c]; k < start_[c + 1]; ++k) {
      const int e = items_[k];
      b2 = std::min(b2, dist2_point_segment(q, p_[e], p_[e + 1 == n ? 0 : e + 1]));
    }
    best = std::sqrt(b2);
  };
  const int rmax = std::max(nx_, ny_);
  for (int ring = 0; ring <= rmax; ++ring) {
    if ((ring - 1) * h_ + outside > best) break;
    for (int y = cy - ring; y <= cy + ring; ++y) {
      if (y < 0 || y >= ny_) continue;
      const bool edge_row = (y == cy - ring || y == cy + ring);
      for (int x = cx - ring; x <= cx + ring; x += (edge_row ? 1 : 2 * ring)) {
        if (x >= 0 && x < nx_) scan(x, y);
        if (ring == 0) break;
      }
    }
  }
  return best;
}

void BoundaryDistance::near(const Vec2& q, double rho, std::vector<int>& out) const {
  const int n = static_cast<int>(p_.size());
  const int x0 = std::clamp(static_cast<int>(std::floor((q.x() - rho - lo_.x()) / h_)), 0, nx_ - 1);
  const int x1 = std::clamp(static_cast<int>(std::floor((q.x() + rho - lo_.x()) / h_)), 0, nx_ - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor((q.y() - rho - lo_.y()) / h_)), 0, ny_ - 1);
  const int y1 = std::clamp(static_cast<int>(std::floor((q.y() + rho - lo_.y()) / h_)), 0, ny_ - 1);
  const size_t first = out.size();
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const size_t c = static_cast<size_t>(y) * nx_ + x;
      for (int k = start_[c]; k < start_[c + 1]; ++k) {
        const int e = items_[k];
        if (dist_point_segment(q, p_[e], p_[(e + 1) % n]) <= rho) out.push_back(e);
      }
    }
  std::sort(out.begin() + first, out.end());
  out.erase(std::unique(out.begin() + first, out.end()), out.end());
}

namespace {

// The diagram is built on coordinates relative to `origin`, rounded to a binary grid 2^-40 of
// the polygon's extent. Outlines shifted by an arbitrary offset (pixel outlines translated by a
// non-representable amount) are otherwise nearly but not exactly degenerate, and CGAL's exact
// Voronoi-vertex construction then divides by zero (SIGFPE). On the grid those configurations
// become exactly degenerate, which the exact predicates handle. The shift of each vertex is
// below 1e-12 of the extent; clearances are always recomputed on the original polygon.
struct Snap {
  Vec2 origin{0, 0};
  double q = 1;  // grid step
  explicit Snap(const Polygon& poly) {
    Vec2 lo = poly[0], hi = poly[0];
    for (const Vec2& v : poly) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    const double ext = std::max((hi - lo).maxCoeff(), 1e-300);
    q = std::ldexp(1.0, static_cast<int>(std::ceil(std::log2(ext))) - 40);
    origin = Vec2(std::round(lo.x() / q) * q, std::round(lo.y() / q) * q);
  }
  K::Point_2 to(const Vec2& v) const {
    return K::Point_2(std::round((v.x() - origin.x()) / q) * q, std::round((v.y() - origin.y()) / q) * q);
  }
  Vec2 from(const K::Point_2& p) const {
    return Vec2(CGAL::to_double(p.x()), CGAL::to_double(p.y())) + origin;
  }
};

// Segment Delaunay graph of the polygon's edges. Vertices closer than a grid step snap to one
// point (CGAL returns the existing vertex); their zero-length edge is left out.
void build_sdg(SDG& sdg, const Polygon& poly, const Snap& snap) {
  const int n = static_cast<int>(poly.size());
  // points first, then the edges between their handles (avoids re-locating shared end points)
  std::vector<SDG::Vertex_handle> vh(n);
  SDG::Vertex_handle hint;  // polygon order is spatially coherent: locate from the last one
  for (int i = 0; i < n; ++i) hint = vh[i] = sdg.insert(snap.to(poly[i]), hint);
  for (int i = 0; i < n; ++i)
    if (vh[i] != vh[(i + 1) % n]) sdg.insert(vh[i], vh[(i + 1) % n]);
}

// Voronoi vertices strictly inside the polygon, with their true clearance.
template <class F>
void interior_vertices(const SDG& sdg, const Polygon& poly, const Snap& snap,
                       const BoundaryDistance& dist, F&& emit) {
  const InsideTest inside(poly);
  double scale = 0;
  for (const Vec2& v : poly) scale = std::max(scale, v.cwiseAbs().maxCoeff());
  const double eps = 1e-12 * std::max(scale, 1.0);
  for (auto f = sdg.finite_faces_begin(); f != sdg.finite_faces_end(); ++f) {
    const Vec2 q = snap.from(sdg.primal(f));
    // degenerate faces (collinear runs of pixel edges) can put their dual far away
    if (!std::isfinite(q.x()) || !std::isfinite(q.y())) continue;
    if (!inside(q)) continue;
    const double r = dist(q);
    if (!(r > eps)) continue;
    emit(f, q, r);
  }
}

// CGAL enumerates faces in an order that depends on memory addresses (its conflict-region
// bookkeeping is keyed by handles), so the same polygon can list its Voronoi vertices in a
// different order from run to run. Sort them (and renumber the edges) so that everything
// downstream is reproducible; the circle of largest clearance becomes `mic`.
void canonical_order(MedialAxis& ma) {
  const size_t nv = ma.vertices.size();
  std::vector<int> perm(nv), rank(nv);
  std::iota(perm.begin(), perm.end(), 0);
  std::sort(perm.begin(), perm.end(), [&](int a, int b) {
    const Vec2 &u = ma.vertices[a], &v = ma.vertices[b];
    return u.x() < v.x() || (u.x() == v.x() && (u.y() < v.y() || (u.y() == v.y() && ma.radius[a] < ma.radius[b])));
  });
  // degenerate (cocircular) configurations give several faces with the same dual point: they
  // are one vertex, and merging them keeps the edge list independent of their order
  std::vector<Vec2> vs;
  std::vector<double> rs;
  for (size_t i = 0; i < nv; ++i) {
    const int k = perm[i];
    if (vs.empty() || ma.vertices[k] != vs.back()) {
      vs.push_back(ma.vertices[k]);
      rs.push_back(ma.radius[k]);
    }
    rank[k] = static_cast<int>(vs.size()) - 1;
  }
  ma.vertices.swap(vs);
  ma.radius.swap(rs);
  std::vector<std::pair<int, int>> es;
  for (const auto& e : ma.edges)
    if (rank[e.first] != rank[e.second])
      es.emplace_back(std::min(rank[e.first], rank[e.second]), std::max(rank[e.first], rank[e.second]));
  ma.edges.swap(es);
  std::sort(ma.edges.begin(), ma.edges.end());
  ma.edges.erase(std::unique(ma.edges.begin(), ma.edges.end()), ma.edges.end());
  const auto best = std::max_element(ma.radius.begin(), ma.radius.end());
  ma.mic = {ma.vertices[static_cast<size_t>(best - ma.radius.begin())], *best};
}

}  // namespace

MedialAxis medial_axis(const Polygon& poly, bool with_edges) {
  SDG sdg;
  const Snap snap(poly);
  build_sdg(sdg, poly, snap);
  BoundaryDistance dist(poly);
  MedialAxis ma;
  std::unordered_map<const void*, int> index;  // face -> vertex number (for the edges)
  interior_vertices(sdg, poly, snap, dist, [&](SDG::Face_handle f, const Vec2& q, double r) {
    if (with_edges) index[&*f] = static_cast<int>(ma.vertices.size());
    ma.vertices.push_back(q);
    ma.radius.push_back(r);
  });
  if (ma.vertices.empty())
    throw ComputeError("segment Voronoi diagram has no vertex inside the outline (" +
                       std::to_string(poly.size()) + " vertices)");
  if (with_edges) {
    for (auto e = sdg.finite_edges_begin(); e != sdg.finite_edges_end(); ++e) {
      const SDG::Face_handle f = e->first, g = f->neighbor(e->second);
      const auto a = index.find(&*f), b = index.find(&*g);
      if (a == index.end() || b == index.end()) continue;
      // an edge between two sites that are an edge and its own end point touches the boundary
      const SDG::Vertex_handle s1 = f->vertex(SDG::ccw(e->second));
      const SDG::Vertex_handle s2 = f->vertex(SDG::cw(e->second));
      if (s1->site().is_point() != s2->site().is_point()) {
        const auto& seg = s1->site().is_segment() ? s1->site() : s2->site();
        const auto& pt = s1->site().is_point() ? s1->site() : s2->site();
        if (seg.segment().source() == pt.point() || seg.segment().target() == pt.point()) continue;
      }
      ma.edges.emplace_back(std::min(a->second, b->second), std::max(a->second, b->second));
    }
  }
  canonical_order(ma);
  return ma;
}

Circle max_inscribed_circle_sdg(const Polygon& poly) { return medial_axis(poly, false).mic; }

MedialAxis sampled_medial_axis(const Polygon& poly, double spacing, double min_radius) {
  using Epick = CGAL::Exact_predicates_inexact_constructions_kernel;
  using DT = CGAL::Delaunay_triangulation_2<Epick>;
  const int n = static_cast<int>(poly.size());
  Vec2 lo = poly[0], hi = poly[0];
  for (const Vec2& v : poly) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  if (!(spacing > 0)) spacing = (hi - lo).maxCoeff() / 128;
  // boundary samples about half a spacing apart or more: vertices closer than that to the last
  // sample are skipped (pixel staircases), long edges are split
  std::vector<Epick::Point_2> pts;
  pts.reserve(static_cast<size_t>(n) * 2);
  Vec2 last = poly[0];
  pts.emplace_back(last.x(), last.y());
  for (int i = 0; i < n; ++i) {
    const Vec2 &a = poly[i], &b = poly[(i + 1) % n];
    const int k = std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing)));
    for (int j = 1; j <= k; ++j) {
      if (i == n - 1 && j == k) break;  // back at the first sample
      const Vec2 q = a + (b - a) * (static_cast<double>(j) / k);
      if (j == k && (q - last).norm() < 0.5 * spacing) continue;
      pts.emplace_back(q.x(), q.y());
      last = q;
    }
  }
  const DT dt(pts.begin(), pts.end());
  const InsideTest inside(poly);
  const BoundaryDistance dist(poly);
  const double eps = 1e-12 * std::max({lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff(), 1.0});
  MedialAxis ma;
  std::unordered_map<const void*, int> index;  // face -> vertex number
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    const Epick::Point_2 c = CGAL::circumcenter(f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point());
    const Vec2 q(c.x(), c.y());
    // the face's corners are boundary points, so the clearance is at most their distance
    const auto& v0 = f->vertex(0)->point();
    const double R = std::hypot(v0.x() - q.x(), v0.y() - q.y());
    if (!(R >= min_radius) || !std::isfinite(q.x()) || !std::isfinite(q.y()) || !inside(q)) continue;
    const double r = dist(q, R * (1 + 1e-12));
    if (!(r > eps) || r < min_radius) continue;
    index[&*f] = static_cast<int>(ma.vertices.size());
    ma.vertices.push_back(q);
    ma.radius.push_back(r);
  }
  if (ma.vertices.empty()) {
    if (min_radius > 0) return ma;  // nothing as wide as asked: an empty axis, not an error
    throw ComputeError("Voronoi diagram of the outline has no vertex inside it (" + std::to_string(n) + " vertices)");
  }
  for (auto e = dt.finite_edges_begin(); e != dt.finite_edges_end(); ++e) {
    const auto f = e->first, g = f->neighbor(e->second);
    const auto a = index.find(&*f), b = index.find(&*g);
    if (a != index.end() && b != index.end())
      ma.edges.emplace_back(std::min(a->second, b->second), std::max(a->second, b->second));
  }
  canonical_order(ma);  // mic: the best vertex; callers wanting the exact circle replace it
  return ma;
}

}  // namespace clumpcore
