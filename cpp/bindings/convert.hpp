// numpy <-> core type conversions shared by the export files
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <string>
#include <vector>

#include "clumpcore/geometry.hpp"

namespace clumpcore::py {

namespace pyb = pybind11;
using Array = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>;

inline Polygon to_polygon(const Array& a, const char* what = "outline") {
  if (a.ndim() != 2 || a.shape(1) != 2)
    throw InputError(std::string(what) + " must be an (n, 2) array of x, y; got shape with " +
                     std::to_string(a.ndim()) + " dimensions");
  auto r = a.unchecked<2>();
  Polygon p(static_cast<size_t>(a.shape(0)));
  for (pyb::ssize_t i = 0; i < a.shape(0); ++i) p[i] = Vec2(r(i, 0), r(i, 1));
  return p;
}

inline Array to_array(const Polygon& p) {
  Array a({static_cast<pyb::ssize_t>(p.size()), pyb::ssize_t(2)});
  auto w = a.mutable_unchecked<2>();
  for (size_t i = 0; i < p.size(); ++i) w(i, 0) = p[i].x(), w(i, 1) = p[i].y();
  return a;
}

inline std::vector<Circle> to_circles(const Array& a) {
  if (a.ndim() != 2 || a.shape(1) != 3) throw InputError("circles must be an (n, 3) array of x, y, r");
  auto r = a.unchecked<2>();
  std::vector<Circle> cs(static_cast<size_t>(a.shape(0)));
  for (pyb::ssize_t i = 0; i < a.shape(0); ++i) {
    if (!(r(i, 2) > 0) || !std::isfinite(r(i, 0)) || !std::isfinite(r(i, 1)) || !std::isfinite(r(i, 2)))
      throw InputError("circle " + std::to_string(i) + " has a non-finite centre or radius <= 0");
    cs[i] = {Vec2(r(i, 0), r(i, 1)), r(i, 2)};
  }
  return cs;
}

inline pyb::tuple to_tuple(const Circle& c) { return pyb::make_tuple(c.c.x(), c.c.y(), c.r); }

void export_geometry(pyb::module_& m);
void export_shape(pyb::module_& m);
void export_clump(pyb::module_& m);
void export_dem(pyb::module_& m);

}  // namespace clumpcore::py
