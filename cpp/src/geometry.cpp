#include "clumpcore/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace clumpcore {

double signed_area(const Polygon& p) {
  // relative to the first vertex: a small polygon far from the origin would otherwise lose its
  // area (and its orientation) to cancellation
  const size_t n = p.size();
  if (n < 3) return 0.0;
  const Vec2 o = p[0];
  double a = 0.0;
  for (size_t i = 0, j = n - 1; i < n; j = i++) a += cross(p[j] - o, p[i] - o);
  return 0.5 * a;
}

double perimeter(const Polygon& p) {
  const size_t n = p.size();
  double s = 0.0;
  for (size_t i = 0, j = n - 1; i < n; j = i++) s += (p[i] - p[j]).norm();
  return s;
}

Moments moments(const Polygon& p) {
  // shift to the first vertex to limit cancellation for far-away coordinates
  const size_t n = p.size();
  Moments m;
  if (n < 3) return m;
  const Vec2 o = p[0];
  double a = 0, cx = 0, cy = 0, sxx = 0, syy = 0, sxy = 0;
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 u = p[j] - o, v = p[i] - o;
    const double w = cross(u, v);
    a += w;
    cx += (u.x() + v.x()) * w;
    cy += (u.y() + v.y()) * w;
    sxx += (u.y() * u.y() + u.y() * v.y() + v.y() * v.y()) * w;
    syy += (u.x() * u.x() + u.x() * v.x() + v.x() * v.x()) * w;
    sxy += (u.x() * v.y() + 2 * u.x() * u.y() + 2 * v.x() * v.y() + v.x() * u.y()) * w;
  }
  a *= 0.5;
  m.area = a;
  if (a == 0.0) return m;
  const double gx = cx / (6 * a), gy = cy / (6 * a);
  m.centroid = o + Vec2(gx, gy);
  // second moments about the local origin, then parallel-axis shift to the centroid
  m.ixx = sxx / 12.0 - a * gy * gy;
  m.iyy = syy / 12.0 - a * gx * gx;
  m.ixy = sxy / 24.0 - a * gx * gy;
  return m;
}

namespace {

int orient(const Vec2& a, const Vec2& b, const Vec2& c) {
  const double v = cross(b - a, c - a);
  return (v > 0) - (v < 0);
}

bool on_segment(const Vec2& a, const Vec2& b, const Vec2& q) {
  return std::min(a.x(), b.x()) <= q.x() && q.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= q.y() && q.y() <= std::max(a.y(), b.y());
}

bool segments_touch(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const int o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
  if (o1 != o2 && o3 != o4) return true;
  if (o1 == 0 && on_segment(a, b, c)) return true;
  if (o2 == 0 && on_segment(a, b, d)) return true;
  if (o3 == 0 && on_segment(c, d, a)) return true;
  if (o4 == 0 && on_segment(c, d, b)) return true;
  return false;
}

}  // namespace

std::pair<int, int> find_self_intersection(const Polygon& p) {
  const int n = static_cast<int>(p.size());
  // sweep over x: edges sorted by their left end, compared while x-intervals overlap
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto xmin = [&](int e) { return std::min(p[e].x(), p[(e + 1) % n].x()); };
  auto xmax = [&](int e) { return std::max(p[e].x(), p[(e + 1) % n].x()); };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return xmin(a) < xmin(b); });
  for (int ii = 0; ii < n; ++ii) {
    const int e = order[ii];
    const Vec2 &a = p[e], &b = p[(e + 1) % n];
    const double ylo = std::min(a.y(), b.y()), yhi = std::max(a.y(), b.y()), xh = xmax(e);
    for (int jj = ii + 1; jj < n && xmin(order[jj]) <= xh; ++jj) {
      const int f = order[jj];
      const Vec2 &c = p[f], &d = p[(f + 1) % n];
      if (std::max(c.y(), d.y()) < ylo || std::min(c.y(), d.y()) > yhi) continue;
      const bool adjacent = (f == (e + 1) % n) || (e == (f + 1) % n);
      if (adjacent) {
        // neighbours share a vertex; they are bad only when they fold back onto each other
        const Vec2 shared = (f == (e + 1) % n) ? b : a;
        const Vec2 other_e = (f == (e + 1) % n) ? a : b;
        const Vec2 other_f = (f == (e + 1) % n) ? d : c;
        if (orient(shared, other_e, other_f) == 0 && (other_e - shared).dot(other_f - shared) > 0)
          return {std::min(e, f), std::max(e, f)};
        continue;
      }
      if (segments_touch(a, b, c, d)) return {std::min(e, f), std::max(e, f)};
    }
  }
  return {-1, -1};
}

