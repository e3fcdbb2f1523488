#include "clumpcore/shape.hpp"
#include "clumpcore/threads.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#ifdef CLUMPCORE_OPENMP
#include <omp.h>
#endif

namespace clumpcore {

void RoundnessParams::check() const {
  auto bad = [](const std::string& name, double v, const std::string& why) {
    std::ostringstream s;
    s << "roundness parameter " << name << " = " << v << " is invalid: " << why;
    throw InputError(s.str());
  };
  if (!(std_diameter > 0) || !std::isfinite(std_diameter)) bad("std_diameter", std_diameter, "must be > 0");
  if (!(spacing > 0) || !(spacing <= std_diameter / 8)) bad("spacing", spacing, "must be in (0, std_diameter/8]");
  if (!(loess_span >= 0 && loess_span < 0.5)) bad("loess_span", loess_span, "must be in [0, 0.5)");
  if (!(min_window_px >= 0) || !std::isfinite(min_window_px)) bad("min_window_px", min_window_px, "must be >= 0");
  if (!(max_dev > 0) || !std::isfinite(max_dev)) bad("max_dev", max_dev, "must be > 0");
  if (!(inside_factor > 0 && inside_factor <= 1)) bad("inside_factor", inside_factor, "must be in (0, 1]");
  if (!(flat_factor > 0) || !std::isfinite(flat_factor)) bad("flat_factor", flat_factor, "must be > 0");
  if (!(fit_tolerance > 0) || !std::isfinite(fit_tolerance)) bad("fit_tolerance", fit_tolerance, "must be > 0");
  if (!(pixel_tolerance >= 0) || !std::isfinite(pixel_tolerance)) bad("pixel_tolerance", pixel_tolerance, "must be >= 0");
  if (!(max_dev_px >= 0) || !std::isfinite(max_dev_px)) bad("max_dev_px", max_dev_px, "must be >= 0");
  if (phases < 1 || phases > 64) bad("phases", phases, "must be in [1, 64]");
  if (min_corner_points < 3) bad("min_corner_points", min_corner_points, "must be >= 3");
  if (sphericity_ties != "candidates" && sphericity_ties != "angle")
    throw InputError("roundness parameter sphericity_ties = '" + sphericity_ties +
                     "' is invalid: must be 'candidates' or 'angle'");
  if (corner_method != "curvature" && corner_method != "chords")
    throw InputError("roundness parameter corner_method = '" + corner_method +
                     "' is invalid: must be 'curvature' or 'chords'");
  if (!(curvature_window > 0) || !std::isfinite(curvature_window))
    bad("curvature_window", curvature_window, "must be > 0");
  if (!(curvature_window_px >= 0) || !std::isfinite(curvature_window_px))
    bad("curvature_window_px", curvature_window_px, "must be >= 0");
  if (!(corner_split >= 0 && corner_split <= 1)) bad("corner_split", corner_split, "must be in [0, 1]");
  if (!(corner_level >= 0 && corner_level < 1)) bad("corner_level", corner_level, "must be in [0, 1)");
  if (!(corner_softness >= 0) || !std::isfinite(corner_softness))
    bad("corner_softness", corner_softness, "must be >= 0");
  if (!(run_hysteresis >= 0 && run_hysteresis < 1))
    bad("run_hysteresis", run_hysteresis, "must be in [0, 1)");
  if (!(resolved_radius_px >= 0) || !std::isfinite(resolved_radius_px))
    bad("resolved_radius_px", resolved_radius_px, "must be >= 0");
  if (window_phases < 1 || window_phases > 15) bad("window_phases", window_phases, "must be in [1, 15]");
  if (!(window_spread >= 0 && window_spread < 0.5)) bad("window_spread", window_spread, "must be in [0, 0.5)");
  if (smoothing_phases < 1 || smoothing_phases > 15)
    bad("smoothing_phases", smoothing_phases, "must be in [1, 15]");
  if (!(smoothing_spread >= 0 && smoothing_spread < 0.9))
    bad("smoothing_spread", smoothing_spread, "must be in [0, 0.9)");
  if (!(sphericity_tie_px >= 0) || !std::isfinite(sphericity_tie_px))
    bad("sphericity_tie_px", sphericity_tie_px, "must be >= 0");
  if (!std::isfinite(noise_px)) bad("noise_px", noise_px, "must be finite (< 0: estimate it)");
  if (!(noise_est_window_px >= 4) || !std::isfinite(noise_est_window_px))
    bad("noise_est_window_px", noise_est_window_px, "must be >= 4");
  if (!(noise_floor_px >= 0) || !std::isfinite(noise_floor_px)) bad("noise_floor_px", noise_floor_px, "must be >= 0");
  if (!(noise_tolerance >= 0) || !std::isfinite(noise_tolerance)) bad("noise_tolerance", noise_tolerance, "must be >= 0");
  if (!(noise_fit_tolerance >= 0) || !std::isfinite(noise_fit_tolerance))
    bad("noise_fit_tolerance", noise_fit_tolerance, "must be >= 0");
  if (!(noise_window >= 0) || !std::isfinite(noise_window)) bad("noise_window", noise_window, "must be >= 0");
  if (!std::isfinite(corner_merge_gap)) bad("corner_merge_gap", corner_merge_gap, "must be finite (< 0: no merging)");
  if (!(noise_window_floor_px >= 0) || !std::isfinite(noise_window_floor_px))
    bad("noise_window_floor_px", noise_window_floor_px, "must be >= 0");
  if (!(noise_arc_merge >= 0) || !std::isfinite(noise_arc_merge)) bad("noise_arc_merge", noise_arc_merge, "must be >= 0 (0: off)");
  if (!(noise_merge_floor_px > 0) || !std::isfinite(noise_merge_floor_px))
    bad("noise_merge_floor_px", noise_merge_floor_px, "must be > 0");
  if (!(corner_wedge_flank >= 0) || !std::isfinite(corner_wedge_flank))
    bad("corner_wedge_flank", corner_wedge_flank, "must be >= 0 (0: off)");
  if (!(corner_wedge_straight > 0) || !std::isfinite(corner_wedge_straight))
    bad("corner_wedge_straight", corner_wedge_straight, "must be > 0");
}

int Measurement::RL() const { return static_cast<int>(std::lround(100.0 * R)); }
int Measurement::SL() const { return static_cast<int>(std::lround(100.0 * S)); }

namespace {

// Rows of the equivalent kernels of a tricube-weighted local quadratic fit over 2·half + 1
// equally spaced points: row 0 gives the value at the centre, row 1 the first derivative and
// row 2 half the second derivative.
Eigen::Matrix3Xd local_quadratic_kernels(int half) {
  const int q = 2 * half + 1;
  Eigen::Matrix3d xtwx = Eigen::Matrix3d::Zero();
  Eigen::Matrix3Xd xw(3, q);
  for (int t = -half; t <= half; ++t) {
    const double u = std::abs(t) / (half + 1.0);
    const double w = std::pow(1 - u * u * u, 3);
    const Eigen::Vector3d x(1.0, t, double(t) * t);
    xtwx += w * x * x.transpose();
    xw.col(t + half) = w * x;
  }
  return xtwx.inverse() * xw;
}

// x and y of a closed curve's points with `pad` points of wrap-around on both sides, so that a
// window [i - pad, i + pad] is x[i .. i + 2 pad] (contiguous: the filters below vectorise)
void periodic_coordinates(const Polygon& pts, int pad, std::vector<double>& x, std::vector<double>& y) {
  const int n = static_cast<int>(pts.size());
  x.resize(n + 2 * pad);
  y.resize(n + 2 * pad);
  for (int j = 0; j < n + 2 * pad; ++j) {
    const Vec2& p = pts[((j - pad) % n + n) % n];
    x[j] = p.x(), y[j] = p.y();
  }
}

}  // namespace

Polygon loess_closed(const Polygon& pts, double span, int min_points) {
  const int n = static_cast<int>(pts.size());
  int q = std::max(static_cast<int>(std::lround(span * n)), min_points);
  q = std::min(q, n / 2);
  if (q % 2 == 0) ++q;
  if (q < 5) return pts;  // a quadratic needs more than 3 points to smooth anything
  const int m = (q - 1) / 2;
  const Eigen::Matrix3Xd k = local_quadratic_kernels(m);
  std::vector<double> x, y;
  periodic_coordinates(pts, m, x, y);
  // tap-major loops: each pass is an independent multiply-add per point, which vectorises
  std::vector<double> sx(n, 0.0), sy(n, 0.0);
  for (int t = 0; t <= 2 * m; ++t) {
    const double w = k(0, t);
    const double* xt = x.data() + t;
    const double* yt = y.data() + t;
    for (int i = 0; i < n; ++i) sx[i] += w * xt[i], sy[i] += w * yt[i];
  }
  Polygon out(n);
  for (int i = 0; i < n; ++i) out[i] = Vec2(sx[i], sy[i]);
  return out;
}

std::vector<double> curvature_closed(const Polygon& pts, int half) {
  const int n = static_cast<int>(pts.size());
  half = std::max(2, std::min(half, (n - 1) / 2));
  const Eigen::Matrix3Xd k = local_quadratic_kernels(half);
  std::vector<double> x, y;
  periodic_coordinates(pts, half, x, y);
  // tap-major loops (they vectorise); the first-derivative kernel is odd and the second even,
  // so taps t and -t share one multiply
  std::vector<double> d1x(n, 0.0), d1y(n, 0.0), d2x(n, 0.0), d2y(n, 0.0);
  {
    const double c2 = 2 * k(2, half);
    const double* xc = x.data() + half;
    const double* yc = y.data() + half;
    for (int i = 0; i < n; ++i) d2x[i] = c2 * xc[i], d2y[i] = c2 * yc[i];
  }
  for (int t = 1; t <= half; ++t) {
    const double c1 = k(1, half + t), c2 = 2 * k(2, half + t);
    const double *xp = x.data() + half + t, *xm = x.data() + half - t;
    const double *yp = y.data() + half + t, *ym = y.data() + half - t;
    for (int i = 0; i < n; ++i) {
      d1x[i] += c1 * (xp[i] - xm[i]);
      d1y[i] += c1 * (yp[i] - ym[i]);
      d2x[i] += c2 * (xp[i] + xm[i]);
      d2y[i] += c2 * (yp[i] + ym[i]);
    }
  }
  std::vector<double> out(n);
  for (int i = 0; i < n; ++i) {
    const double sp2 = d1x[i] * d1x[i] + d1y[i] * d1y[i];
    out[i] = sp2 > 0 ? (d1x[i] * d2y[i] - d1y[i] * d2x[i]) / (sp2 * std::sqrt(sp2)) : 0.0;
  }
  return out;
}

std::vector<int> discretise_closed(const Polygon& pts, double tol) { return douglas_peucker_closed(pts, tol); }

namespace {

// Gauss–Newton on the geometric residuals |p - c| - r from the circle (c, r); pts are centred
// on `mean` for conditioning
Circle refine_circle(const Polygon& pts, Circle start) {
  Vec2 mean = Vec2::Zero();
  for (const Vec2& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Vec2 c = start.c - mean;
  double r = start.r;
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const Vec2& p0 : pts) {
      const Vec2 v = (p0 - mean) - c;
      const double dist = v.norm();
      if (dist == 0) continue;
      const Eigen::Vector3d jrow(-v.x() / dist, -v.y() / dist, -1.0);
      const double res = dist - r;
      jtj += jrow * jrow.transpose();
      jtr += jrow * res;
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) break;
    c += Vec2(step[0], step[1]);
    r += step[2];
    if (step.norm() < 1e-12 * std::max(1.0, r)) break;
  }
  if (!(r > 0) || !std::isfinite(r)) return {mean, INFINITY};
  return {c + mean, r};
}

}  // namespace

