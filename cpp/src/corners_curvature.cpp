// The curvature corner finder: corners as peaks of r_ins·κ over a coarse window, circles fitted
// on the finely smoothed outline, peeled back where they leave it.
#include "corners.hpp"

#include <algorithm>
#include <cmath>

namespace clumpcore {

namespace {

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
      c = detail::refine_circle(points(lo, hi), c);  // fewer points: start from the last fit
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

}  // namespace

namespace detail {

std::vector<std::vector<Corner>> curvature_corners(const Polygon& s, double r_ins, const RoundnessParams& prm,
                                                   double scale, double noise_px,
                                                   const std::vector<std::vector<double>>& curvatures) {
  CurvatureCorners finder(s, r_ins, prm, scale, noise_px);
  std::vector<std::vector<Corner>> out;
  out.reserve(curvatures.size());
  for (const std::vector<double>& k : curvatures) out.push_back(finder.find(k));
  return out;
}

}  // namespace detail
}  // namespace clumpcore