Polygon validate_polygon(const Polygon& in) {
  for (size_t i = 0; i < in.size(); ++i)
    if (!std::isfinite(in[i].x()) || !std::isfinite(in[i].y())) {
      std::ostringstream s;
      s << "outline vertex " << i << " is not finite (" << in[i].x() << ", " << in[i].y() << ")";
      throw InputError(s.str());
    }
  Polygon p;
  p.reserve(in.size());
  for (const Vec2& v : in)
    if (p.empty() || v != p.back()) p.push_back(v);
  while (p.size() > 1 && p.front() == p.back()) p.pop_back();
  if (p.size() < 3)
    throw InputError("outline has " + std::to_string(p.size()) +
                     " distinct vertices; a polygon needs at least 3");
  const double a = signed_area(p);
  Vec2 lo = p[0], hi = p[0];
  for (const Vec2& v : p) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  if (!(std::abs(a) > 1e-12 * (hi - lo).squaredNorm())) {
    // a crossing outline (a bowtie: its lobes' areas cancel) is named as such; collinear
    // vertices (every fan triangle flat) are zero area
    double lobes = 0;
    for (size_t i = 1; i + 1 < p.size(); ++i) lobes += std::abs(cross(p[i] - p[0], p[i + 1] - p[0]));
    const auto hit = lobes > 1e-12 * (hi - lo).squaredNorm() ? find_self_intersection(p)
                                                             : std::pair<int, int>{-1, -1};
    if (hit.first >= 0) {
      std::ostringstream s;
      s << "outline is self-intersecting: edges " << hit.first << " and " << hit.second << " cross or overlap";
      throw InputError(s.str());
    }
    throw InputError("outline has zero area (all vertices collinear or nearly so)");
  }
  if (a < 0) std::reverse(p.begin(), p.end());
  const auto hit = find_self_intersection(p);
  if (hit.first >= 0) {
    std::ostringstream s;
    s << "outline is self-intersecting: edges " << hit.first << " and " << hit.second
      << " cross or overlap";
    throw InputError(s.str());
  }
  return p;
}

