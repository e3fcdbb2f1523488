#include "clumpcore/synthetic.hpp"

#include <algorithm>
#include <cmath>

namespace clumpcore {

double FourierBump::operator()(double theta) const {
  double s = 0;
  for (size_t i = 0; i < k.size(); ++i) s += amp[i] * std::cos(k[i] * theta + phase[i]);
  return s;
}

std::vector<std::uint8_t> rasterize_grain(const Polygon& core, double rc, const FourierBump& bump,
                                          double px, int margin, int size[2]) {
  if (core.size() < 3) throw InputError("synthetic grain core needs at least 3 vertices");
  if (!(rc >= 0) || !(px > 0)) throw InputError("synthetic grain needs rc >= 0 and px > 0");
  double amax = 0;
  for (double a : bump.amp) amax += std::abs(a);
  double ext = 0;
  for (const Vec2& v : core) ext = std::max(ext, v.norm());
  ext += rc + amax;
  const int half = static_cast<int>(std::ceil(ext * px)) + margin;
  const int w = 2 * half + 1, h = w;
  size[0] = h, size[1] = w;
  std::vector<std::uint8_t> img(static_cast<size_t>(h) * w, 0);
  const InsideTest inside(core);
  const int n = static_cast<int>(core.size());
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j) {
      const Vec2 p((j - half) / px, -(i - half) / px);
      double d = 0;
      if (!inside(p)) {
        d = INFINITY;
        for (int e = 0; e < n; ++e) d = std::min(d, dist_point_segment(p, core[e], core[(e + 1) % n]));
        if (d > rc + amax) continue;
      }
      // the Fourier term only matters within amax of the rounded core's boundary
      if (d + amax < rc) {
        img[static_cast<size_t>(i) * w + j] = 1;
        continue;
      }
      const double b = bump.k.empty() ? 0.0 : bump(std::atan2(p.y(), p.x()));
      if (d - rc - b < 0) img[static_cast<size_t>(i) * w + j] = 1;
    }
  return img;
}

}  // namespace clumpcore