Circle fit_circle(const Polygon& pts) {
  const int n = static_cast<int>(pts.size());
  if (n < 3) throw InputError("a circle fit needs at least 3 points");
  Vec2 mean = Vec2::Zero();
  for (const Vec2& p : pts) mean += p;
  mean /= n;
  // Kåsa: minimise sum (x^2 + y^2 + D x + E y + F)^2 on centred coordinates
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (const Vec2& p0 : pts) {
    const Vec2 p = p0 - mean;
    const Eigen::Vector3d row(p.x(), p.y(), 1.0);
    a += row * row.transpose();
    rhs -= row * p.squaredNorm();
  }
  const Eigen::Vector3d sol = a.ldlt().solve(rhs);
  const Vec2 c(-0.5 * sol[0], -0.5 * sol[1]);
  const double r2 = c.squaredNorm() - sol[2];
  if (!(r2 > 0) || !std::isfinite(r2)) return {mean, INFINITY};
  return refine_circle(pts, {c + mean, std::sqrt(r2)});
}

namespace {

struct Run {
  int k0, k1;  // key-vertex positions (k1 may exceed the key count: cyclic)
};

class CornerFinder {
 public:
  CornerFinder(const Polygon& s, const std::vector<int>& keys, double r_ins,
               const RoundnessParams& prm, int min_points, double tol)
      : tol_(tol), s_(s), inside_(s), keys_(keys), r_ins_(r_ins), prm_(prm), dist_(s), n_(static_cast<int>(s.size())),
        min_points_(std::max(min_points, prm.min_corner_points)) {}

