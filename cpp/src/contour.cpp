#include "clumpcore/contour.hpp"

#include <cmath>
#include <unordered_map>

namespace clumpcore {

namespace {

// Edge points are midpoints of the unit links between pixel centres. A horizontal link joins
// (j, i)-(j+1, i); a vertical one joins (j, i)-(j, i+1). Padded frame: indices run from -1.
struct Loops {
  std::vector<Polygon> loops;
};

Loops trace(const std::uint8_t* mask, int h, int w) {
  auto at = [&](int i, int j) -> int {
    return (i >= 0 && i < h && j >= 0 && j < w && mask[static_cast<size_t>(i) * w + j]) ? 1 : 0;
  };
  const long W = w + 2;
  // id of the link point: horizontal links 2*(row*W+col), vertical 2*(row*W+col)+1
  auto hid = [&](int i, int j) { return 2 * ((i + 1) * W + (j + 1)); };
  auto vid = [&](int i, int j) { return 2 * ((i + 1) * W + (j + 1)) + 1; };
  auto pos = [&](long id) {
    const long cell = id / 2;
    const double i = static_cast<double>(cell / W - 1), j = static_cast<double>(cell % W - 1);
    return (id % 2 == 0) ? Vec2(j + 0.5, i) : Vec2(j, i + 0.5);
  };
  std::unordered_map<long, long> next;  // directed segments, foreground on the left (y up)
  // In the (x right, y down) image frame we walk so that foreground is on the right, which is
  // positive orientation once the frame is read as (x, y) with the usual signed-area formula.
  auto add = [&](long a, long b) { next[a] = b; };
  for (int i = -1; i < h; ++i) {
    for (int j = -1; j < w; ++j) {
      // square with corners tl=(i,j) tr=(i,j+1) bl=(i+1,j) br=(i+1,j+1)
      const int tl = at(i, j), tr = at(i, j + 1), bl = at(i + 1, j), br = at(i + 1, j + 1);
      const int code = tl | (tr << 1) | (br << 2) | (bl << 3);
      if (code == 0 || code == 15) continue;
      const long top = hid(i, j), bottom = hid(i + 1, j), left = vid(i, j), right = vid(i, j + 1);
      switch (code) {
        case 1: add(left, top); break;
        case 2: add(top, right); break;
        case 3: add(left, right); break;
        case 4: add(right, bottom); break;
        case 5:  // tl and br set: joined (8-connectivity)
          add(left, bottom); add(right, top); break;
        case 6: add(top, bottom); break;
        case 7: add(left, bottom); break;
        case 8: add(bottom, left); break;
        case 9: add(bottom, top); break;
        case 10:  // tr and bl set: joined
          add(top, left); add(bottom, right); break;
        case 11: add(bottom, right); break;
        case 12: add(right, left); break;
        case 13: add(right, top); break;
        case 14: add(top, left); break;
        default: break;
      }
    }
  }
  Loops out;
  std::unordered_map<long, bool> seen;
  seen.reserve(next.size());
  for (const auto& kv : next) {
    if (seen.count(kv.first)) continue;
    Polygon loop;
    long cur = kv.first;
    while (!seen.count(cur)) {
      seen[cur] = true;
      loop.push_back(pos(cur));
      const auto it = next.find(cur);
      if (it == next.end()) break;
      cur = it->second;
    }
    out.loops.push_back(std::move(loop));
  }
  return out;
}

}  // namespace

Polygon trace_outline(const std::uint8_t* mask, int h, int w, double tolerance) {
  if (h <= 0 || w <= 0) throw InputError("mask is empty (zero size)");
  Loops l = trace(mask, h, w);
  if (l.loops.empty()) throw InputError("mask has no foreground pixels");
  size_t best = 0;
  double best_a = -INFINITY;
  for (size_t k = 0; k < l.loops.size(); ++k) {
    // the (x, y) = (col, row) frame is a reflection of the y-up frame, so with the walk
    // direction chosen above outer loops have negative signed area there
    const double a = -signed_area(l.loops[k]);
    if (a > best_a) best_a = a, best = k;
  }
  Polygon p = merge_collinear(l.loops[best]);
  if (tolerance > 0) p = simplify_closed(p, tolerance);
  if (signed_area(p) < 0) std::reverse(p.begin(), p.end());
  return p;
}

int count_loops(const std::uint8_t* mask, int h, int w) {
  if (h <= 0 || w <= 0) return 0;
  return static_cast<int>(trace(mask, h, w).loops.size());
}

}  // namespace clumpcore
