// Outline fitting for roundness: LOESS smoothing of a closed outline, its curvature, its
// discretisation into chords, and least-squares circle fits.
#include "corners.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace clumpcore {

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

namespace detail {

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

}  // namespace detail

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
  return detail::refine_circle(pts, {c + mean, std::sqrt(r2)});
}

}  // namespace clumpcore
