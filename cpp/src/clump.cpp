#include "clumpcore/clump.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <queue>
#include <sstream>

#include "clumpcore/contour.hpp"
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

using Arcs = std::vector<std::pair<double, double>>;

// Adds to `cov` the arc of circle ci that circle cj covers (d: distance of their centres, which
// overlap: d < ri + rj); returns true when cj buries ci whole. Of two identical circles the one
// with `ci_first` keeps its boundary.
bool cover_arc(const Circle& ci, const Circle& cj, double d, bool ci_first, Arcs& cov) {
  if (d + ci.r <= cj.r) return !(d == 0 && ci.r == cj.r && ci_first);
  if (d + cj.r <= ci.r) return false;  // cj inside ci
  const double phi = std::atan2(cj.c.y() - ci.c.y(), cj.c.x() - ci.c.x());
  const double ca = (ci.r * ci.r + d * d - cj.r * cj.r) / (2 * ci.r * d);
  const double al = std::acos(std::clamp(ca, -1.0, 1.0));
  const double a = std::fmod(phi - al + 4 * M_PI, 2 * M_PI), b = a + 2 * al;
  if (b > 2 * M_PI) {
    cov.emplace_back(a, 2 * M_PI);
    cov.emplace_back(0, b - 2 * M_PI);
  } else {
    cov.emplace_back(a, b);
  }
  return false;
}

// Calls f(a, b) for each gap [a, b] of [0, 2π] that the arcs in `cov` (sorted here) leave.
template <class F>
void for_gaps(Arcs& cov, F&& f) {
  std::sort(cov.begin(), cov.end());
  double t = 0;
  for (const auto& [a, b] : cov) {
    if (a > t) f(t, a);
    t = std::max(t, b);
  }
  if (t < 2 * M_PI) f(t, 2 * M_PI);
}

// uncovered arcs [a, b] (radians, a < b) of circle i
Arcs free_arcs(const std::vector<Circle>& cs, size_t i) {
  const Circle& ci = cs[i];
  Arcs cov;
  for (size_t j = 0; j < cs.size(); ++j) {
    if (j == i) continue;
    const double d = (cs[j].c - ci.c).norm();
    if (d >= ci.r + cs[j].r) continue;
    if (cover_arc(ci, cs[j], d, i < j, cov)) return {};
  }
  Arcs out;
  for_gaps(cov, [&](double a, double b) { out.emplace_back(a, b); });
  return out;
}

}  // namespace

Polygon union_outline(const std::vector<Circle>& cs, double px) {
  if (cs.empty()) throw InputError("union_outline: no circles");
  if (!(px > 0) || !std::isfinite(px)) throw InputError("union_outline: px must be positive");
  Vec2 lo = cs[0].c, hi = cs[0].c;
  for (const Circle& c : cs) {
    lo = lo.cwiseMin(c.c - Vec2(c.r, c.r));
    hi = hi.cwiseMax(c.c + Vec2(c.r, c.r));
  }
  const int w = static_cast<int>(std::ceil((hi.x() - lo.x()) * px)) + 5;
  const int h = static_cast<int>(std::ceil((hi.y() - lo.y()) * px)) + 5;
  if (static_cast<double>(w) * h > 4e8) throw InputError("union_outline: raster too large");
  std::vector<std::uint8_t> img(static_cast<size_t>(w) * h, 0);
  for (const Circle& c : cs) {
    // pixel (i, j) is inside when (j − cx)² + (i − cy)² <= rr², filled a row span at a time
    const double cx = (c.c.x() - lo.x()) * px + 2, cy = (c.c.y() - lo.y()) * px + 2, rr = c.r * px;
    const int i0 = std::max(0, static_cast<int>(std::ceil(cy - rr))), i1 = std::min(h - 1, static_cast<int>(std::floor(cy + rr)));
    for (int i = i0; i <= i1; ++i) {
      const double dy = i - cy, w2 = rr * rr - dy * dy;
      if (w2 < 0) continue;
      const double half = std::sqrt(w2);
      int j0 = std::max(0, static_cast<int>(std::ceil(cx - half))), j1 = std::min(w - 1, static_cast<int>(std::floor(cx + half)));
      // settle the span's ends with the same test the raster defines
      while (j0 <= j1 && (j0 - cx) * (j0 - cx) + dy * dy > rr * rr) ++j0;
      while (j1 >= j0 && (j1 - cx) * (j1 - cx) + dy * dy > rr * rr) --j1;
      if (j0 <= j1) std::fill(img.begin() + static_cast<long>(i) * w + j0, img.begin() + static_cast<long>(i) * w + j1 + 1, 1);
    }
  }
  Polygon p = trace_outline(img.data(), h, w);
  for (Vec2& v : p) v = (v - Vec2(2, 2)) / px + lo;
  return p;
}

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
  if (!(ar > 0 && ar <= 1)) bad("ar", ar, "must be in (0, 1]");
  if (!(max_dev >= 0) || !std::isfinite(max_dev)) bad("max_dev", max_dev, "must be >= 0");
  if (max_circles < 1) bad("max_circles", max_circles, "must be >= 1");
  if (!(grid > 1e-4 && grid <= 0.1)) bad("grid", grid, "must be in (1e-4, 0.1]");
}

