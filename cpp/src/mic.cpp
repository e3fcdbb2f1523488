// Maximum inscribed circle of a simple polygon without building its whole Voronoi diagram.
//
// The clearance f(x) (distance to the boundary, negative outside) is 1-Lipschitz, so a square
// cell of centre c and half-diagonal e holds no point better than f(c) + e. Cells are taken best
// bound first (a pole-of-inaccessibility search) and split while they might beat the best point
// found so far. Only the edges within |f(c)| + 2e of c can be nearest to a point of the cell, so
// once a cell sees only a few edges it is solved exactly instead of being split further: the
// maximum of the clearance over the cell is a Voronoi vertex of those sites (three of them
// equidistant), and every such vertex is constructed in closed form from the edge lines and the
// reflex vertices (a convex vertex is never the only nearest boundary point of an interior point:
// a disc touching the boundary only there would have to leave the polygon). The value kept for a
// candidate is always the clearance of the point recomputed on the whole polygon, so the answer
// is the true clearance of a true point, and it is the maximum because every cell that could
// hold a better point was split or solved.
#include <algorithm>
#include <cmath>
#include <queue>
#include <vector>

#include "clumpcore/medial_axis.hpp"

namespace clumpcore {

namespace {

inline Vec2 perp(const Vec2& v) { return Vec2(-v.y(), v.x()); }

struct Edge {
  Vec2 a, b, n;  // end points and unit inward (left) normal
  double c;      // n·a: the signed distance of x to the edge line is n·x − c
};

struct Cell {
  Vec2 c;
  double h;   // half side
  double f;   // clearance at the centre
  double ub;  // bound on the clearance inside
  bool tight = false;  // ub already sharpened by pair_bound
  int list = -1;       // lists_ entry holding every edge that can be nearest in the cell, or -1
  bool operator<(const Cell& o) const { return ub < o.ub; }
};

class Solver {
 public:
  explicit Solver(const Polygon& p) : p_(p), dist_(p), inside_(p) {
    const int n = static_cast<int>(p.size());
    edges_.resize(n);
    reflex_.resize(n);
    for (int i = 0; i < n; ++i) {
      Edge& e = edges_[i];
      e.a = p[i];
      e.b = p[(i + 1) % n];
      e.n = perp(e.b - e.a).normalized();
      e.c = e.n.dot(e.a);
      reflex_[i] = cross(p[i] - p[(i + n - 1) % n], p[(i + 1) % n] - p[i]) < 0;  // right turn
    }
    lo_ = hi_ = p[0];
    for (const Vec2& v : p) lo_ = lo_.cwiseMin(v), hi_ = hi_.cwiseMax(v);
    ext_ = std::max((hi_ - lo_).maxCoeff(), 1e-300);
  }

  const Circle& best() const { return best_; }