  std::vector<Corner> find() {
    const int nk = static_cast<int>(keys_.size());
    std::vector<char> part(nk), convex(nk);
    for (int j = 0; j < nk; ++j) part[j] = corner_part(j);
    for (int j = 0; j < nk; ++j) {
      const Vec2 &a = key(j - 1), &b = key(j), &c = key(j + 1);
      convex[j] = cross(b - a, c - b) > 0;
    }
    // a run is a maximal cyclic sequence of corner-part segments joined at convex vertices
    // (segment j runs from key j to key j+1)
    std::vector<char> join(nk);  // join[j]: segments j-1 and j belong to one run
    for (int j = 0; j < nk; ++j) join[j] = part[j] && part[(j - 1 + nk) % nk] && convex[j];
    std::vector<Corner> corners;
    // an outline that one circle fits within tolerance is a disc: a single corner, R = 1
    Corner whole;
    if (accept(0, n_, whole)) return {whole};
    int start = -1;
    for (int j = 0; j < nk; ++j)
      if (part[j] && !join[j]) { start = j; break; }
    if (start < 0) {
      bool any = false;
      for (int j = 0; j < nk; ++j) any |= part[j];
      if (!any) {
        sharp_vertices(part, corners);
        merge(corners);
        return corners;
      }
      // the whole outline is one run: try a single circle, else open it at its flattest chord
      Corner c;
      if (accept(0, n_, c)) {
        corners.push_back(c);
        return corners;
      }
      int flat = 0;
      for (int j = 1; j < nk; ++j)
        if (radius_of(j) > radius_of(flat)) flat = j;
      process({flat + 1, flat + nk}, corners);
      return corners;
    }
    for (int j0 = start; j0 < start + nk;) {
      const int j = j0 % nk;
      if (!part[j] || (j0 != start && join[j])) { ++j0; continue; }
      int j1 = j0 + 1;
      while (j1 < start + nk && join[j1 % nk]) ++j1;
      process({j0, j1}, corners);
      j0 = j1;
    }
    sharp_vertices(part, corners);
    merge(corners);
    return corners;
  }

  // A corner sharper than the discretisation sees: one convex key vertex turning by at least
  // 20 degrees between two chords that are not corner parts. Fit the points around it.
  void sharp_vertices(const std::vector<char>& part, std::vector<Corner>& out) const {
    const int nk = static_cast<int>(keys_.size());
    const int half = std::max(min_points_, prm_.min_corner_points) / 2 + 1;
    for (int j = 0; j < nk; ++j) {
      if (part[j] || part[(j - 1 + nk) % nk]) continue;
      const Vec2 u = key(j) - key(j - 1), v = key(j + 1) - key(j);
      const double turn = std::atan2(cross(u, v), u.dot(v));
      if (turn < 20.0 * M_PI / 180.0) continue;
      const int c = idx(j) + n_;  // keep unrolled indices non-negative
      for (int w = half; w <= 4 * half; w += half) {
        Corner cn;
        if (accept(c - w, c + w + 1, cn)) {
          out.push_back(cn);
          break;
        }
      }
    }
  }

  // Neighbouring corners that one accepted circle fits together are one corner: noise can
  // split a long arc into short runs whose separate fits are unreliable.
  void merge(std::vector<Corner>& cs) const {
    std::sort(cs.begin(), cs.end(), [](const Corner& a, const Corner& b) { return a.first < b.first; });
    bool changed = true;
    while (changed && cs.size() > 1) {
      changed = false;
      for (size_t i = 0; i < cs.size() && cs.size() > 1; ++i) {
        const size_t k = (i + 1) % cs.size();
        const int a = cs[i].first;
        const int len = (cs[k].last - a + n_) % n_ + 1;
        if (len >= n_ || len <= 0) continue;
        Corner c;
        if (!accept(a, a + len, c)) continue;
        cs[i] = c;
        cs.erase(cs.begin() + static_cast<long>(k));
        if (k < i) --i;  // the wrapped pair: the first corner was removed
        changed = true;
      }
    }
  }

 private:
  double tol_;  // digitisation tolerance in standard units
  const Vec2& key(int j) const {
    const int nk = static_cast<int>(keys_.size());
    return s_[keys_[((j % nk) + nk) % nk]];
  }
  // index of key vertex j on the unrolled outline (monotone in j)
  int idx(int j) const {
    const int nk = static_cast<int>(keys_.size());
    const int wrap = (j >= 0) ? j / nk : -((-j + nk - 1) / nk);
    return keys_[j - wrap * nk] + wrap * n_;
  }
  // signed outward sagitta of segment j and its radius of curvature (circle through chord)
  double radius_of(int j) const {
    const int a = idx(j), b = idx(j + 1);
    const Vec2 &pa = s_[a % n_], &pb = s_[b % n_];
    const Vec2 ab = pb - pa;
    const double l = ab.norm();
    if (l == 0) return INFINITY;
    double best = 0;
    for (int i = a + 1; i < b; ++i) {
      const double dev = -cross(ab, s_[i % n_] - pa) / l;  // > 0 outward for positive polygons
      if (std::abs(dev) > std::abs(best)) best = dev;
    }
    if (!(best > 0)) return INFINITY;  // straight or concave
    return (0.25 * l * l + best * best) / (2 * best);
  }
  bool corner_part(int j) const { return radius_of(j) <= prm_.flat_factor * r_ins_; }

  // fit a circle to outline points [a, b) (unrolled indices) and apply the acceptance rules
  // (`fit`, when given, receives the fitted circle whether or not it is accepted)
  bool accept(int a, int b, Corner& out, Circle* fit = nullptr) const {
    if (b - a < min_points_) return false;
    Polygon pts;
    pts.reserve(b - a);
    for (int i = a; i < b; ++i) pts.push_back(s_[i % n_]);
    const Circle c = fit_circle(pts);
    if (fit) *fit = c;
    if (!std::isfinite(c.r) || !inside_(c.c)) return false;
    // a corner is sharper than the inscribed circle (up to the fit tolerance, for discs)
    if (c.r > (1 + prm_.fit_tolerance) * r_ins_) return false;
    // inside the grain, up to the factor and the digitisation tolerance
    if (dist_(c.c) < prm_.inside_factor * c.r - tol_) return false;
    // every fitted point close to the circle
    const double tol = prm_.fit_tolerance * c.r + tol_;
    for (const Vec2& q : pts)
      if (std::abs((q - c.c).norm() - c.r) > tol) return false;
    // ...and not all within the noise band of a straight line: that is a flat, not a corner
    double sag = 0;
    for (const Vec2& q : pts) sag = std::max(sag, dist_point_line(q, pts.front(), pts.back()));
    if (sag <= tol_) return false;
    // the fitted arc must turn the way the outline does (centre on the inner side)
    const Vec2 mid = s_[((a + b) / 2) % n_];
    const Vec2 tan = s_[((a + b) / 2 + 1) % n_] - s_[((a + b) / 2 - 1 + n_) % n_];
    if (cross(tan, c.c - mid) <= 0) return false;
    out.circle = {c.c, std::min(c.r, r_ins_)};
    out.first = a % n_;
    out.last = (b - 1) % n_;
    return true;
  }