Polygon convex_hull(const Polygon& in) {
  Polygon pts = in;
  std::sort(pts.begin(), pts.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  const size_t n = pts.size();
  if (n < 3) return pts;
  Polygon h(2 * n);
  size_t k = 0;
  for (size_t i = 0; i < n; ++i) {
    while (k >= 2 && cross(h[k - 1] - h[k - 2], pts[i] - h[k - 2]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (size_t i = n - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 1] - h[k - 2], pts[i] - h[k - 2]) <= 0) --k;
    h[k++] = pts[i];
  }
  h.resize(k - 1);
  return h;
}

Rect min_area_rect(const Polygon& hull_in) {
  // The optimal rectangle has one side on a hull edge (Freeman & Shapira). Rotating calipers:
  // for edge i the extreme vertices along the edge (max r, min l) and along its inward normal
  // (max t) only move forward as i goes round, so the whole sweep is O(h).
  const size_t n = hull_in.size();
  if (n < 3) throw InputError("hull has fewer than 3 vertices");
  Polygon hull = hull_in;
  if (signed_area(hull) < 0) std::reverse(hull.begin(), hull.end());  // counter-clockwise
  auto nxt = [n](size_t k) { return (k + 1) % n; };
  Rect best;
  double best_area = INFINITY;
  size_t r = 0, t = 0, l = 0;
  bool started = false;
  for (size_t i = 0; i < n; ++i) {
    Vec2 e = hull[nxt(i)] - hull[i];
    const double len = e.norm();
    if (len == 0) continue;
    e /= len;
    const Vec2 nrm(-e.y(), e.x());  // inward for a counter-clockwise hull
    if (!started) r = i;  // first edge: start each caliper from the one before it
    for (size_t k = 0; k < n && hull[nxt(r)].dot(e) >= hull[r].dot(e); ++k) r = nxt(r);
    if (!started) t = r;
    for (size_t k = 0; k < n && hull[nxt(t)].dot(nrm) >= hull[t].dot(nrm); ++k) t = nxt(t);
    if (!started) l = t, started = true;
    for (size_t k = 0; k < n && hull[nxt(l)].dot(e) <= hull[l].dot(e); ++k) l = nxt(l);
    const double lo = hull[l].dot(e), hi = hull[r].dot(e);
    const double lo2 = hull[i].dot(nrm), hi2 = hull[t].dot(nrm);
    const double area = (hi - lo) * (hi2 - lo2);
    if (area < best_area) {
      best_area = area;
      const double a = hi - lo, b = hi2 - lo2;
      best.center = e * (0.5 * (lo + hi)) + nrm * (0.5 * (lo2 + hi2));
      if (a >= b) {
        best.length = a, best.width = b, best.angle = std::atan2(e.y(), e.x());
      } else {
        best.length = b, best.width = a, best.angle = std::atan2(nrm.y(), nrm.x());
      }
    }
  }
  // fold the angle into (-pi/2, pi/2]
  while (best.angle > M_PI / 2) best.angle -= M_PI;
  while (best.angle <= -M_PI / 2) best.angle += M_PI;
  return best;
}

namespace {

// On [t0, t1] the extreme vertices of the hull along u = (cos t, sin t) and n = (-sin t, cos t)
// are fixed, so the rectangle at orientation t has sides p·u and q·n.
struct CaliperPiece {
  double t0, t1;
  Vec2 p, q;
};

// Rotating calipers over t in [0, pi/2): the pieces between the edge directions folded into
// that range. O(h log h) for h hull vertices (counter-clockwise, no collinear vertices).
std::vector<CaliperPiece> caliper_pieces(const Polygon& hull) {
  const size_t n = hull.size();
  std::vector<double> brk;
  brk.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const Vec2 e = hull[(i + 1) % n] - hull[i];
    double t = std::fmod(std::atan2(e.y(), e.x()), M_PI / 2);
    if (t < 0) t += M_PI / 2;
    if (t >= M_PI / 2) t = 0;
    brk.push_back(t);
  }
  std::sort(brk.begin(), brk.end());
  brk.erase(std::unique(brk.begin(), brk.end()), brk.end());
  std::vector<CaliperPiece> out;
  out.reserve(brk.size());
  size_t ext[4] = {0, 0, 0, 0};  // extreme vertex along u, n, -u, -n
  bool first = true;
  for (size_t k = 0; k < brk.size(); ++k) {
    const double t0 = brk[k], t1 = k + 1 < brk.size() ? brk[k + 1] : brk[0] + M_PI / 2;
    if (!(t1 - t0 > 1e-13)) continue;
    const double tm = 0.5 * (t0 + t1);
    const Vec2 u(std::cos(tm), std::sin(tm)), nv(-u.y(), u.x());
    const Vec2 dir[4] = {u, nv, -u, -nv};
    for (int d = 0; d < 4; ++d) {
      size_t& i = ext[d];
      if (first) {
        for (size_t j = 1; j < n; ++j)
          if (hull[j].dot(dir[d]) > hull[i].dot(dir[d])) i = j;
      } else {
        // the extreme vertex only moves forward (counter-clockwise) as t grows
        for (size_t step = 0; step < n && hull[(i + 1) % n].dot(dir[d]) > hull[i].dot(dir[d]); ++step)
          i = (i + 1) % n;
      }
    }
    first = false;
    out.push_back({t0, t1, hull[ext[0]] - hull[ext[2]], hull[ext[1]] - hull[ext[3]]});
  }
  return out;
}

}  // namespace

