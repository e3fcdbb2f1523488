#include <pybind11/stl.h>

#include <string>

#include "clumpcore/contour.hpp"
#include "clumpcore/medial_axis.hpp"
#include "clumpcore/synthetic.hpp"
#include "convert.hpp"

namespace clumpcore::py {

void export_geometry(pyb::module_& m) {
  using U8 = pyb::array_t<std::uint8_t, pyb::array::c_style | pyb::array::forcecast>;
  // registered first, so that the signatures of the functions returning one name the Python type
  pyb::class_<Circle>(m, "Circle")
      .def_property_readonly("x", [](const Circle& c) { return c.c.x(); })
      .def_property_readonly("y", [](const Circle& c) { return c.c.y(); })
      .def_readonly("r", &Circle::r)
      .def("__iter__", [](const Circle& c) { return pyb::iter(to_tuple(c)); })
      .def("__repr__", [](const Circle& c) {
        return "Circle(x=" + std::to_string(c.c.x()) + ", y=" + std::to_string(c.c.y()) +
               ", r=" + std::to_string(c.r) + ")";
      });
  m.def(
      "trace_outline",
      [](const U8& mask, double tolerance) {
        if (mask.ndim() != 2) throw InputError("mask must be a 2-D array");
        Polygon p;
        {
          pyb::gil_scoped_release nogil;
          p = trace_outline(mask.data(), static_cast<int>(mask.shape(0)),
                            static_cast<int>(mask.shape(1)), tolerance);
        }
        return to_array(p);
      },
      pyb::arg("mask"), pyb::arg("tolerance") = 0.0, "Outer marching-squares outline (x=column, y=row) of a binary mask.");
  m.def(
      "rasterize_grain",
      [](const Array& core, double rc, std::vector<int> k, std::vector<double> amp,
         std::vector<double> phase, double px, int margin) {
        if (k.size() != amp.size() || k.size() != phase.size())
          throw InputError("harmonics, amplitudes and phases must have the same length");
        const Polygon c = to_polygon(core, "core");
        int size[2];
        std::vector<std::uint8_t> img;
        {
          pyb::gil_scoped_release nogil;
          img = rasterize_grain(c, rc, FourierBump{k, amp, phase}, px, margin, size);
        }
        pyb::array_t<std::uint8_t> out({size[0], size[1]});
        std::copy(img.begin(), img.end(), out.mutable_data());
        return out;
      },
      pyb::arg("core"), pyb::arg("rc"), pyb::arg("k"), pyb::arg("amp"), pyb::arg("phase"),
      pyb::arg("px"), pyb::arg("margin") = 4,
      "Binary image of a convex core grown by rc and perturbed by a Fourier series (y up).");
  m.def(
      "count_loops",
      [](const U8& mask) {
        if (mask.ndim() != 2) throw InputError("mask must be a 2-D array");
        return count_loops(mask.data(), static_cast<int>(mask.shape(0)),
                           static_cast<int>(mask.shape(1)));
      },
      pyb::arg("mask"));
  m.def(
      "validate_polygon", [](const Array& a) { return to_array(validate_polygon(to_polygon(a))); },
      pyb::arg("outline"));
  m.def("polygon_moments", [](const Array& a) {
    const Moments mo = moments(to_polygon(a));
    return pyb::make_tuple(mo.area, mo.centroid.x(), mo.centroid.y(), mo.ixx, mo.iyy, mo.ixy);
  });
  m.def("simplify_closed", [](const Array& a, double tol) { return to_array(simplify_closed(to_polygon(a), tol)); });
  m.def("convex_hull", [](const Array& a) { return to_array(convex_hull(to_polygon(a))); });
  m.def("min_area_rect", [](const Array& a) {
    const Rect r = min_area_rect(convex_hull(to_polygon(a)));
    return pyb::make_tuple(r.center.x(), r.center.y(), r.length, r.width, r.angle);
  });
  m.def(
      "tie_averaged_sphericity",
      [](const Array& a, double sigma) {
        return tie_averaged_sphericity(convex_hull(to_polygon(a)), sigma);
      },
      pyb::arg("points"), pyb::arg("sigma"));
  m.def(
      "candidate_sphericity",
      [](const Array& a, double sigma) { return candidate_sphericity(convex_hull(to_polygon(a)), sigma); },
      pyb::arg("points"), pyb::arg("sigma"));
  m.def("min_enclosing_circle",
        [](const Array& a) { return to_tuple(min_enclosing_circle(to_polygon(a))); });
  m.def(
      "max_inscribed_circle",
      [](const Array& a, const std::string& method) {
        const Polygon p = validate_polygon(to_polygon(a));
        if (method != "auto" && method != "bnb" && method != "sdg")
          throw InputError("max_inscribed_circle: method must be 'auto', 'bnb' or 'sdg', not '" + method + "'");
        pyb::gil_scoped_release nogil;
        return method == "sdg" ? max_inscribed_circle_sdg(p) : max_inscribed_circle(p);
      },
      pyb::arg("outline"), pyb::arg("method") = "auto",
      "Maximum inscribed circle. 'auto' (= 'bnb'): branch and bound with exact cell solves; 'sdg': "
      "read off CGAL's segment Voronoi diagram (slower; falls short on some scaled pixel outlines).");
  m.def(
      "medial_axis",
      [](const Array& a, const std::string& method, double spacing) {
        const Polygon p = validate_polygon(to_polygon(a));
        if (method != "sdg" && method != "sampled")
          throw InputError("medial_axis: method must be 'sdg' or 'sampled', not '" + method + "'");
        MedialAxis ma;
        {
          pyb::gil_scoped_release nogil;
          if (method == "sdg") {
            ma = medial_axis(p, true);
          } else {
            ma = sampled_medial_axis(p, spacing);
            ma.mic = max_inscribed_circle(p);
          }
        }
        pyb::array_t<int> e({static_cast<pyb::ssize_t>(ma.edges.size()), pyb::ssize_t(2)});
        auto w = e.mutable_unchecked<2>();
        for (size_t i = 0; i < ma.edges.size(); ++i) w(i, 0) = ma.edges[i].first, w(i, 1) = ma.edges[i].second;
        pyb::array_t<double> r(static_cast<pyb::ssize_t>(ma.radius.size()), ma.radius.data());
        return pyb::make_tuple(to_array(ma.vertices), r, e, to_tuple(ma.mic));
      },
      pyb::arg("outline"), pyb::arg("method") = "sdg", pyb::arg("spacing") = 0.0,
      "Interior Voronoi vertices, their clearances, edges and the max inscribed circle. 'sdg': "
      "CGAL's segment Voronoi diagram (exact medial axis); 'sampled': Voronoi diagram of the "
      "vertices with edges split at `spacing` (0: extent/128), about 10x faster.");
  m.def("dist_to_boundary", [](const Array& a, double x, double y) {
    return dist_to_boundary(to_polygon(a), Vec2(x, y));
  });
  m.def("point_in_polygon",
        [](const Array& a, double x, double y) { return point_in_polygon(to_polygon(a), Vec2(x, y)); });
}

}  // namespace clumpcore::py
