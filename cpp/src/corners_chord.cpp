// Zheng & Hryciw's corner finder: the smoothed outline discretised into chords (Douglas–Peucker),
// runs of convex vertices whose circle fits are accepted, split or trimmed.
#include "corners.hpp"

#include <algorithm>
#include <cmath>

namespace clumpcore {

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

}  // namespace

namespace detail {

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

}  // namespace detail
}  // namespace clumpcore