namespace {

void piece_extents(const CaliperPiece& c, double t, double& a, double& b) {
  const double co = std::cos(t), si = std::sin(t);
  a = c.p.x() * co + c.p.y() * si;
  b = -c.q.x() * si + c.q.y() * co;
}

// Adds to sw and sws the integrals over the piece of w = exp(-(A - ref) / delta) and of w times
// width/length. The piece is split where width and length swap (a kink of width/length:
// a - b = (p.x - q.y) cos t + (p.y + q.x) sin t vanishes at psi + pi/2 (mod pi), at most once
// on a piece, which is shorter than pi/2), and each part integrated by 5-point Gauss–Legendre
// on sub-pieces short enough for the weight to change by at most a factor e.
void integrate_piece(const CaliperPiece& c, double ref, double delta, double& sw, double& sws) {
  static const double gx[5] = {0.0, -0.5384693101056831, 0.5384693101056831, -0.9061798459386640,
                               0.9061798459386640};
  static const double gw[5] = {0.5688888888888889, 0.4786286704993665, 0.4786286704993665,
                               0.2369268850561891, 0.2369268850561891};
  auto integrate = [&](double lo, double hi) {
    // A = C + D cos(2t + phi) with |D| <= |p||q|/2, so |dA/dt| <= |A'(mid)| + |p||q|·len
    const double len = hi - lo, tm = 0.5 * (lo + hi);
    const double co = std::cos(tm), si = std::sin(tm);
    const double am = c.p.x() * co + c.p.y() * si, bm = -c.q.x() * si + c.q.y() * co;
    const double dam = -c.p.x() * si + c.p.y() * co, dbm = -c.q.x() * co - c.q.y() * si;
    const double slope = std::abs(dam * bm + am * dbm) + c.p.norm() * c.q.norm() * len;
    const int m = static_cast<int>(std::clamp(std::ceil(len * slope / delta), 1.0, 4096.0));
    const double h = len / m;
    for (int j = 0; j < m; ++j) {
      const double mid = lo + (j + 0.5) * h;
      for (int g = 0; g < 5; ++g) {
        double a, b;
        piece_extents(c, mid + 0.5 * h * gx[g], a, b);
        const double w = 0.5 * h * gw[g] * std::exp(-(a * b - ref) / delta);
        sw += w;
        sws += w * (a < b ? a / b : b / a);
      }
    }
  };
  const double psi = std::atan2(c.p.y() + c.q.x(), c.p.x() - c.q.y());
  double cut = NAN;
  for (int k = -3; k <= 3; ++k) {
    const double z = psi + M_PI / 2 + k * M_PI;
    if (z > c.t0 && z < c.t1) cut = z;
  }
  if (std::isnan(cut)) {
    integrate(c.t0, c.t1);
  } else {
    integrate(c.t0, cut);
    integrate(cut, c.t1);
  }
}

// the minimum-area rectangle over the pieces: on a piece the area a·b is C + D·cos(2t + phi)
// without interior minimum (where it would lie, one side would be negative), so it is at a
// piece end. Returns false for a degenerate hull.
bool min_piece_rect(const std::vector<CaliperPiece>& pieces, double& a_min, double& s_min, double& perim) {
  a_min = INFINITY, s_min = 1, perim = 0;
  for (const CaliperPiece& c : pieces)
    for (double t : {c.t0, c.t1}) {
      double a, b;
      piece_extents(c, t, a, b);
      if (a * b < a_min) a_min = a * b, s_min = std::min(a, b) / std::max(a, b), perim = 2 * (a + b);
    }
  return a_min > 0;
}

}  // namespace

double tie_averaged_sphericity(const Polygon& hull, double sigma) {
  if (hull.size() < 3) throw InputError("hull has fewer than 3 vertices");
  if (!(sigma >= 0) || !std::isfinite(sigma)) throw InputError("tie strip sigma must be finite and >= 0");
  const std::vector<CaliperPiece> pieces = caliper_pieces(hull);
  double a_min, s_min, perim;
  if (!min_piece_rect(pieces, a_min, s_min, perim)) return 1.0;
  const double delta = sigma * perim;
  if (!(delta > 0) || !std::isfinite(delta)) return s_min;
  double sw = 0, sws = 0;
  for (const CaliperPiece& c : pieces) {
    double a0, b0, a1, b1;
    piece_extents(c, c.t0, a0, b0);
    piece_extents(c, c.t1, a1, b1);
    if (std::min(a0 * b0, a1 * b1) - a_min > 36 * delta) continue;  // weight below e^-36
    integrate_piece(c, a_min, delta, sw, sws);
  }
  return sw > 0 ? sws / sw : s_min;
}