  // a run of segments [k0, k1): fit, else split at its middle key vertex, else trim the ends
  void process(Run run, std::vector<Corner>& out) const {
    int a = idx(run.k0), b = idx(run.k1) + 1;
    Corner c;
    Circle f{Vec2::Zero(), NAN};
    if (accept(a, b, c, &f)) {
      out.push_back(c);
      return;
    }
    if (run.k1 - run.k0 >= 2) {
      const int mid = (run.k0 + run.k1) / 2;
      process({run.k0, mid}, out);
      process({mid, run.k1}, out);
      return;
    }
    // peel the end point farther from the current fit until the fit is accepted (each
    // rejected fit is reused to choose the next end to peel)
    while (b - a - 1 >= min_points_) {
      if (!std::isfinite(f.r)) return;
      const double ea = std::abs((s_[a % n_] - f.c).norm() - f.r);
      const double eb = std::abs((s_[(b - 1) % n_] - f.c).norm() - f.r);
      (ea > eb) ? ++a : --b;
      if (accept(a, b, c, &f)) {
        out.push_back(c);
        return;
      }
    }
  }

  const Polygon& s_;
  InsideTest inside_;
  const std::vector<int>& keys_;
  double r_ins_;
  const RoundnessParams& prm_;
  BoundaryDistance dist_;
  int n_;
  int min_points_;
};

// Corners as peaks of the curvature k = r_ins·κ measured over a coarse window (pixel noise and
// surface roughness are averaged out, so which corners exist does not hinge on single pixels),
// with circles fitted on the finely smoothed outline (so their radii keep the detail).
class CurvatureCorners {
 public:
  // `scale`: standard units per input pixel
  // `noise_px`: the outline's segmentation noise level (input pixels)
  CurvatureCorners(const Polygon& s, double r_ins, const RoundnessParams& prm, double scale, double noise_px)
      : s_(s), inside_(s), dist_(s), r_ins_(r_ins), prm_(prm),
        tol_((prm.pixel_tolerance + prm.noise_tolerance * noise_px) * scale),
        fit_tol_((prm.pixel_tolerance + prm.noise_fit_tolerance * noise_px) * scale),
        scale_(scale), n_(static_cast<int>(s.size())), merge_factor_(prm.noise_arc_merge * smoothstep(noise_px / prm.noise_merge_floor_px - 1)) {
    // an outline that one circle fits within tolerance is a disc: a single corner, R = 1. Such
    // an outline lies inside the circle grown by the tolerance, which bounds its area: a grain
    // with more area cannot pass, and the whole-outline fit is skipped
    const double r_max = (1 + prm_.fit_tolerance) * r_ins_ + tol_, e_max = prm_.fit_tolerance * r_max + tol_;
    if (std::abs(signed_area(s_)) > M_PI * (r_max + e_max) * (r_max + e_max)) return;
    const Circle disc = fit_circle(s_);
    // every point within tolerance, or (a noisy outline, whose worst points are outliers) the
    // rms residual within 0.4 of the relative tolerance, half the pixel allowance and twice the
    // noise level (1 px noise at 4 px correlation reads 0.26 and leaves 1 px rms on a disc)
    if (std::isfinite(disc.r) && disc.r <= (1 + prm_.fit_tolerance) * r_ins_ + tol_ &&
        (worst_residual(disc, 0, n_) <= prm_.fit_tolerance * disc.r + tol_ ||
         (noise_px > 0 && rms_residual(disc) <= 0.4 * prm_.fit_tolerance * disc.r +
                                                 (0.5 * prm_.pixel_tolerance + 2 * noise_px) * scale))) {
      disc_.circle = {disc.c, std::min(disc.r, r_ins_)};
      disc_.first = 0;
      disc_.last = n_ - 1;
      is_disc_ = true;
    }
  }

  // the corners on the curvature k (r_ins·κ at each outline point; it may come from another
  // smoothing of the same resampled outline: the points correspond one to one)
  std::vector<Corner> find(const std::vector<double>& k) {
    if (is_disc_) return {disc_};
    k_ = &k;
    std::vector<Corner> out;
    if (*std::min_element(k.begin(), k.end()) > 1.0) return out;  // no flatter point to start at
    // runs of corner points (k > 1) that only a shallow dip (to no lower than 1 - hysteresis)
    // separates are taken as one run, which split() then cuts only where the dip is deep
    // relative to its peaks: curvature noise on an arc near Wadell's threshold does not cut it
    const double low = 1.0 - prm_.run_hysteresis;
    const int off = static_cast<int>(std::min_element(k.begin(), k.end()) - k.begin());
    for (int i = 1; i < n_;) {  // start after the flattest point, so no run wraps
      if (!(at(i + off) > low)) { ++i; continue; }
      int j = i;
      while (j < n_ && at(j + off) > low) ++j;
      int a = i, b = j;
      while (a < b && !(at(a + off) > 1.0)) ++a;
      while (b > a && !(at(b - 1 + off) > 1.0)) --b;
      if (b > a) split(a + off, b + off, out);
      i = j;
    }
    merge_coincident(out);
    merge_refit(out);
    wedge_all(out);
    return out;
  }

 private:
  double at(int i) const { return (*k_)[((i % n_) + n_) % n_]; }
  const Vec2& pt(int i) const { return s_[((i % n_) + n_) % n_]; }
  double rms_residual(const Circle& c) const {
    double sum = 0;
    for (int i = 0; i < n_; ++i) {
      const double e = (pt(i) - c.c).norm() - c.r;
      sum += e * e;
    }
    return std::sqrt(sum / n_);
  }
  double worst_residual(const Circle& c, int lo, int hi) const {
    double worst = 0;
    for (int i = lo; i < hi; ++i) worst = std::max(worst, std::abs((pt(i) - c.c).norm() - c.r));
    return worst;
  }

