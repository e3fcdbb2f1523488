#include "clumpcore/clump.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <queue>
#include <sstream>

#include "clumpcore/medial_axis.hpp"

namespace clumpcore {

namespace {

// 20-point Gauss–Legendre rule on [-1, 1], computed once by Newton's method
struct Gauss {
  std::array<double, 20> x{}, w{};
  Gauss() {
    const int n = 20;
    for (int i = 0; i < n; ++i) {
      double z = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1, p1 = z;
        for (int k = 2; k <= n; ++k) {
          const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
          p0 = p1, p1 = p2;
        }
        dp = n * (z * p1 - p0) / (z * z - 1);
        const double dz = p1 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-16) break;
      }
      x[i] = z;
      w[i] = 2 / ((1 - z * z) * dp * dp);
    }
  }
};
const Gauss& gauss() {
  static const Gauss g;
  return g;
}

// uncovered arcs [a, b] (radians, a < b) of circle i
std::vector<std::pair<double, double>> free_arcs(const std::vector<Circle>& cs, size_t i) {
  const Circle& ci = cs[i];
  std::vector<std::pair<double, double>> cov;
  for (size_t j = 0; j < cs.size(); ++j) {
    if (j == i) continue;
    const Circle& cj = cs[j];
    const double d = (cj.c - ci.c).norm();
    if (d >= ci.r + cj.r) continue;
    if (d + ci.r <= cj.r) {
      // inside j (for identical circles the lower index keeps the boundary)
      if (d == 0 && ci.r == cj.r && i < j) continue;
      return {};
    }
    if (d + cj.r <= ci.r) continue;  // j inside i
    const double phi = std::atan2(cj.c.y() - ci.c.y(), cj.c.x() - ci.c.x());
    const double ca = (ci.r * ci.r + d * d - cj.r * cj.r) / (2 * ci.r * d);
    const double al = std::acos(std::clamp(ca, -1.0, 1.0));
    double a = phi - al, b = phi + al;
    a = std::fmod(a + 4 * M_PI, 2 * M_PI);
    b = a + 2 * al;
    if (b > 2 * M_PI) {
      cov.emplace_back(a, 2 * M_PI);
      cov.emplace_back(0, b - 2 * M_PI);
    } else {
      cov.emplace_back(a, b);
    }
  }
  std::sort(cov.begin(), cov.end());
  std::vector<std::pair<double, double>> out;
  double t = 0;
  for (const auto& [a, b] : cov) {
    if (a > t) out.emplace_back(t, a);
    t = std::max(t, b);
  }
  if (t < 2 * M_PI) out.emplace_back(t, 2 * M_PI);
  return out;
}

}  // namespace

UnionProps union_properties(const std::vector<Circle>& cs) {
  UnionProps u;
  if (cs.empty()) return u;
  Vec2 o = Vec2::Zero();  // local origin for precision
  for (const Circle& c : cs) o += c.c;
  o /= static_cast<double>(cs.size());
  const Gauss& g = gauss();
  double A = 0, sx = 0, sy = 0, ixx = 0, iyy = 0;
  for (size_t i = 0; i < cs.size(); ++i) {
    const double cx = cs[i].c.x() - o.x(), cy = cs[i].c.y() - o.y(), r = cs[i].r;
    for (const auto& [a, b] : free_arcs(cs, i)) {
      const double h = 0.5 * (b - a), m = 0.5 * (a + b);
      for (int k = 0; k < 20; ++k) {
        const double t = m + h * g.x[k], w = h * g.w[k];
        const double ct = std::cos(t), st = std::sin(t);
        const double x = cx + r * ct, y = cy + r * st, dx = -r * st, dy = r * ct;
        A += w * 0.5 * (x * dy - y * dx);
        sx += w * 0.5 * x * x * dy;
        sy -= w * 0.5 * y * y * dx;
        ixx += w * x * x * x / 3 * dy;
        iyy -= w * y * y * y / 3 * dx;
      }
    }
  }
  u.area = A;
  const Vec2 c(sx / A, sy / A);
  u.centroid = c + o;
  u.polar = ixx + iyy - A * c.squaredNorm();
  return u;
}

std::vector<Vec2> union_boundary_points(const std::vector<Circle>& cs, double spacing) {
  std::vector<Vec2> pts;
  for (size_t i = 0; i < cs.size(); ++i)
    for (const auto& [a, b] : free_arcs(cs, i)) {
      const int k = std::max(1, static_cast<int>(std::ceil((b - a) * cs[i].r / spacing)));
      for (int j = 0; j <= k; ++j) {
        const double t = a + (b - a) * j / k;
        pts.push_back(cs[i].c + cs[i].r * Vec2(std::cos(t), std::sin(t)));
      }
    }
  return pts;
}

