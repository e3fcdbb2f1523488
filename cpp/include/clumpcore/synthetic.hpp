// Rasterised synthetic grains: a convex core polygon grown by a disc of radius rc, whose
// outline is perturbed by a Fourier series of the polar angle.
#pragma once

#include <cstdint>
#include <vector>

#include "clumpcore/geometry.hpp"

namespace clumpcore {

struct FourierBump {
  std::vector<int> k;          // harmonics
  std::vector<double> amp;     // amplitudes (absolute, core units)
  std::vector<double> phase;
  double operator()(double theta) const;
};

/// Binary image (row-major, h×w, 1 = grain) of {p : dist(p, core) − rc − bump(θ(p)) < 0},
/// with `px` pixels per core unit and the origin at the image centre. Pixel (i, j) has its
/// centre at x = (j − w/2) / px, y = −(i − h/2) / px (y up). Returns h and w in `size`.
std::vector<std::uint8_t> rasterize_grain(const Polygon& core, double rc, const FourierBump& bump,
                                          double px, int margin, int size[2]);

}  // namespace clumpcore