  // a run [a, b) (unrolled indices): split at its deepest interior dip, relative to the lower of
  // the peaks either side, while that dip is below corner_split
  void split(int a, int b, std::vector<Corner>& out) const {
    const int m = prm_.min_corner_points;
    if (b - a > 2) {
      // peak of [a, j) and of (j, b) for every j, by prefix and suffix maxima
      std::vector<double> left(b - a), right(b - a);
      for (int j = 0; j < b - a; ++j) left[j] = std::max(j ? left[j - 1] : -INFINITY, at(a + j));
      for (int j = b - a - 1; j >= 0; --j) right[j] = std::max(j + 1 < b - a ? right[j + 1] : -INFINITY, at(a + j));
      int best = -1;
      double best_ratio = prm_.corner_split;
      for (int j = 1; j + 1 < b - a; ++j) {
        const double v = at(a + j);
        if (v > at(a + j - 1) || v > at(a + j + 1)) continue;
        const double ratio = v / std::min(left[j - 1], right[j + 1]);
        if (ratio < best_ratio) best_ratio = ratio, best = j;
      }
      if (best > 0) {
        split(a, a + best, out);
        split(a + best, b, out);
        return;
      }
    }
    int p = a;
    for (int i = a; i < b; ++i)
      if (at(i) > at(p)) p = i;
    const double peak = at(p);
    const double w = prm_.corner_softness > 0 ? smoothstep((peak - 1.0) / prm_.corner_softness) : 1.0;
    if (!(w > 0)) return;
    // the fitted points: those of the run where the curvature is above corner_level of its
    // peak (and above the inscribed circle's)
    const double level = std::max(1.0, prm_.corner_level * peak);
    int lo = a, hi = b;
    while (lo < hi && at(lo) < level) ++lo;
    while (hi > lo && at(hi - 1) < level) --hi;
    if (hi - lo < m) {  // too few points: the smallest window around the peak
      lo = p - m / 2;
      hi = lo + m;
    }
    Corner c;
    if (fit(lo, hi, w, c)) out.push_back(c);
  }

  // Neighbouring corners whose circles nearly coincide (centres within half the smaller radius,
  // radii within 20 %, arcs at most corner_merge_gap radii apart) are one corner that a dip in
  // the curvature cut in two: counted twice, it would weigh double in the mean. They become one corner: the mean of the two circles
  // weighted by their arcs' lengths (a circle refitted over both arcs would take in the flatter
  // stretch between them), over both arcs, with the larger of the two weights.
  void merge_coincident(std::vector<Corner>& cs) const {
    if (prm_.corner_merge_gap < 0) return;
    auto same = [this](const Corner& a, const Corner& b) {
      const double lo = std::min(a.circle.r, b.circle.r), hi = std::max(a.circle.r, b.circle.r);
      const double gap = (b.first - a.last + n_) % n_ - 1.0;  // outline points between the arcs
      return lo >= 0.8 * hi && (a.circle.c - b.circle.c).norm() <= 0.5 * lo && gap * prm_.spacing <= prm_.corner_merge_gap * lo;
    };
    auto arc = [this](const Corner& c) { return static_cast<double>((c.last - c.first + n_) % n_ + 1); };
    for (size_t i = 0; cs.size() > 1 && i < cs.size();) {
      const size_t k = (i + 1) % cs.size();
      if (!same(cs[i], cs[k])) { ++i; continue; }
      const double wa = arc(cs[i]), wb = arc(cs[k]);
      Corner m = cs[i];
      m.circle.c = (wa * cs[i].circle.c + wb * cs[k].circle.c) / (wa + wb);
      m.circle.r = std::min((wa * cs[i].circle.r + wb * cs[k].circle.r) / (wa + wb),
                            (dist_(m.circle.c) + tol_) / prm_.inside_factor);
      m.last = cs[k].last;
      m.weight = std::max(cs[i].weight, cs[k].weight);
      cs[i] = m;
      cs.erase(cs.begin() + static_cast<long>(k));
      if (k < i) --i;        // the wrapped pair: the first corner was removed
      if (i > 0) --i;        // the merged corner may now coincide with the one before it
    }
  }

  // a line through pts: point, unit direction (principal axis, oriented along the order of
  // the points) and rms normal residual
  static void line_fit(const Polygon& pts, Vec2& p0, Vec2& t, double& rms) {
    Vec2 m{0, 0};
    for (const Vec2& q : pts) m += q;
    m /= static_cast<double>(pts.size());
    double sxx = 0, sxy = 0, syy = 0;
    for (const Vec2& q : pts) {
      const Vec2 d = q - m;
      sxx += d.x() * d.x(), sxy += d.x() * d.y(), syy += d.y() * d.y();
    }
    const double ang = 0.5 * std::atan2(2 * sxy, sxx - syy);
    t = {std::cos(ang), std::sin(ang)};
    if (t.dot(pts.back() - pts.front()) < 0) t = -t;
    double e = 0;
    for (const Vec2& q : pts) e += std::pow(cross(t, q - m), 2);
    rms = std::sqrt(e / pts.size());
    p0 = m;
  }