  void run() {
    // start from the centroid of the vertices (often a good first guess) and a cover of the
    // bounding box by squares of its shorter side
    Vec2 g = Vec2::Zero();
    for (const Vec2& v : p_) g += v;
    consider(g / static_cast<double>(p_.size()));
    const Vec2 size = hi_ - lo_;
    const double side = std::max(size.minCoeff(), ext_ * 1e-3);
    const int nx = static_cast<int>(std::ceil(size.x() / side)), ny = static_cast<int>(std::ceil(size.y() / side));
    const Vec2 o = (lo_ + hi_) / 2 - Vec2(nx, ny) * (side / 2);
    for (int iy = 0; iy < ny; ++iy)
      for (int ix = 0; ix < nx; ++ix) push(o + Vec2(ix + 0.5, iy + 0.5) * side, side / 2);
    const double tol = 1e-14 * ext_;
    std::vector<int> near;
    while (!queue_.empty()) {
      Cell cell = queue_.top();
      queue_.pop();
      if (cell.ub <= best_.r + tol) break;  // nothing left can beat the best point
      const double e = cell.h * M_SQRT2;
      // the sites that can be nearest somewhere in the cell; asked only once the ring they lie
      // in is thin, since before that nearly every edge qualifies
      // (a child's ball of candidates lies inside its parent's: |Δc| = e/2, |Δf| <= e/2, so a
      // child filters its parent's list instead of asking the grid)
      near.clear();
      const double rho = std::abs(cell.f) + 2 * e;
      if (cell.list >= 0) {
        const double r2 = rho * rho;
        for (int i : lists_[cell.list])
          if (dist2_point_segment(cell.c, edges_[i].a, edges_[i].b) <= r2) near.push_back(i);
      } else if (2 * e < 0.25 * std::abs(cell.f) || e < 1e-6 * ext_) {
        dist_.near(cell.c, rho, near);
      }
      if (!near.empty() && (cell.list < 0 || near.size() < lists_[cell.list].size())) {
        cell.list = static_cast<int>(lists_.size());
        lists_.push_back(near);
      }
      if (!cell.tight && !near.empty() && near.size() <= 48) {
        // sharpen the bound and queue the cell again under it: cells that only looked
        // promising wait, so the best point rises sooner and prunes more
        const double pb = pair_bound(cell, near);
        if (pb <= best_.r + tol) continue;
        if (pb < cell.ub) {
          cell.ub = pb;
          cell.tight = true;
          queue_.push(cell);
          continue;
        }
      }
      const size_t kmax = e < 1e-6 * ext_ ? 16 : 10;
      if (!near.empty() && near.size() <= kmax) {
        solve(cell, near);
        continue;
      }
      if (e < 1e-13 * ext_) continue;  // at the precision floor the centre is the answer
      const double h = cell.h / 2;
      for (int dy = -1; dy <= 1; dy += 2)
        for (int dx = -1; dx <= 1; dx += 2) push(cell.c + Vec2(dx, dy) * h, h, cell.list);
    }
    if (!(best_.r > 0)) throw ComputeError("no interior point found for the inscribed circle");
  }

 private:
  double clearance(const Vec2& q) const {
    const double d = dist_(q);
    return inside_(q) ? d : -d;
  }

  void consider(const Vec2& q) {
    const double f = clearance(q);
    if (f > best_.r) best_ = {q, f};
  }

  // `list`: the parent's candidate edges, which hold the child centre's nearest edge
  void push(const Vec2& c, double h, int list = -1) {
    double f;
    if (list >= 0) {
      double d2 = INFINITY;
      for (int i : lists_[list]) d2 = std::min(d2, dist2_point_segment(c, edges_[i].a, edges_[i].b));
      f = inside_(c) ? std::sqrt(d2) : -std::sqrt(d2);
    } else {
      f = clearance(c);
    }
    if (f > best_.r) best_ = {c, f};
    const double ub = f + h * M_SQRT2;
    if (ub > best_.r) queue_.push({c, h, f, ub, false, list});
  }

  // A sharper bound than f(c) + e: the clearance is at most the mean of the distances to any two
  // of the cell's sites, a convex function whose maximum over the square is at a corner. Two
  // nearly facing edges (the ridge of an elongated grain) bound the cell by about their half gap.
  double pair_bound(const Cell& cell, const std::vector<int>& near) {
    const int n = static_cast<int>(p_.size());
    const int K = static_cast<int>(near.size());
    corner_d_.resize(static_cast<size_t>(K) * 4);
    for (int k = 0; k < K; ++k) {
      const Vec2 &a = p_[near[k]], &b = p_[(near[k] + 1) % n];
      for (int j = 0; j < 4; ++j) {
        const Vec2 q = cell.c + Vec2(j & 1 ? cell.h : -cell.h, j & 2 ? cell.h : -cell.h);
        corner_d_[4 * k + j] = dist_point_segment(q, a, b);
      }
    }
    // sites in order of their nearest corner: a pair is worth at least the mean of its members'
    // nearest-corner distances, so the scan stops once that reaches the bound
    order_.resize(K);
    lo_d_.resize(K);
    for (int k = 0; k < K; ++k) {
      order_[k] = k;
      lo_d_[k] = std::min(std::min(corner_d_[4 * k], corner_d_[4 * k + 1]), std::min(corner_d_[4 * k + 2], corner_d_[4 * k + 3]));
    }
    std::sort(order_.begin(), order_.end(), [&](int a, int b) { return lo_d_[a] < lo_d_[b]; });
    double ub = cell.ub;
    for (int a = 0; a < K && lo_d_[order_[a]] < ub; ++a)
      for (int b = a; b < K; ++b) {
        const int i = order_[a], k = order_[b];
        if (0.5 * (lo_d_[i] + lo_d_[k]) >= ub) break;
        double m = 0;
        for (int j = 0; j < 4; ++j) m = std::max(m, corner_d_[4 * i + j] + corner_d_[4 * k + j]);
        ub = std::min(ub, m / 2);
      }
    return ub;
  }

