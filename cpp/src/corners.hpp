// Internal interface between the roundness sources (not installed): the two corner finders and
// the circle fits they share. Public declarations are in clumpcore/shape.hpp.
#pragma once

#include "clumpcore/shape.hpp"

#include <vector>

namespace clumpcore::detail {

// Gauss–Newton refinement of a circle fit on the geometric residuals |p - c| - r
Circle refine_circle(const Polygon& pts, Circle start);

// The mean of the finite values in Rs (NaN when there is none) and, in `pick`, the index of the
// value nearest it: `pick` as given unless another is strictly nearer. R averaged over phases
// keeps the corners of the phase whose R is nearest the mean.
double mean_and_nearest(const std::vector<double>& Rs, size_t& pick);

// Zheng & Hryciw's corners: discretisation into chords, runs of convex vertices, fits accepted
// or split or trimmed; R averaged over `phases` discretisation start points (corners_chord.cpp)
std::vector<Corner> chord_corners(const Polygon& s, double r_ins, const RoundnessParams& prm, int window,
                                  double tol, double scale, double& R, std::vector<int>& keys);

// Corners as peaks of the curvature (corners_curvature.cpp): one corner set per curvature in
// `curvatures` (r_ins·κ at each point of s, each over its own window), all found on the outline
// `s` with the fit tolerances of its noise level `noise_px` (input pixels; `scale`: standard
// units per input pixel)
std::vector<std::vector<Corner>> curvature_corners(const Polygon& s, double r_ins, const RoundnessParams& prm,
                                                   double scale, double noise_px,
                                                   const std::vector<std::vector<double>>& curvatures);

}  // namespace clumpcore::detail