namespace {

// Area of a growing union of circles, kept up to date as circles are added: by Green's theorem
// the area is a sum over circles of an integral over each one's free arcs, and adding a circle
// changes only the terms of the circles it overlaps. The arc each pair covers on each other is
// found once, when the second of them arrives.
class UnionArea {
 public:
  double area() const { return area_; }
  void add(const Circle& c) {
    const size_t k = cs_.size();
    cs_.push_back(c);
    cover_.emplace_back();
    buried_.push_back(0);
    term_.push_back(0);
    touched_.clear();
    for (size_t i = 0; i < k; ++i) {
      const double d = (cs_[i].c - c.c).norm();
      if (d >= cs_[i].r + c.r) continue;
      cover(i, k, d);
      cover(k, i, d);
      touched_.push_back(i);
    }
    touched_.push_back(k);
    for (size_t i : touched_) {
      area_ -= term_[i];
      term_[i] = term(i);
      area_ += term_[i];
    }
  }

 private:
  void cover(size_t i, size_t j, double d) {
    if (cover_arc(cs_[i], cs_[j], d, i < j, cover_[i])) buried_[i] = 1;
  }

  double term(size_t i) {
    if (buried_[i]) return 0;
    const double cx = cs_[i].c.x(), cy = cs_[i].c.y(), r = cs_[i].r;
    double a2 = 0;
    for_gaps(cover_[i], [&](double a, double b) {
      a2 += r * r * (b - a) + r * (cx * (std::sin(b) - std::sin(a)) - cy * (std::cos(b) - std::cos(a)));
    });
    return 0.5 * a2;
  }