  // Every Voronoi vertex of the cell's sites (edge lines and reflex end points) near the cell.
  void solve(const Cell& cell, const std::vector<int>& near) {
    const int n = static_cast<int>(p_.size());
    lines_.clear();
    points_.clear();
    for (int i : near) {
      lines_.push_back(i);
      if (reflex_[i]) points_.push_back(i);
      if (reflex_[(i + 1) % n]) points_.push_back((i + 1) % n);
    }
    std::sort(points_.begin(), points_.end());
    points_.erase(std::unique(points_.begin(), points_.end()), points_.end());
    near_ = &near;
    cell_ = &cell;
    const int L = static_cast<int>(lines_.size()), P = static_cast<int>(points_.size());
    for (int i = 0; i < L; ++i)
      for (int j = i + 1; j < L; ++j) {
        for (int k = j + 1; k < L; ++k) lll(edges_[lines_[i]], edges_[lines_[j]], edges_[lines_[k]]);
        for (int k = 0; k < P; ++k) llp(edges_[lines_[i]], edges_[lines_[j]], p_[points_[k]]);
      }
    for (int i = 0; i < P; ++i)
      for (int j = i + 1; j < P; ++j) {
        for (int k = 0; k < L; ++k) lpp(edges_[lines_[k]], p_[points_[i]], p_[points_[j]]);
        for (int k = j + 1; k < P; ++k) ppp(p_[points_[i]], p_[points_[j]], p_[points_[k]]);
      }
  }

  // three lines: n_i·x − r = c_i, by Cramer's rule on the unknowns (x, y, r)
  void lll(const Edge& e1, const Edge& e2, const Edge& e3) {
    const Vec2 u = e2.n - e1.n, v = e3.n - e1.n;  // subtracting rows removes r
    const double d = u.x() * v.y() - u.y() * v.x();
    if (!(std::abs(d) > 1e-12)) return;  // parallel lines: their ridge ends at other vertices
    const double bu = e2.c - e1.c, bv = e3.c - e1.c;
    const Vec2 x((bu * v.y() - u.y() * bv) / d, (u.x() * bv - bu * v.x()) / d);
    candidate(x, e1.n.dot(x) - e1.c);
  }

  // Points on the line x = x0 + t·w where the signed distance is r0 + t·k, at distance r from a
  // point p (given relative: y0 = x0 − p): |y0 + t w|² = (r0 + t k)², with y0 ⟂ w.
  void on_bisector(const Vec2& p, const Vec2& y0, const Vec2& w, double r0, double k) {
    const double A = 1 - k * k, B = -2 * r0 * k, C = y0.squaredNorm() - r0 * r0;
    if (std::abs(A) < 1e-14) {
      if (B != 0) candidate(p + y0 + w * (-C / B), r0 + k * (-C / B));
      return;
    }
    const double disc = B * B - 4 * A * C;
    if (disc < 0) return;
    const double sq = std::sqrt(disc);
    const double q = -0.5 * (B + (B >= 0 ? sq : -sq));  // stable roots q/A and C/q
    const double t1 = q / A;
    candidate(p + y0 + w * t1, r0 + k * t1);
    if (q != 0) {
      const double t2 = C / q;
      candidate(p + y0 + w * t2, r0 + k * t2);
    }
  }