double candidate_sphericity(const Polygon& hull, double sigma) {
  if (hull.size() < 3) throw InputError("hull has fewer than 3 vertices");
  if (!(sigma >= 0) || !std::isfinite(sigma)) throw InputError("tie strip sigma must be finite and >= 0");
  const std::vector<CaliperPiece> pieces = caliper_pieces(hull);
  const int m = static_cast<int>(pieces.size());
  double a_min, s_min, perim;
  if (!min_piece_rect(pieces, a_min, s_min, perim)) return 1.0;
  const double delta = sigma * perim;
  if (!(delta > 0) || !std::isfinite(delta) || m < 1) return s_min;
  auto area_at = [](const CaliperPiece& c, double t) {
    double a, b;
    piece_extents(c, t, a, b);
    return a * b;
  };
  // the area at each piece start (a rotating-calipers event; the area is continuous across
  // events) and the highest area inside each piece (the sinusoid's interior maximum, sampled)
  constexpr int kSamples = 8;
  std::vector<double> a0(m), top(m), first(m), last(m);
  for (int k = 0; k < m; ++k) {
    const CaliperPiece& c = pieces[k];
    a0[k] = area_at(c, c.t0);
    top[k] = std::max(a0[k], area_at(c, c.t1));
    for (int j = 1; j < kSamples; ++j) {
      const double v = area_at(c, c.t0 + (c.t1 - c.t0) * j / kSamples);
      top[k] = std::max(top[k], v);
      if (j == 1) first[k] = v;
      if (j == kSamples - 1) last[k] = v;
    }
  }
  // candidates: the local minima, events where the area rises into both neighbouring pieces
  std::vector<int> mins;
  for (int k = 0; k < m; ++k)
    if (first[k] >= a0[k] && last[(k - 1 + m) % m] >= a0[k]) mins.push_back(k);
  const int nm = static_cast<int>(mins.size());
  if (nm == 0) return s_min;
  // each candidate: the angle-weighted mean width/length over its own basin (a broad flat basin
  // is averaged, however the rotation samples it), with weight exp(-(A - A_min) / strip) times
  // 1 - exp(-prominence / strip), its prominence the climb over the lower of the two barriers
  // to a lower minimum (the global minimum: unbounded). A pixel ripple in a basin makes a
  // minimum of small prominence and next to no weight, and the weight changes continuously as
  // a ripple grows, so a basin splitting in two does not make the average jump.
  double sw = 0, sws = 0;
  for (int i = 0; i < nm; ++i) {
    const int k0 = mins[i];
    double climb = INFINITY;
    for (int dir : {1, -1}) {
      double bar = a0[k0];
      for (int step = 1; step <= m; ++step) {
        const int k = ((k0 + dir * step) % m + m) % m;
        bar = std::max(bar, top[dir > 0 ? (k - 1 + m) % m : k]);  // the piece crossed
        if (k == k0) break;
        if (a0[k] < a0[k0] || (a0[k] == a0[k0] && k < k0)) {  // a lower minimum (ties: lower index)
          climb = std::min(climb, bar - a0[k0]);
          break;
        }
      }
    }
    const double w = std::exp(-(a0[k0] - a_min) / delta) * (std::isinf(climb) ? 1.0 : -std::expm1(-climb / delta));
    if (!(w > 1e-16)) continue;
    // its basin: the pieces reached from it, both ways, before the area rises kBasin strips
    // above it (where the weight inside the basin is down to e^-kBasin)
    constexpr double kBasin = 3;
    const double thr = a0[k0] + kBasin * delta;
    std::vector<char> in(m, 0);
    for (int k = k0, step = 0; step < m; k = (k + 1) % m, ++step) {
      in[k] = 1;
      if (top[k] > thr) break;
    }
    for (int k = (k0 - 1 + m) % m, step = 0; step < m && !in[k]; k = (k - 1 + m) % m, ++step) {
      in[k] = 1;
      if (top[k] > thr) break;
    }
    double bw = 0, bws = 0;
    for (int k = 0; k < m; ++k)
      if (in[k]) integrate_piece(pieces[k], a0[k0], delta, bw, bws);
    sw += w;
    double a, b;
    piece_extents(pieces[k0], pieces[k0].t0, a, b);
    sws += w * (bw > 0 ? bws / bw : std::min(a, b) / std::max(a, b));
  }
  return sw > 0 ? sws / sw : s_min;
}