  std::vector<Circle> cs_;
  std::vector<Arcs> cover_;
  std::vector<char> buried_;
  std::vector<double> term_;
  std::vector<size_t> touched_;
  double area_ = 0;
};

// Bits set in x. Portable SWAR form: without -mpopcnt, __builtin_popcountll is a library call.
inline int popcount64(uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return static_cast<int>((x * 0x0101010101010101ull) >> 56);
}

// Coverage samples: the points lo + ((ix + ½)h, (iy + ½)h) inside the grain, kept as bit rows so
// that the samples a circle adds are counted a 64-bit word at a time along each row it spans.
class Coverage {
 public:
  Coverage(const Polygon& g, double h) : h_(h) {
    Vec2 hi = g[0];
    lo_ = g[0];
    for (const Vec2& v : g) lo_ = lo_.cwiseMin(v), hi = hi.cwiseMax(v);
    nx_ = static_cast<int>(std::ceil((hi.x() - lo_.x()) / h)) + 1;
    ny_ = static_cast<int>(std::ceil((hi.y() - lo_.y()) / h)) + 1;
    words_ = (nx_ + 63) / 64;
    inside_.assign(static_cast<size_t>(ny_) * words_, 0);
    covered_.assign(inside_.size(), 0);
    // scanline fill: a sample is inside when an odd number of edges cross its row to its right
    std::vector<std::vector<double>> xs(ny_);
    const int n = static_cast<int>(g.size());
    for (int i = 0; i < n; ++i) {
      const Vec2 &a = g[i], &b = g[(i + 1) % n];
      if (a.y() == b.y()) continue;
      const double ylo = std::min(a.y(), b.y()), yhi = std::max(a.y(), b.y());
      // rows whose y lies in [ylo, yhi): the same half-open rule as InsideTest
      const int r0 = std::max(0, static_cast<int>(std::ceil((ylo - lo_.y()) / h - 0.5)));
      const int r1 = std::min(ny_ - 1, static_cast<int>(std::floor((yhi - lo_.y()) / h - 0.5)));
      for (int iy = r0; iy <= r1; ++iy) {
        const double y = lo_.y() + (iy + 0.5) * h;
        if ((a.y() > y) == (b.y() > y)) continue;
        xs[iy].push_back(a.x() + (y - a.y()) * (b.x() - a.x()) / (b.y() - a.y()));
      }
    }
    for (int iy = 0; iy < ny_; ++iy) {
      std::sort(xs[iy].begin(), xs[iy].end());
      for (size_t k = 0; k + 1 < xs[iy].size(); k += 2) {
        const int x0 = std::max(0, static_cast<int>(std::floor((xs[iy][k] - lo_.x()) / h - 0.5)) + 1);
        const int x1 = std::min(nx_ - 1, static_cast<int>(std::ceil((xs[iy][k + 1] - lo_.x()) / h - 0.5)) - 1);
        for (int ix = x0; ix <= x1; ++ix) {
          const double x = lo_.x() + (ix + 0.5) * h;
          if (x > xs[iy][k] && x < xs[iy][k + 1]) inside_[static_cast<size_t>(iy) * words_ + ix / 64] |= 1ull << (ix % 64);
        }
      }
    }
  }

  long covered() const { return n_cov_; }

  /// The samples inside a circle as (word, bits) pairs, for repeated counting.
  using Footprint = std::vector<std::pair<uint32_t, uint64_t>>;
  Footprint footprint(const Circle& c) const {
    Footprint fp;
    spans(c, [&](size_t w, uint64_t mask) {
      if (const uint64_t m = inside_[w] & mask) fp.emplace_back(static_cast<uint32_t>(w), m);
    });
    return fp;
  }

  /// Samples of the footprint not yet covered.
  int gain(const Footprint& fp) const {
    int n = 0;
    for (const auto& [w, m] : fp) n += popcount64(m & ~covered_[w]);
    return n;
  }

  void add(const Circle& c) {
    spans(c, [&](size_t w, uint64_t mask) {
      const uint64_t fresh = inside_[w] & ~covered_[w] & mask;
      n_cov_ += popcount64(fresh);
      covered_[w] |= fresh;
    });
  }