  // two lines and a point
  void llp(const Edge& e1, const Edge& e2, const Vec2& p) {
    const Vec2 m = e1.n - e2.n;
    const double mm = m.squaredNorm();
    if (mm < 1e-24) return;  // parallel with the same orientation: never both nearest at one r
    const double f1 = e1.c - e1.n.dot(p), f2 = e2.c - e2.n.dot(p);
    const Vec2 y0 = m * ((f1 - f2) / mm);
    const Vec2 w = perp(m) / std::sqrt(mm);
    on_bisector(p, y0, w, e1.n.dot(y0) - f1, e1.n.dot(w));
  }

  // a line and two points
  void lpp(const Edge& e, const Vec2& p, const Vec2& q) {
    const Vec2 d = q - p;
    const double dd = d.norm();
    if (!(dd > 0)) return;
    const Vec2 y0 = d / 2, w = perp(d) / dd;
    const double f = e.c - e.n.dot(p);
    on_bisector(p, y0, w, e.n.dot(y0) - f, e.n.dot(w));
  }

  void ppp(const Vec2& a, const Vec2& b, const Vec2& c) {
    const Vec2 u = b - a, v = c - a;
    const double d = 2 * (u.x() * v.y() - u.y() * v.x());
    if (!(std::abs(d) > 0)) return;
    const Vec2 x = a + Vec2(v.y() * u.squaredNorm() - u.y() * v.squaredNorm(),
                            u.x() * v.squaredNorm() - v.x() * u.squaredNorm()) / d;
    candidate(x, (x - a).norm());
  }

  void candidate(const Vec2& x, double r) {
    if (!(r > best_.r) || !std::isfinite(x.x()) || !std::isfinite(x.y())) return;
    // near the cell (a vertex on its border belongs to it; farther ones belong to other cells)
    const double lim = 2 * cell_->h;
    if (std::abs(x.x() - cell_->c.x()) > lim || std::abs(x.y() - cell_->c.y()) > lim) return;
    // a Voronoi vertex of the cell's sites has no site nearer than r
    const double slack = r * 1e-9 + 1e-12 * ext_;
    const int n = static_cast<int>(p_.size());
    for (int i : *near_)
      if (dist_point_segment(x, p_[i], p_[(i + 1) % n]) < r - slack) return;
    consider(x);
  }

  const Polygon& p_;
  BoundaryDistance dist_;
  InsideTest inside_;
  std::vector<Edge> edges_;
  std::vector<char> reflex_;
  Vec2 lo_, hi_;
  double ext_ = 1;
  Circle best_{Vec2::Zero(), -INFINITY};
  std::priority_queue<Cell> queue_;
  std::vector<int> lines_, points_;
  std::vector<std::vector<int>> lists_;
  std::vector<double> corner_d_, lo_d_;
  std::vector<int> order_;
  const std::vector<int>* near_ = nullptr;
  const Cell* cell_ = nullptr;
};

}  // namespace

Circle max_inscribed_circle(const Polygon& poly) {
  // Work relative to the centre of the bounding box: a small outline far from the origin keeps
  // its digits (the shift is exact to rounding for vertices near the centre). Typical grains
  // need 30-100 cells (about 3 us each), long smooth ridges (elongated grains) up to a few per
  // vertex, a 1000:1 needle some 2,000.
  Vec2 lo = poly[0], hi = poly[0];
  for (const Vec2& v : poly) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const Vec2 o = (lo + hi) / 2;
  Polygon q(poly.size());
  for (size_t i = 0; i < poly.size(); ++i) q[i] = poly[i] - o;
  Solver s(q);
  s.run();
  return {s.best().c + o, s.best().r};
}

}  // namespace clumpcore