namespace {

Circle circle_two(const Vec2& a, const Vec2& b) { return {0.5 * (a + b), 0.5 * (a - b).norm()}; }

Circle circle_three(const Vec2& a, const Vec2& b, const Vec2& c) {
  const Vec2 u = b - a, v = c - a;
  const double d = 2 * cross(u, v);
  if (std::abs(d) < 1e-300) {
    // collinear: the circle on the two farthest points
    Circle c1 = circle_two(a, b), c2 = circle_two(a, c), c3 = circle_two(b, c);
    if (c1.r >= c2.r && c1.r >= c3.r) return c1;
    return c2.r >= c3.r ? c2 : c3;
  }
  const double uu = u.squaredNorm(), vv = v.squaredNorm();
  const Vec2 o(v.y() * uu - u.y() * vv, u.x() * vv - v.x() * uu);
  const Vec2 ctr = a + o / d;
  return {ctr, (ctr - a).norm()};
}

bool contains(const Circle& c, const Vec2& p) {
  return (p - c.c).norm() <= c.r * (1 + 1e-12) + 1e-300;
}

}  // namespace

Circle min_enclosing_circle(const Polygon& in) {
  // Welzl's move-to-front algorithm over the hull with a fixed pseudo-random order
  Polygon pts = convex_hull(in);
  if (pts.empty()) throw InputError("no points for the enclosing circle");
  if (pts.size() == 1) return {pts[0], 0.0};
  uint64_t state = 0x9E3779B97F4A7C15ull;
  for (size_t i = pts.size() - 1; i > 0; --i) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    std::swap(pts[i], pts[(state >> 33) % (i + 1)]);
  }
  Circle c{pts[0], 0.0};
  for (size_t i = 1; i < pts.size(); ++i) {
    if (contains(c, pts[i])) continue;
    c = {pts[i], 0.0};
    for (size_t j = 0; j < i; ++j) {
      if (contains(c, pts[j])) continue;
      c = circle_two(pts[i], pts[j]);
      for (size_t k = 0; k < j; ++k)
        if (!contains(c, pts[k])) c = circle_three(pts[i], pts[j], pts[k]);
    }
  }
  return c;
}

bool point_in_polygon(const Polygon& p, const Vec2& q) {
  bool inside = false;
  const size_t n = p.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 &a = p[i], &b = p[j];
    if ((a.y() > q.y()) != (b.y() > q.y())) {
      const double x = a.x() + (q.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (q.x() < x) inside = !inside;
    }
  }
  return inside;
}

InsideTest::InsideTest(const Polygon& p) : p_(p) {
  const int n = static_cast<int>(p.size());
  double y1 = p[0].y();
  y0_ = p[0].y();
  for (const Vec2& v : p) y0_ = std::min(y0_, v.y()), y1 = std::max(y1, v.y());
  nb_ = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(n))));
  h_ = std::max((y1 - y0_) / nb_, 1e-300);
  std::vector<int> count(nb_ + 1, 0);
  auto band = [&](double y) { return std::clamp(static_cast<int>((y - y0_) / h_), 0, nb_ - 1); };
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      start_.assign(nb_ + 1, 0);
      for (int b = 0; b < nb_; ++b) start_[b + 1] = start_[b] + count[b];
      items_.assign(start_.back(), 0);
      std::fill(count.begin(), count.end(), 0);
    }
    for (int i = 0, j = n - 1; i < n; j = i++) {
      const int b0 = band(std::min(p[i].y(), p[j].y())), b1 = band(std::max(p[i].y(), p[j].y()));
      for (int b = b0; b <= b1; ++b) {
        if (pass == 1) items_[start_[b] + count[b]] = i;
        ++count[b];
      }
    }
  }
}