 private:
  // calls f(word index, bit mask) for the words holding the samples within the circle
  template <class F>
  void spans(const Circle& c, F&& f) const {
    const int y0 = std::max(0, static_cast<int>(std::ceil((c.c.y() - c.r - lo_.y()) / h_ - 0.5)));
    const int y1 = std::min(ny_ - 1, static_cast<int>(std::floor((c.c.y() + c.r - lo_.y()) / h_ - 0.5)));
    const double r2 = c.r * c.r;
    for (int iy = y0; iy <= y1; ++iy) {
      const double dy = lo_.y() + (iy + 0.5) * h_ - c.c.y();
      const double w2 = r2 - dy * dy;
      if (w2 < 0) continue;
      const double half = std::sqrt(w2);
      const int x0 = std::max(0, static_cast<int>(std::ceil((c.c.x() - half - lo_.x()) / h_ - 0.5)));
      const int x1 = std::min(nx_ - 1, static_cast<int>(std::floor((c.c.x() + half - lo_.x()) / h_ - 0.5)));
      if (x0 > x1) continue;
      const size_t row = static_cast<size_t>(iy) * words_;
      const int w0 = x0 / 64, w1 = x1 / 64;
      for (int w = w0; w <= w1; ++w) {
        uint64_t mask = ~0ull;
        if (w == w0) mask &= ~0ull << (x0 % 64);
        if (w == w1 && x1 % 64 != 63) mask &= (1ull << (x1 % 64 + 1)) - 1;
        f(row + w, mask);
      }
    }
  }

  Vec2 lo_;
  double h_;
  int nx_ = 1, ny_ = 1, words_ = 1;
  std::vector<uint64_t> inside_, covered_;
  long n_cov_ = 0;
};

// deviation between the grain outline and the union's boundary, in normalised units
void deviation(const Polygon& grain, const BoundaryDistance& gdist, const std::vector<Circle>& cs,
               double& hausdorff, double& mean) {
  const double h = 0.004;
  const Polygon gp = resample_uniform(grain, std::max(64, static_cast<int>(perimeter(grain) / h)));
  double mx = 0, sum = 0;
  size_t cnt = 0;
  size_t last = 0;  // the nearest circle of the previous sample: a good first guess
  for (const Vec2& p : gp) {
    double d = (p - cs[last].c).norm() - cs[last].r;
    for (size_t k = 0; k < cs.size(); ++k) {
      const Circle& c = cs[k];
      const double lim = d + c.r;  // circle k is nearer only if |p - c| < d + r
      const double q2 = (p - c.c).squaredNorm();
      if (lim <= 0 || q2 >= lim * lim) continue;
      const double dk = std::sqrt(q2) - c.r;
      if (dk < d) d = dk, last = k;
    }
    d = std::max(d, 0.0);
    mx = std::max(mx, d), sum += d, ++cnt;
  }
  // the distance is 1-Lipschitz: the previous point's distance plus the step bounds this one's,
  // which prunes the grid search (the bound never falls below the true distance, so the result
  // is the same)
  Vec2 prev(0, 0);
  double prev_d = INFINITY;
  for (const Vec2& p : union_boundary_points(cs, h)) {
    const double d = gdist(p, (prev_d + (p - prev).norm()) * (1 + 1e-12));
    prev = p, prev_d = d;
    mx = std::max(mx, d), sum += d, ++cnt;
  }
  hausdorff = mx;
  mean = cnt ? sum / cnt : 0;
}

}  // namespace

