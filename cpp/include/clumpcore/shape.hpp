// Grain shape measurement: size, sphericity (several definitions) and Wadell roundness by
// Zheng & Hryciw's computational-geometry method.
#pragma once

#include <string>
#include <vector>

#include "clumpcore/geometry.hpp"
#include "clumpcore/medial_axis.hpp"

namespace clumpcore {

/// Parameters of the roundness method. Lengths are in "standard units": the outline is first
/// scaled so that its equal-area diameter is `std_diameter`, which makes the result
/// independent of the image resolution.
struct RoundnessParams {
  double std_diameter = 256.0;  // equal-area diameter of the standardised outline
  double spacing = 1.0;         // arc-length spacing of the resampled outline
  double loess_span = 0.025;    // LOESS window, fraction of the outline's points
  double min_window_px = 12.0;  // ... but at least this many pixels of the input outline
  double max_dev = 0.3;         // discretisation tolerance (max deviation from a chord)
  double max_dev_px = 0.5;     // ... and at least this many input pixels
  double inside_factor = 0.98;  // a corner circle shrunk by this factor must lie inside
  double fit_tolerance = 0.02;  // fitted points lie within this fraction of r of the circle
  double pixel_tolerance = 0.5; // digitisation allowance added to both, in input pixels
  double flat_factor = 1.5;     // chords flatter than flat_factor·r_ins are not corner parts
  int min_corner_points = 5;    // fewest outline points a corner circle is fitted to
  int phases = 1;               // discretisation start points R is averaged over
  // How corners are found. "curvature" (default): corners are the peaks of the outline's
  // curvature, measured over a coarse window, that are sharper than the inscribed circle; each
  // circle is fitted on the smoothed outline where the curvature is above `corner_level` of its
  // peak. "chords": Zheng & Hryciw's discretisation into chords and runs of convex vertices
  // (max_dev, flat_factor, fit_tolerance, min_corner_points and phases apply to it only).
  std::string corner_method = "curvature";
  double curvature_window = 50.0;    // full width of the curvature window, standard units
  double curvature_window_px = 36.0; // ... but at least this many input pixels
  // R is the mean over a grid of window_phases curvature windows, spread evenly over
  // (1 +- window_spread) times the window, by smoothing_phases LOESS windows for the fits,
  // spread over (1 +- smoothing_spread) times loess_span and min_window_px (which corners exist
  // is decided on the nominal smoothing; 1 phase: the nominal alone)
  int window_phases = 3;
  double window_spread = 0.16;
  int smoothing_phases = 2;
  double smoothing_spread = 0.3;
  double corner_split = 0.6;    // a dip below this fraction of both neighbouring peaks splits
  double corner_level = 0.5;    // fitted points: curvature >= this fraction of the peak
  // corner points are those with k = r_ins·κ > 1; runs that only a dip to no lower than
  // 1 - run_hysteresis separates are one run (which corner_split may still cut), so curvature
  // noise on an arc near Wadell's threshold does not cut it in two
  double run_hysteresis = 0.3;
  // a corner whose peak is k counts with weight smoothstep((k - 1) / softness) in the mean
  // radius (0: every corner sharper than the inscribed circle counts fully). A wider fade is
  // steadier under rotation but under-weights the gentle corners of a grain whose corners
  // differ (corners of 0.7 r_ins beside sharp ones: -0.02 at 0.7, -0.095 at 1.0)
  double corner_softness = 0.7;
  // a corner circle only a few input pixels across is at the image's resolution: the mask's
  // half-pixel quantisation decides its radius and whether it is found at all. Its weight is
  // multiplied by smoothstep(r_px / resolved_radius_px), so such corners count less than the
  // resolved ones (when every corner is that small the factors cancel in the mean).
  // 0: no resolution weight. "curvature" only.
  double resolved_radius_px = 4.0;
  // neighbouring corner circles that nearly coincide (centres within half the smaller radius,
  // radii within 20 %) and whose arcs are at most corner_merge_gap times that radius apart are
  // one corner cut in two by a dip in the curvature: merged, it counts once (< 0: never merged).
  // A wider gap merges more pairs on real grains but makes R follow the rotation (0.5: rotation
  // spread 0.047 on barton_creek's grains >= 200 px, 0.25: 0.040). "curvature" only.
  double corner_merge_gap = 0.25;
  // Krumbein–Sloss S is taken on the smoothed outline (free of the pixel staircase) and
  // averages the bounding rectangles whose area exceeds the minimum by less than a strip this
  // many input pixels wide around it (weight exp(-excess / strip)), because pixel noise decides
  // between such near ties. 0: the smoothed outline's minimum-area rectangle alone.
  double sphericity_tie_px = 0.05;
  // how near ties are averaged: "candidates" (default): each local minimum of the area over the
  // angle counts once (candidate_sphericity); "angle": weighted by its extent in angle
  // (tie_averaged_sphericity, 0.6.0), which lets a broad basin outweigh a narrow lower one
  std::string sphericity_ties = "candidates";
  // Segmentation noise. Real masks have boundaries displaced by 1-3 px of smooth noise, which
  // fakes corners (curvature peaks) and disturbs the disc test. noise_px < 0 (default): the
  // level is estimated on each outline: the robust spread of the lightly smoothed outline (the
  // staircase smoothed away) about a local quadratic fit over noise_est_window_px pixels, less
  // noise_floor_px (what a clean raster shows at any orientation: clean rasters read 0). It
  // reads about a third of the standard deviation of noise correlated over 4 px and less of
  // smoother noise, which bends the curvature less.
  // noise_px >= 0: that level, in input pixels (0: a clean mask, the 0.6.0 behaviour). A level
  // sigma adds noise_tolerance·sigma pixels to pixel_tolerance in the disc test and the corner
  // clearance, noise_fit_tolerance·sigma in the corner fits, and widens the curvature window by
  // the factor (1 + noise_window·(sigma - noise_window_floor_px)) above that floor (real masks
  // at 0.1-0.17 keep their window: a window that follows small levels makes R follow the
  // rotation-dependent estimate). Values chosen on bench/bench_noise.py.
  double noise_px = -1;
  double noise_est_window_px = 48;
  double noise_floor_px = 0.22;
  double noise_tolerance = 8;
  double noise_fit_tolerance = 4;
  double noise_window = 8;
  double noise_window_floor_px = 0.15;
  // Two refinements of the curvature corners (0.9.2). corner_wedge_flank: a corner between two
  // straight flanks (each at least corner_wedge_flank radii long, straight within
  // corner_wedge_straight times the fit allowance) is refitted as a rounded wedge: the flank
  // lines fitted to the whole outline between it and its neighbours, the circle tangent to
  // both. A gentle corner found on the noise-widened window is otherwise fitted over part of
  // its flats and reads too large (a hexagon's corners at 200 px under 1 px noise: R +0.07).
  // 0: off. noise_arc_merge: on a noisy outline, neighbouring corners whose arcs (at most one
  // radius of outline apart) one circle fits with an rms residual within noise_arc_merge times
  // the fit allowance are one arc that curvature noise cut (a 0.75 r_ins arc in up to 6 pieces
  // at 300 px); the factor ramps in (smoothstep) over noise levels noise_merge_floor_px to
  // twice that, so real masks (levels 0-0.17) are untouched and no level switches it on at once.
  double corner_wedge_flank = 1.0;
  double corner_wedge_straight = 1.0;
  double noise_arc_merge = 0.5;
  double noise_merge_floor_px = 0.15;
  void check() const;
};

struct Corner {
  Circle circle;      // in the input's coordinates
  int first = 0;      // index range [first, last] (cyclic) of the smoothed outline it fits
  int last = 0;
  double weight = 1;  // its weight in the mean corner radius
};

struct Measurement {
  // size
  double area = 0, perimeter = 0, d = 0;
  Vec2 centroid{0, 0};
  // bounding shapes
  Rect box;          // minimum-area rectangle: length d1, width d2
  Circle mec;        // minimum enclosing circle
  Circle mic;        // maximum inscribed circle (exact, on the input polygon)
  double ellipse_major = 0, ellipse_minor = 0, ellipse_angle = 0;  // moment-equivalent ellipse
  // sphericity
  double S = 0;              // Krumbein–Sloss width/length (default): smoothed outline, near ties averaged
  double S_box = 0;          // width/length of the input's minimum-area rectangle `box` alone
  double S_area = 0;         // A / area of the min enclosing circle
  double S_diameter = 0;     // d / diameter of the min enclosing circle
  double S_circle_ratio = 0; // r_ins / r_mec
  double S_perimeter = 0;    // perimeter of the equal-area circle / smoothed perimeter
  double S_ellipse = 0;      // minor / major axis of the moment ellipse
  // roundness
  double R = 0;              // NaN when no corner circle could be fitted
  std::vector<Corner> corners;
  Polygon smoothed;          // smoothed outline in the input's coordinates
  std::vector<int> key_points;  // discretisation vertices (indices into smoothed)
  double scale = 1;          // standard units per input unit
  double noise_px = 0;       // segmentation noise level used (estimated or given), input pixels
  int RL() const;
  int SL() const;
};

/// Measures one outline (closed polygon; any orientation). Throws InputError on a bad outline.
/// When `axis` is given, the outline's full medial axis is stored there (the clump stage uses it).
Measurement measure(const Polygon& outline, const RoundnessParams& params = {},
                    MedialAxis* axis = nullptr);

/// Measures many outlines on `threads` threads (0: all cores). Results do not depend on the
/// thread count. errors[i] is empty on success, else the message of the InputError.
struct BatchResult {
  std::vector<Measurement> results;
  std::vector<std::string> errors;
};
BatchResult measure_batch(const std::vector<Polygon>& outlines, const RoundnessParams& params,
                          int threads = 0);

// building blocks, exposed for tests
/// Periodic LOESS (local quadratic, tricube weights) on equally spaced closed-curve samples.
Polygon loess_closed(const Polygon& pts, double span, int min_points = 0);
/// Signed curvature (> 0 convex for a counter-clockwise curve) of equally spaced closed-curve
/// samples, from a tricube-weighted local quadratic fit over 2·half + 1 points.
std::vector<double> curvature_closed(const Polygon& pts, int half);
/// Closed-curve Douglas–Peucker: indices of the key vertices, tolerance tol.
std::vector<int> discretise_closed(const Polygon& pts, double tol);
/// Least-squares circle: algebraic (Kåsa) start refined by Gauss–Newton on geometric distance.
Circle fit_circle(const Polygon& pts);

}  // namespace clumpcore