bool InsideTest::operator()(const Vec2& q) const {
  if (q.y() < y0_ || q.y() > y0_ + nb_ * h_) return false;
  const int n = static_cast<int>(p_.size());
  const int b = std::clamp(static_cast<int>((q.y() - y0_) / h_), 0, nb_ - 1);
  bool inside = false;
  for (int k = start_[b]; k < start_[b + 1]; ++k) {
    const int i = items_[k], j = (i + n - 1) % n;
    const Vec2 &a = p_[i], &c = p_[j];
    if ((a.y() > q.y()) != (c.y() > q.y())) {
      const double x = a.x() + (q.y() - a.y()) * (c.x() - a.x()) / (c.y() - a.y());
      if (q.x() < x) inside = !inside;
    }
  }
  return inside;
}

double dist_to_boundary(const Polygon& p, const Vec2& q) {
  double d = INFINITY;
  const size_t n = p.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) d = std::min(d, dist_point_segment(q, p[j], p[i]));
  return d;
}

Polygon resample_uniform(const Polygon& p, int n) {
  const size_t m = p.size();
  std::vector<double> s(m + 1, 0.0);
  for (size_t i = 0; i < m; ++i) s[i + 1] = s[i] + (p[(i + 1) % m] - p[i]).norm();
  const double total = s[m];
  Polygon out;
  out.reserve(n);
  size_t k = 0;
  for (int i = 0; i < n; ++i) {
    const double t = total * i / n;
    while (k + 1 < m && s[k + 1] <= t) ++k;
    const double seg = s[k + 1] - s[k];
    const double f = seg > 0 ? (t - s[k]) / seg : 0.0;
    out.push_back(p[k] + f * (p[(k + 1) % m] - p[k]));
  }
  return out;
}

Polygon merge_collinear(const Polygon& p) {
  const size_t n = p.size();
  if (n < 4) return p;
  Polygon out;
  out.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const Vec2 &a = p[(i + n - 1) % n], &b = p[i], &c = p[(i + 1) % n];
    const bool straight = cross(b - a, c - b) == 0.0 && (b - a).dot(c - b) > 0;
    if (!straight) out.push_back(b);
  }
  return out.size() >= 3 ? out : p;
}

double dist_point_line(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double l = ab.norm();
  return l > 0 ? std::abs(cross(ab, p - a)) / l : (p - a).norm();
}

std::vector<int> douglas_peucker_closed(const Polygon& pts, double tol) {
  const int n = static_cast<int>(pts.size());
  // split the closed curve at vertex 0 and the vertex farthest from it
  int far = 0;
  double dmax = -1;
  for (int i = 0; i < n; ++i) {
    const double d = (pts[i] - pts[0]).squaredNorm();
    if (d > dmax) dmax = d, far = i;
  }
  std::vector<char> key(n, 0);
  key[0] = key[far] = 1;
  std::vector<std::pair<int, int>> stack{{0, far}, {far, n}};
  while (!stack.empty()) {
    const auto [a, b] = stack.back();
    stack.pop_back();
    if (b - a < 2) continue;
    const Vec2 &pa = pts[a % n], &pb = pts[b % n];
    int worst = -1;
    double wd = tol;
    for (int i = a + 1; i < b; ++i) {
      const double d = dist_point_line(pts[i % n], pa, pb);
      if (d > wd) wd = d, worst = i;
    }
    if (worst < 0) continue;
    key[worst % n] = 1;
    stack.push_back({a, worst});
    stack.push_back({worst, b});
  }
  std::vector<int> out;
  for (int i = 0; i < n; ++i)
    if (key[i]) out.push_back(i);
  return out;
}


Polygon simplify_closed(const Polygon& p, double tol) {
  if (tol <= 0 || p.size() < 4) return p;
  Polygon out;
  for (int i : douglas_peucker_closed(p, tol)) out.push_back(p[i]);
  return out.size() >= 3 ? out : p;
}

}  // namespace clumpcore