Clump make_clump(const Polygon& outline, const ClumpParams& cp, const RoundnessParams& rp) {
  cp.check();
  const Measurement m = measure(outline, rp);
  const Polygon p = validate_polygon(outline);
  // candidate centres: the Voronoi diagram of the outline's vertices approximates the medial
  // axis to about half a sample spacing (1/256 of the extent), far below the coverage grid
  const MedialAxis ma = sampled_medial_axis(p, 0, cp.grid * m.d);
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
    // samples along the edges longer than two grid steps, about two grid steps apart (the
    // vertices of the sampled axis are already that dense elsewhere)
    const Vec2 pa = to_norm(ma.vertices[a]), pb = to_norm(ma.vertices[b]);
    const int k = static_cast<int>(std::ceil((pb - pa).norm() / (4 * h)));
    const double ra = ma.radius[a] / out.scale, rb = ma.radius[b] / out.scale;
    for (int j = 1; j < k; ++j) {
      const double t = static_cast<double>(j) / k;
      const Vec2 q = pa + (pb - pa) * t;
      const double la = t * (pb - pa).norm(), lb = (1 - t) * (pb - pa).norm();
      // the clearance is 1-Lipschitz: within an end's clearance of it the sample is inside, and
      // the clearance is at most that end's plus the distance (a bound that prunes the search)
      if (!(la < ra || lb < rb) && !inside(q)) continue;
      const double r = gdist(q, std::min(ra + la, rb + lb) * (1 + 1e-12));
      if (r >= h) cand.push_back({q, r});
    }
  }

  // non-maximum suppression: the medial axis of a pixel outline has many near-duplicate
  // vertices; a candidate closer than a fifth of its radius (or a grid step) to a larger kept
  // one covers nearly the same samples
  {
    std::sort(cand.begin(), cand.end(), [](const Circle& a, const Circle& b) {
      return a.r > b.r || (a.r == b.r && (a.c.x() < b.c.x() || (a.c.x() == b.c.x() && a.c.y() < b.c.y())));
    });
    // kept circles filed in square buckets as wide as the largest suppression radius
    const double cell = cand.empty() ? 1.0 : std::max(0.2 * cand.front().r, h);
    Vec2 clo = Vec2::Zero(), chi = Vec2::Zero();
    if (!cand.empty()) clo = chi = cand.front().c;
    for (const Circle& c : cand) clo = clo.cwiseMin(c.c), chi = chi.cwiseMax(c.c);
    const int bx = static_cast<int>((chi.x() - clo.x()) / cell) + 1, by = static_cast<int>((chi.y() - clo.y()) / cell) + 1;
    std::vector<std::vector<int>> bucket(static_cast<size_t>(bx) * by);
    std::vector<Circle> kept;
    for (const Circle& c : cand) {
      const double lim = std::max(0.2 * c.r, h);
      const int ix = static_cast<int>((c.c.x() - clo.x()) / cell), iy = static_cast<int>((c.c.y() - clo.y()) / cell);
      bool near = false;
      for (int y = std::max(0, iy - 1); y <= std::min(by - 1, iy + 1) && !near; ++y)
        for (int x = std::max(0, ix - 1); x <= std::min(bx - 1, ix + 1) && !near; ++x)
          for (int j : bucket[static_cast<size_t>(y) * bx + x])
            if ((kept[j].c - c.c).squaredNorm() < lim * lim) {
              near = true;
              break;
            }
      if (!near) {
        bucket[static_cast<size_t>(iy) * bx + ix].push_back(static_cast<int>(kept.size()));
        kept.push_back(c);
      }
    }
    cand.swap(kept);
  }

  // coverage samples on a grid inside the grain
  Coverage cov(g, h);
  // footprints of the candidates, made when a candidate is first counted
  std::vector<Coverage::Footprint> fps(cand.size());
  std::vector<char> has_fp(cand.size(), 0);
  auto gain_of = [&](int k) {
    if (!has_fp[k]) fps[k] = cov.footprint(cand[k]), has_fp[k] = 1;
    return cov.gain(fps[k]);
  };
  for (const Circle& c : sel) cov.add(c);

  UnionArea uarea;
  size_t added = 0;  // circles of sel already in uarea
  auto done = [&]() {
    // the covered-sample fraction tracks AR within ±0.0072 (seen over 1,700 checks on analytic
    // and real grains at AR 0.9-0.995); the exact union area is only worth computing near the
    // target
    const double ar_est = cov.covered() * h * h / out.grain_area;
    if (ar_est < cp.ar - 0.0075 && cp.max_dev <= 0) return false;
    while (added < sel.size()) uarea.add(sel[added++]);
    out.clump_area = uarea.area();
    out.ar = out.clump_area / out.grain_area;
    if (out.ar >= cp.ar) return true;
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
    const double need = 1.05 * (cp.ar * out.grain_area / (h * h) - cov.covered()) + 5;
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
    cov.add(cand[k]);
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
