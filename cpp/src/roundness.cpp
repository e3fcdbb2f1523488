// Roundness and sphericity of one outline (measure) and of many on all cores (measure_batch):
// the bounding shapes, the noise estimate, the standardised outline and the corner finders.
#include "corners.hpp"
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

namespace detail {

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

}  // namespace detail

namespace {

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
  // The roundness steps resample the outline at 1/std_diameter of d, so their cost grows faster
  // than perimeter / d (a jagged 1000-px outline: 4.6 s at 24, 138 s at 60). A circle has pi, an
  // S = 0.2 ellipse 5.3, a 300:1 needle about 30; beyond kMaxPerimeterRatio the outline is a
  // sliver, a tangle or jagged far below its own scale, not a grain, and would take minutes.
  constexpr double kMaxPerimeterRatio = 40;
  if (!(m.perimeter <= kMaxPerimeterRatio * m.d)) {
    std::ostringstream msg;
    msg << "outline perimeter is " << m.perimeter / m.d << " times its equal-area diameter (more than "
        << kMaxPerimeterRatio << "): a sliver, a tangle or an outline jagged far below its scale, not a "
        << "grain outline (simplify it, e.g. cv2.approxPolyDP, or measure it from a raster)";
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
    std::vector<std::vector<double>> curv(np);  // r_ins * curvature, per window (of the nominal smoothing)
    for (int k = 0; k < np; ++k) {
      const double f = spread(k, np, prm.window_spread);
      const int half = std::max(static_cast<int>(std::lround(0.5 * f * prm.curvature_window / prm.spacing)),
                                static_cast<int>(std::lround(0.5 * f * prm.curvature_window_px * m.scale / prm.spacing)));
      curv[k] = curvature_closed(s, std::max(half, 1));
      for (double& v : curv[k]) v *= r_ins;
    }
    for (int l = 0; l < nl; ++l) {
      const double fl = spread(l, nl, prm.smoothing_spread);
      const bool nominal = 2 * l == nl - 1;  // the middle of an odd count: fl is exactly 1
      const Polygon sl = nominal ? Polygon() :
          loess_closed(resampled, prm.loess_span * fl,
                       static_cast<int>(std::lround(fl * prm.min_window_px * m.scale / prm.spacing)));
      std::vector<std::vector<Corner>> found = detail::curvature_corners(nominal ? s : sl, r_ins, prm, m.scale,
                                                                         m.noise_px, curv);
      for (int k = 0; k < np; ++k) {
        const size_t at = static_cast<size_t>(l) * np + k;
        sets[at] = std::move(found[k]);
        double sw = 0, swr = 0;
        for (const Corner& c : sets[at]) sw += c.weight, swr += c.weight * c.circle.r;
        if (sw > 0) Rs[at] = swr / sw / r_ins;
      }
    }
    size_t pick = static_cast<size_t>(nl / 2) * np + np / 2;
    m.R = detail::mean_and_nearest(Rs, pick);
    corners = std::move(sets[pick]);
  } else {
    corners = detail::chord_corners(s, r_ins, prm, window, tol, m.scale, m.R, m.key_points);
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