  // Gentle corners found on a noise-widened curvature window are fitted over part of their
  // flats, which biases their radii up. Refit each corner as a rounded wedge: the two flank
  // lines fitted to the whole outline between its arc and its neighbours' arcs, the circle
  // tangent to both, its radius the least-squares fit (golden section over 0.02..2 times the
  // circle's) of the rounded wedge to the arc and up to one radius of each flank. Only where
  // both flanks are at least corner_wedge_flank radii long and straight (rms about their line)
  // within corner_wedge_straight times the fit allowance, and the wedge turns by 15..165
  // degrees. A gentle corner's radius moves its outline little, so single radii scatter
  // (several px at 200 px under 1 px noise: the information floor), but without the bias; the
  // corner keeps its weight.
  void wedge_all(std::vector<Corner>& cs) const {
    if (!(prm_.corner_wedge_flank > 0) || cs.size() < 2) return;
    const int nc = static_cast<int>(cs.size());
    // flank j: the outline between corner j's last point and corner j+1's first
    std::vector<Vec2> fp(nc), ft(nc);
    std::vector<int> ok(nc, 0);
    for (int j = 0; j < nc; ++j) {
      const Corner &a = cs[j], &b = cs[(j + 1) % nc];
      const int len = (b.first - a.last + n_) % n_ - 1;
      const double rmin = std::min(a.circle.r, b.circle.r);
      if (len * prm_.spacing < std::max(prm_.min_corner_points * prm_.spacing, prm_.corner_wedge_flank * rmin)) continue;
      Polygon pts;
      for (int i = 1; i <= len; ++i) pts.push_back(pt(a.last + i));
      double e;
      line_fit(pts, fp[j], ft[j], e);
      const double allow = prm_.corner_wedge_straight * (prm_.fit_tolerance * rmin + fit_tol_);
      ok[j] = e <= allow;
    }
    std::vector<Circle> nw(nc);
    for (int j = 0; j < nc; ++j) {
      nw[j] = cs[j].circle;
      const int jp = (j + nc - 1) % nc;
      if (!ok[j] || !ok[jp]) continue;
      const Vec2 &pa = fp[jp], &ta = ft[jp], &pb = fp[j], &tb = ft[j];
      const double turn = std::atan2(cross(ta, tb), ta.dot(tb));
      if (!(turn > 15 * M_PI / 180 && turn < 165 * M_PI / 180)) continue;
      const double den = cross(ta, tb);
      const Vec2 V = pa + (cross(pb - pa, tb) / den) * ta;
      Vec2 bis = tb - ta;
      bis /= bis.norm();
      const double sh = std::sin(0.5 * (M_PI - turn));
      const Corner& c = cs[j];
      const int arc = (c.last - c.first + n_) % n_ + 1;
      const int m = static_cast<int>(std::lround(c.circle.r / prm_.spacing));  // points in one radius
      const int before = std::min(m, (c.first - cs[jp].last + n_) % n_ - 1);
      const int after = std::min(m, (cs[(j + 1) % nc].first - c.last + n_) % n_ - 1);
      Polygon all;
      for (int i = -before; i < arc + after; ++i) all.push_back(pt(c.first + i));
      auto cost = [&](double r) {
        const Vec2 C = V + bis * (r / sh);
        const double ua = ta.dot(C - pa), ub = tb.dot(C - pb);
        double e = 0;
        for (const Vec2& q : all) {
          double d;
          if (ta.dot(q - pa) < ua) d = cross(ta, q - pa);
          else if (tb.dot(q - pb) > ub) d = cross(tb, q - pb);
          else d = (q - C).norm() - r;
          e += d * d;
        }
        return e;
      };
      double lo = 0.02 * c.circle.r, hi = 2.0 * c.circle.r;
      const double g = 0.5 * (std::sqrt(5.0) - 1);
      double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1 = cost(x1), f2 = cost(x2);
      for (int it = 0; it < 24; ++it) {  // the bracket shrinks to 1e-5 of itself: < 0.001 px
        if (f1 < f2) hi = x2, x2 = x1, f2 = f1, x1 = hi - g * (hi - lo), f1 = cost(x1);
        else lo = x1, x1 = x2, f1 = f2, x2 = lo + g * (hi - lo), f2 = cost(x2);
      }
      const double r = 0.5 * (lo + hi);
      const Vec2 C = V + bis * (r / sh);
      if (!inside_(C)) continue;
      nw[j] = {C, std::min({r, r_ins_, (dist_(C) + tol_) / prm_.inside_factor})};
    }
    for (int j = 0; j < nc; ++j) cs[j].circle = nw[j];
  }

  // Neighbouring corners (arcs at most the smaller radius apart) that one circle fits over
  // both arcs and the gap, with an rms residual within noise_arc_merge (ramped in over the
  // noise level) times the fit allowance, are one arc that curvature noise cut: replaced by
  // that circle, with the larger weight.
  void merge_refit(std::vector<Corner>& cs) const {
    if (!(merge_factor_ > 0)) return;
    for (size_t i = 0; cs.size() > 1 && i < cs.size();) {
      const size_t k = (i + 1) % cs.size();
      const Corner &a = cs[i], &b = cs[k];
      const double lo_r = std::min(a.circle.r, b.circle.r);
      const int gap = (b.first - a.last + n_) % n_ - 1;
      const int len = (b.last - a.first + n_) % n_ + 1;
      if (gap * prm_.spacing > lo_r || len >= n_ / 2) { ++i; continue; }
      Polygon pts;
      pts.reserve(len);
      for (int j = 0; j < len; ++j) pts.push_back(pt(a.first + j));
      const Circle c = fit_circle(pts);
      bool ok = std::isfinite(c.r) && inside_(c.c);
      if (ok) {
        double sum = 0;
        for (const Vec2& q : pts) sum += std::pow((q - c.c).norm() - c.r, 2);
        ok = std::sqrt(sum / len) <= merge_factor_ * (prm_.fit_tolerance * c.r + fit_tol_);
        const int mid = a.first + len / 2;
        ok = ok && cross(pt(mid + 1) - pt(mid - 1), c.c - pt(mid)) > 0;
      }
      if (!ok) { ++i; continue; }
      Corner m = a;
      m.circle = {c.c, std::min({c.r, r_ins_, (dist_(c.c) + tol_) / prm_.inside_factor})};
      m.last = b.last;
      m.weight = std::max(a.weight, b.weight);
      cs[i] = m;
      cs.erase(cs.begin() + static_cast<long>(k));
      if (k < i) --i;
      if (i > 0) --i;
    }
  }

  static double smoothstep(double x) {
    x = std::min(1.0, std::max(0.0, x));
    return x * x * (3 - 2 * x);
  }

  // fit a circle to the outline points [lo, hi); while some point lies off the circle by more
  // than the fit tolerance, peel the end point farther from it and refit (a sharp corner's
  // coarse peak is wider than its arc). The radius is capped by r_ins and by the clearance of
  // the centre (over inside_factor): a circle that would poke out shrinks, it does not vanish.
  bool fit(int lo, int hi, double w, Corner& out) const {
    auto points = [&](int a, int b) {
      Polygon pts;
      pts.reserve(b - a);
      for (int i = a; i < b; ++i) pts.push_back(pt(i));
      return pts;
    };
    Circle c = fit_circle(points(lo, hi));
    while (hi - lo > prm_.min_corner_points && std::isfinite(c.r) &&
           worst_residual(c, lo, hi) > prm_.fit_tolerance * c.r + fit_tol_) {
      const double ea = std::abs((pt(lo) - c.c).norm() - c.r), eb = std::abs((pt(hi - 1) - c.c).norm() - c.r);
      // one point at a time, but on a run of more than 128 points (a tiny grain, whose pixel
      // floors on the windows span most of its outline) 1/128 of it, so the peel costs
      // O(n log n) fits instead of O(n^2)
      const int step = std::min(1 + (hi - lo) / 128, hi - lo - prm_.min_corner_points);
      (ea > eb) ? lo += step : hi -= step;
      c = refine_circle(points(lo, hi), c);  // fewer points: start from the last fit
    }
    if (!std::isfinite(c.r) || !inside_(c.c)) return false;
    // the fitted arc must turn the way the outline does (centre on the inner side)
    const int mid = (lo + hi) / 2;
    if (cross(pt(mid + 1) - pt(mid - 1), c.c - pt(mid)) <= 0) return false;
    const double r = std::min({c.r, r_ins_, (dist_(c.c) + tol_) / prm_.inside_factor});
    if (!(r > 0)) return false;
    out.circle = {c.c, r};
    out.first = ((lo % n_) + n_) % n_;
    out.last = (((hi - 1) % n_) + n_) % n_;
    out.weight = prm_.resolved_radius_px > 0 ? w * smoothstep(r / scale_ / prm_.resolved_radius_px) : w;
    return out.weight > 0;
  }