void ClumpParams::check() const {
  auto bad = [](const char* name, double v, const char* why) {
    std::ostringstream s;
    s << "clump parameter " << name << " = " << v << " is invalid: " << why;
    throw InputError(s.str());
  };
  if (!(target_ar > 0 && target_ar <= 1)) bad("target_ar", target_ar, "must be in (0, 1]");
  if (!(max_dev >= 0) || !std::isfinite(max_dev)) bad("max_dev", max_dev, "must be >= 0");
  if (max_circles < 1) bad("max_circles", max_circles, "must be >= 1");
  if (!(grid > 1e-4 && grid <= 0.1)) bad("grid", grid, "must be in (1e-4, 0.1]");
}

namespace {

// deviation between the grain outline and the union's boundary, in normalised units
void deviation(const Polygon& grain, const BoundaryDistance& gdist, const std::vector<Circle>& cs,
               double& hausdorff, double& mean) {
  const double h = 0.004;
  const Polygon gp = resample_uniform(grain, std::max(64, static_cast<int>(perimeter(grain) / h)));
  double mx = 0, sum = 0;
  size_t cnt = 0;
  for (const Vec2& p : gp) {
    double d = INFINITY;
    for (const Circle& c : cs) d = std::min(d, (p - c.c).norm() - c.r);
    d = std::max(d, 0.0);
    mx = std::max(mx, d), sum += d, ++cnt;
  }
  for (const Vec2& p : union_boundary_points(cs, h)) {
    const double d = gdist(p);
    mx = std::max(mx, d), sum += d, ++cnt;
  }
  hausdorff = mx;
  mean = cnt ? sum / cnt : 0;
}

}  // namespace

