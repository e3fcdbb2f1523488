#include <pybind11/stl.h>

#include "clumpcore/clump.hpp"
#include "convert.hpp"

namespace clumpcore::py {

void export_clump(pyb::module_& m) {
  pyb::class_<ClumpParams>(m, "ClumpParams")
      .def(pyb::init<>())
      .def_readwrite("ar", &ClumpParams::ar)
      .def_readwrite("max_dev", &ClumpParams::max_dev)
      .def_readwrite("max_circles", &ClumpParams::max_circles)
      .def_readwrite("grid", &ClumpParams::grid)
      .def("check", &ClumpParams::check);
  m.def(
      "union_properties",
      [](const Array& circles) {
        const UnionProps u = union_properties(to_circles(circles));
        return pyb::make_tuple(u.area, u.centroid.x(), u.centroid.y(), u.polar);
      },
      pyb::arg("circles"), "Exact (area, cx, cy, polar moment about the centroid) of a union of circles.");
  m.def(
      "union_boundary_points",
      [](const Array& circles, double spacing) {
        return to_array(union_boundary_points(to_circles(circles), spacing));
      },
      pyb::arg("circles"), pyb::arg("spacing"));
  m.def(
      "union_outline",
      [](const Array& circles, double px) {
        const std::vector<Circle> cs = to_circles(circles);
        Polygon p;
        {
          pyb::gil_scoped_release nogil;
          p = union_outline(cs, px);
        }
        return to_array(p);
      },
      pyb::arg("circles"), pyb::arg("px"),
      "Marching-squares outline of a union of circles rasterised at px pixels per unit.");
  m.def(
      "make_clump",
      [](const Array& outline, const ClumpParams& cp, const RoundnessParams& rp) {
        const Polygon p = to_polygon(outline);
        Clump c;
        {
          pyb::gil_scoped_release nogil;
          c = make_clump(p, cp, rp);
        }
        Array circ({static_cast<pyb::ssize_t>(c.circles.size()), pyb::ssize_t(3)});
        auto w = circ.mutable_unchecked<2>();
        pyb::array_t<bool> corner(static_cast<pyb::ssize_t>(c.circles.size()));
        auto wc = corner.mutable_unchecked<1>();
        for (size_t i = 0; i < c.circles.size(); ++i) {
          w(i, 0) = c.circles[i].c.x(), w(i, 1) = c.circles[i].c.y(), w(i, 2) = c.circles[i].r;
          wc(i) = c.is_corner[i] != 0;
        }
        pyb::dict d;
        d["circles"] = circ;
        d["is_corner"] = corner;
        d["n_corner"] = c.n_corner;
        const std::pair<const char*, double> scalars[] = {
            {"grain_area", c.grain_area}, {"clump_area", c.clump_area}, {"ar", c.ar}, {"polar", c.polar},
            {"hausdorff", c.hausdorff}, {"mean_dev", c.mean_dev}, {"protrusion", c.protrusion},
            {"scale", c.scale}, {"angle", c.angle}, {"R", c.R}, {"S", c.S}};
        for (const auto& [name, value] : scalars) d[name] = value;
        d["offset"] = pyb::make_tuple(c.offset.x(), c.offset.y());
        d["origin"] = pyb::make_tuple(c.origin.x(), c.origin.y());
        return d;
      },
      pyb::arg("outline"), pyb::arg_v("params", ClumpParams{}, "ClumpParams()"), pyb::arg_v("roundness", RoundnessParams{}, "RoundnessParams()"));
}

}  // namespace clumpcore::py