  const Polygon& s_;
  InsideTest inside_;
  BoundaryDistance dist_;
  double r_ins_;
  const RoundnessParams& prm_;
  double tol_;      // digitisation and noise allowance of the disc test and the clearance
  double fit_tol_;  // ... and of the corner fits
  double scale_;
  int n_;
  double merge_factor_;  // noise_arc_merge, ramped in over the noise level
  const std::vector<double>* k_ = nullptr;
  Corner disc_;
  bool is_disc_ = false;
};

// The mean of the finite values in Rs (NaN when there is none) and, in `pick`, the index of the
// value nearest it: `pick` as given unless another is strictly nearer. R averaged over phases
// keeps the corners of the phase whose R is nearest the mean.
double mean_and_nearest(const std::vector<double>& Rs, size_t& pick) {
  double sum = 0;
  int n = 0;
  for (double r : Rs)
    if (std::isfinite(r)) sum += r, ++n;
  const double mean = n ? sum / n : NAN;
  for (size_t k = 0; k < Rs.size(); ++k)
    if (std::isfinite(Rs[k]) && (!std::isfinite(Rs[pick]) || std::abs(Rs[k] - mean) < std::abs(Rs[pick] - mean)))
      pick = k;
  return mean;
}

// Zheng & Hryciw's corners: discretisation into chords, runs of convex vertices, fits accepted
// or split or trimmed; R averaged over `phases` discretisation start points
std::vector<Corner> chord_corners(const Polygon& s, double r_ins, const RoundnessParams& prm, int window,
                                  double tol, double scale, double& R, std::vector<int>& keys) {
  // Douglas–Peucker depends on where it starts; averaging R over `phases` evenly spaced start
  // points removes most of that arbitrariness (the corners shown are those of the phase whose
  // R is nearest the mean)
  struct Phase {
    std::vector<int> keys;
    std::vector<Corner> corners;
  };
  std::vector<Phase> ph(prm.phases);
  const int n_s = static_cast<int>(s.size());
  std::vector<double> Rs(prm.phases, NAN);
  for (int k = 0; k < prm.phases; ++k) {
    const int off = static_cast<int>(static_cast<long>(k) * n_s / prm.phases);
    Polygon sk(s.size());
    for (int i = 0; i < n_s; ++i) sk[i] = s[(i + off) % n_s];
    Phase& P = ph[k];
    P.keys = discretise_closed(sk, tol);
    P.corners = CornerFinder(sk, P.keys, r_ins, prm, window / 2, prm.pixel_tolerance * scale).find();
    if (P.corners.empty())  // corners sharper than the smoothing window: fit them anyway
      P.corners = CornerFinder(sk, P.keys, r_ins, prm, 0, prm.pixel_tolerance * scale).find();
    double sum = 0;
    for (Corner& c : P.corners) {
      sum += c.circle.r;
      c.first = (c.first + off) % n_s;  // back to indices of s
      c.last = (c.last + off) % n_s;
    }
    for (int& i : P.keys) i = (i + off) % n_s;
    std::sort(P.keys.begin(), P.keys.end());
    if (!P.corners.empty()) Rs[k] = sum / P.corners.size() / r_ins;
  }
  size_t pick = 0;
  R = mean_and_nearest(Rs, pick);
  keys = std::move(ph[pick].keys);
  return std::move(ph[pick].corners);
}

// Segmentation noise of an outline resampled at unit spacing (standard units; `scale` standard
// units per input pixel), in input pixels: the robust spread (1.4826 × median absolute value)
// of its normal residuals about a local quadratic fit over `window_px` pixels, less the
// spread `floor_px` a clean pixel staircase has at any orientation. Corners sharper than the
// window leave large residuals on a few points, which the median ignores.
double estimate_noise_px(const Polygon& r, double scale, double window_px, double floor_px) {
  const int n = static_cast<int>(r.size());
  // at most an eighth of the perimeter: on a small grain a longer window spans its corners
  const int q = std::max(5, static_cast<int>(std::lround(std::min(window_px * scale, n / 8.0))));
  if (n < 2 * q) return 0;
  // the pixel staircase (a period of a few pixels) is smoothed away first, so that what is
  // measured is the boundary's own wander, whatever the orientation
  const Polygon light = loess_closed(r, 0, std::max(5, static_cast<int>(std::lround(6 * scale))));
  const Polygon f = loess_closed(r, 0, q);
  std::vector<double> res(n);
  for (int i = 0; i < n; ++i) {
    const Vec2 t = f[(i + 1) % n] - f[(i - 1 + n) % n];
    const double l = t.norm();
    res[i] = l > 0 ? std::abs(cross(t, light[i] - f[i])) / l : 0.0;
  }
  std::nth_element(res.begin(), res.begin() + n / 2, res.end());
  return std::max(0.0, 1.4826 * res[n / 2] / scale - floor_px);
}

}  // namespace