Clump make_clump(const Polygon& outline, const ClumpParams& cp, const RoundnessParams& rp) {
  cp.check();
  MedialAxis ma;
  const Measurement m = measure(outline, rp, &ma);
  const Polygon p = validate_polygon(outline);
  Clump out;
  out.origin = m.centroid;
  out.R = m.R;
  out.S = m.S;
  out.scale = m.d;
  out.angle = m.ellipse_angle;
  const double cs = std::cos(-out.angle), sn = std::sin(-out.angle);
  auto to_norm = [&](const Vec2& v) {
    const Vec2 u = (v - out.origin) / out.scale;
    return Vec2(cs * u.x() - sn * u.y(), sn * u.x() + cs * u.y());
  };
  Polygon g(p.size());
  for (size_t i = 0; i < p.size(); ++i) g[i] = to_norm(p[i]);
  out.grain_area = signed_area(g);
  const BoundaryDistance gdist(g);
  const InsideTest inside(g);

  // corner circles, exactly as measured
  std::vector<Circle> sel;
  for (const Corner& c : m.corners) sel.push_back({to_norm(c.circle.c), c.circle.r / out.scale});
  out.n_corner = static_cast<int>(sel.size());

  // candidates: medial-axis vertices and edge midpoints, each with its clearance
  std::vector<Circle> cand;
  const double h = cp.grid;
  for (size_t k = 0; k < ma.vertices.size(); ++k)
    if (ma.radius[k] / out.scale >= h) cand.push_back({to_norm(ma.vertices[k]), ma.radius[k] / out.scale});
  for (const auto& [a, b] : ma.edges) {
    // samples along the edge, about two grid steps apart (at least its midpoint)
    const Vec2 pa = to_norm(ma.vertices[a]), pb = to_norm(ma.vertices[b]);
    const int k = std::max(2, static_cast<int>(std::ceil((pb - pa).norm() / (2 * h))));
    for (int j = 1; j < k; ++j) {
      const Vec2 q = pa + (pb - pa) * (static_cast<double>(j) / k);
      if (!inside(q)) continue;
      const double r = gdist(q);
      if (r >= h) cand.push_back({q, r});
    }
  }

  // non-maximum suppression: the medial axis of a pixel outline has many near-duplicate
  // vertices; a candidate closer than a fifth of its radius (or a grid step) to a larger kept
  // one covers nearly the same samples
  {
    std::sort(cand.begin(), cand.end(), [](const Circle& a, const Circle& b) { return a.r > b.r; });
    std::vector<Circle> kept;
    for (const Circle& c : cand) {
      const double lim = std::max(0.2 * c.r, h);
      bool near = false;
      for (const Circle& k : kept)
        if ((k.c - c.c).squaredNorm() < lim * lim) {
          near = true;
          break;
        }
      if (!near) kept.push_back(c);
    }
    cand.swap(kept);
  }

  // coverage samples on a grid inside the grain
  Vec2 lo = g[0], hi = g[0];
  for (const Vec2& v : g) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / h)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / h)) + 1;
  std::vector<int> id(static_cast<size_t>(nx) * ny, -1);
  std::vector<Vec2> sp;
  for (int iy = 0; iy < ny; ++iy)
    for (int ix = 0; ix < nx; ++ix) {
      const Vec2 q = lo + Vec2((ix + 0.5) * h, (iy + 0.5) * h);
      if (inside(q)) {
        id[static_cast<size_t>(iy) * nx + ix] = static_cast<int>(sp.size());
        sp.push_back(q);
      }
    }
  std::vector<char> covered(sp.size(), 0);
  auto for_points = [&](const Circle& c, auto&& f) {
    const int x0 = std::max(0, static_cast<int>((c.c.x() - c.r - lo.x()) / h - 0.5));
    const int x1 = std::min(nx - 1, static_cast<int>((c.c.x() + c.r - lo.x()) / h + 0.5));
    const int y0 = std::max(0, static_cast<int>((c.c.y() - c.r - lo.y()) / h - 0.5));
    const int y1 = std::min(ny - 1, static_cast<int>((c.c.y() + c.r - lo.y()) / h + 0.5));
    const double r2 = c.r * c.r;
    for (int iy = y0; iy <= y1; ++iy)
      for (int ix = x0; ix <= x1; ++ix) {
        const int k = id[static_cast<size_t>(iy) * nx + ix];
        if (k >= 0 && (sp[k] - c.c).squaredNorm() <= r2) f(k);
      }
  };
  auto gain_of = [&](int k) {
    int n = 0;
    for_points(cand[k], [&](int q) { n += !covered[q]; });
    return n;
  };
  for (const Circle& c : sel) for_points(c, [&](int k) { covered[k] = 1; });

  long n_cov = 0;
  for (char c : covered) n_cov += c;
  auto done = [&]() {
    // the covered-sample fraction tracks AR to about a grid step; the exact union area is only
    // worth computing near the target
    const double ar_est = n_cov * h * h / out.grain_area;
    if (ar_est < cp.target_ar - 0.02 && cp.max_dev <= 0) return false;
    const UnionProps u = union_properties(sel);
    out.clump_area = u.area;
    out.ar = u.area / out.grain_area;
    if (out.ar >= cp.target_ar) return true;
    if (cp.max_dev > 0) {
      deviation(g, gdist, sel, out.hausdorff, out.mean_dev);
      if (out.hausdorff <= cp.max_dev) return true;
    }
    return false;
  };
  // lazy greedy maximum coverage: gains only shrink as circles are added
  std::priority_queue<std::pair<int, int>> heap;
  // keys start as upper bounds (the samples a circle could cover at most), so candidates are
  // only evaluated when they reach the top
  // (the samples a circle could cover at most)
  auto bound = [&](int k) { return static_cast<int>(M_PI * cand[k].r * cand[k].r / (h * h)) + 4; };
  for (size_t k = 0; k < cand.size(); ++k) heap.push({bound(static_cast<int>(k)), static_cast<int>(k)});
  std::vector<int> by_size(cand.size());
  for (size_t k = 0; k < cand.size(); ++k) by_size[k] = static_cast<int>(k);
  std::sort(by_size.begin(), by_size.end(), [&](int a, int b) { return cand[a].r < cand[b].r; });
  // a grain the roundness step found to be one circle (its single corner fits the whole
  // outline) is modelled by that circle alone
  const bool disc = m.corners.size() == 1 && m.corners[0].first == 0 &&
                    m.corners[0].last == static_cast<int>(m.smoothed.size()) - 1;
  bool finished = sel.empty() ? false : (disc || done());
  bool replaced = false;
  while (!finished && !heap.empty() && static_cast<int>(sel.size()) < cp.max_circles) {
    int k = heap.top().second;
    heap.pop();
    const int now = gain_of(k);
    if (now <= 0) continue;
    if (!heap.empty() && now < heap.top().first) {
      heap.push({now, k});
      continue;
    }
    // when the best circle would overshoot the target area, the smallest one that still
    // reaches it is taken instead: fewer wasted points, AR close to the target
    // (once, with a margin for the sampling error of the point count)
    const double need = 1.05 * (cp.target_ar * out.grain_area / (h * h) - n_cov) + 5;
    if (!replaced && now > need && need > 0) {
      replaced = true;
      // the smallest candidate (by radius) that still reaches the target
      for (int j : by_size) {
        if (bound(j) < need) continue;
        if (gain_of(j) >= need) {
          k = j;
          break;
        }
      }
    }
    sel.push_back(cand[k]);
    for_points(cand[k], [&](int q) { n_cov += !covered[q]; covered[q] = 1; });
    finished = done();
  }
  if (sel.empty()) throw ComputeError("clump has no circle (no corner and no medial-axis candidate)");
  const UnionProps u = union_properties(sel);
  out.clump_area = u.area;
  out.ar = u.area / out.grain_area;
  out.polar = u.polar;
  out.offset = u.centroid;
  deviation(g, gdist, sel, out.hausdorff, out.mean_dev);
  for (const Circle& c : sel) {
    const double d = gdist(c.c);
    out.protrusion = std::max(out.protrusion, inside(c.c) ? c.r - d : c.r + d);
  }
  out.circles = sel;
  out.is_corner.assign(sel.size(), 0);
  for (int i = 0; i < out.n_corner; ++i) out.is_corner[i] = 1;
  return out;
}

}  // namespace clumpcore