Measurement measure(const Polygon& outline, const RoundnessParams& prm_in, MedialAxis* axis) {
  prm_in.check();
  RoundnessParams prm = prm_in;
  const Polygon p = validate_polygon(outline);
  Measurement m;
  const Moments mo = moments(p);
  m.area = mo.area;
  m.centroid = mo.centroid;
  m.perimeter = perimeter(p);
  m.d = 2 * std::sqrt(m.area / M_PI);
  // The roundness steps resample the outline at 1/std_diameter of d, so their cost grows with
  // perimeter / d. A circle has pi, a 1000:1 needle about 56, a 10,000:1 sliver 180; beyond
  // kMaxPerimeterRatio the outline is a sliver or a tangle, not a grain, and would take minutes
  // and gigabytes.
  constexpr double kMaxPerimeterRatio = 200;
  if (!(m.perimeter <= kMaxPerimeterRatio * m.d)) {
    std::ostringstream msg;
    msg << "outline perimeter is " << m.perimeter / m.d << " times its equal-area diameter (more than "
        << kMaxPerimeterRatio << "): a sliver or a tangle, not a grain outline";
    throw InputError(msg.str());
  }

  // bounding shapes and sphericities
  const Polygon hull = convex_hull(p);
  m.box = min_area_rect(hull);
  m.mec = min_enclosing_circle(hull);
  if (axis) {
    *axis = medial_axis(p, true);
    m.mic = axis->mic;
  } else {
    m.mic = max_inscribed_circle(p);
  }
  {
    Eigen::Matrix2d cov;
    cov << mo.iyy, mo.ixy, mo.ixy, mo.ixx;  // [[∫x², ∫xy], [∫xy, ∫y²]]
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const double l1 = std::max(es.eigenvalues()[1], 0.0), l2 = std::max(es.eigenvalues()[0], 0.0);
    m.ellipse_major = 4 * std::sqrt(l1 / m.area);  // full axes: ∫x²/A = a²/4 for an ellipse
    m.ellipse_minor = 4 * std::sqrt(l2 / m.area);
    const Eigen::Vector2d v = es.eigenvectors().col(1);
    m.ellipse_angle = std::atan2(v.y(), v.x());
    if (m.ellipse_angle > M_PI / 2) m.ellipse_angle -= M_PI;
    if (m.ellipse_angle <= -M_PI / 2) m.ellipse_angle += M_PI;
    m.S_ellipse = l1 > 0 ? std::sqrt(l2 / l1) : 1.0;
  }
  m.S_box = m.box.length > 0 ? m.box.width / m.box.length : 1.0;
  m.S_area = m.area / (M_PI * m.mec.r * m.mec.r);
  m.S_diameter = m.d / (2 * m.mec.r);
  m.S_circle_ratio = m.mic.r / m.mec.r;

  // roundness on the outline standardised to d = std_diameter
  m.scale = prm.std_diameter / m.d;
  Polygon q(p.size());
  for (size_t i = 0; i < p.size(); ++i) q[i] = (p[i] - m.centroid) * m.scale;
  const int n = std::max(64, static_cast<int>(std::lround(perimeter(q) / prm.spacing)));
  const Polygon resampled = resample_uniform(q, n);
  // segmentation noise: estimated (or given), then the tolerances and windows grow with it
  m.noise_px = prm.noise_px >= 0 ? prm.noise_px
                                 : estimate_noise_px(resampled, m.scale / prm.spacing, prm.noise_est_window_px,
                                                     prm.noise_floor_px);
  if (m.noise_px > 0) {
    prm.curvature_window_px *= 1 + prm.noise_window * std::max(0.0, m.noise_px - prm.noise_window_floor_px);
  }
  const int min_win = static_cast<int>(std::lround(prm.min_window_px * m.scale / prm.spacing));
  const Polygon s = loess_closed(resampled, prm.loess_span, min_win);
  // a corner narrower than half the smoothing window is an artefact of the smoothing
  const int window = std::max(static_cast<int>(std::lround(prm.loess_span * n)), min_win);
  const double r_ins = m.mic.r * m.scale;
  const double tol = std::max(prm.max_dev, prm.max_dev_px * m.scale);
  std::vector<Corner> corners;
  if (prm.corner_method == "curvature") {
    // R averaged over a grid of window_phases curvature windows (spread evenly over
    // 1 +- window_spread of the nominal one) by smoothing_phases fit smoothings (LOESS windows
    // over 1 +- smoothing_spread). Each curvature window decides anew which corners pass, split
    // or fade (on the nominal smoothing, shared by all fit smoothings); each fit smoothing
    // decides anew the arc a circle is fitted to and where peeling stops. So the mean does not
    // hang on one scale's yes/no decisions. The corners kept are those of the pair whose R is
    // nearest the mean (the middle pair unless another is strictly nearer).
    const int nl = prm.smoothing_phases, np = prm.window_phases;
    auto spread = [](int k, int count, double width) {
      return count > 1 ? 1 + width * (2.0 * k / (count - 1) - 1) : 1.0;
    };
    std::vector<std::vector<Corner>> sets(static_cast<size_t>(nl) * np);
    std::vector<double> Rs(sets.size(), NAN);
    std::vector<std::vector<double>> curv(np);  // r_ins * curvature, per window
    for (int l = 0; l < nl; ++l) {
      const double fl = spread(l, nl, prm.smoothing_spread);
      const bool nominal = 2 * l == nl - 1;  // the middle of an odd count: fl is exactly 1
      const Polygon sl = nominal ? Polygon() :
          loess_closed(resampled, prm.loess_span * fl,
                       static_cast<int>(std::lround(fl * prm.min_window_px * m.scale / prm.spacing)));
      CurvatureCorners finder(nominal ? s : sl, r_ins, prm, m.scale, m.noise_px);
      for (int k = 0; k < np; ++k) {
        const double f = spread(k, np, prm.window_spread);
        const int half = std::max(static_cast<int>(std::lround(0.5 * f * prm.curvature_window / prm.spacing)),
                                  static_cast<int>(std::lround(0.5 * f * prm.curvature_window_px * m.scale / prm.spacing)));
        const size_t at = static_cast<size_t>(l) * np + k;
        if (l == 0) {
          curv[k] = curvature_closed(s, std::max(half, 1));
          for (double& v : curv[k]) v *= r_ins;
        }
        sets[at] = finder.find(curv[k]);
        double sw = 0, swr = 0;
        for (const Corner& c : sets[at]) sw += c.weight, swr += c.weight * c.circle.r;
        if (sw > 0) Rs[at] = swr / sw / r_ins;
      }
    }
    size_t pick = static_cast<size_t>(nl / 2) * np + np / 2;
    m.R = mean_and_nearest(Rs, pick);
    corners = std::move(sets[pick]);
  } else {
    corners = chord_corners(s, r_ins, prm, window, tol, m.scale, m.R, m.key_points);
  }
  std::sort(corners.begin(), corners.end(),
            [](const Corner& a, const Corner& b) { return a.first < b.first; });
  for (Corner& c : corners) {
    c.circle.c = c.circle.c / m.scale + m.centroid;
    c.circle.r /= m.scale;
  }
  m.corners = std::move(corners);
  m.smoothed.resize(s.size());
  for (size_t i = 0; i < s.size(); ++i) m.smoothed[i] = s[i] / m.scale + m.centroid;
  // Krumbein–Sloss on the smoothed outline, whose extents are free of the pixel staircase,
  // with near-tied rectangles averaged
  m.S = prm.sphericity_ties == "angle" ? tie_averaged_sphericity(convex_hull(m.smoothed), prm.sphericity_tie_px)
                                       : candidate_sphericity(convex_hull(m.smoothed), prm.sphericity_tie_px);
  m.S_perimeter = M_PI * m.d / perimeter(m.smoothed);
  return m;
}

BatchResult measure_batch(const std::vector<Polygon>& outlines, const RoundnessParams& prm,
                          int threads) {
  prm.check();
  const int nt = resolve_threads(threads, "measure");
  (void)nt;
  const long n = static_cast<long>(outlines.size());
  BatchResult out;
  out.results.resize(n);
  out.errors.resize(n);
#ifdef CLUMPCORE_OPENMP
#pragma omp parallel for schedule(dynamic, 1) num_threads(nt)
#endif
  for (long i = 0; i < n; ++i) {
    try {
      out.results[i] = measure(outlines[i], prm);
    } catch (const std::exception& e) {
      out.errors[i] = e.what();
    }
  }
  return out;
}

}  // namespace clumpcore
