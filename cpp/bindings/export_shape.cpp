#include <pybind11/stl.h>

#include "clumpcore/shape.hpp"
#include "clumpcore/threads.hpp"
#include "convert.hpp"

namespace clumpcore::py {

namespace {

pyb::dict to_dict(const Measurement& m) {
  pyb::dict d;
  d["area"] = m.area;
  d["perimeter"] = m.perimeter;
  d["d"] = m.d;
  d["centroid"] = pyb::make_tuple(m.centroid.x(), m.centroid.y());
  d["box"] = pyb::make_tuple(m.box.center.x(), m.box.center.y(), m.box.length, m.box.width, m.box.angle);
  d["mec"] = to_tuple(m.mec);
  d["mic"] = to_tuple(m.mic);
  d["ellipse"] = pyb::make_tuple(m.ellipse_major, m.ellipse_minor, m.ellipse_angle);
  d["S"] = m.S;
  d["S_box"] = m.S_box;
  d["S_area"] = m.S_area;
  d["S_diameter"] = m.S_diameter;
  d["S_circle_ratio"] = m.S_circle_ratio;
  d["S_perimeter"] = m.S_perimeter;
  d["S_ellipse"] = m.S_ellipse;
  d["R"] = m.R;
  Array corners({static_cast<pyb::ssize_t>(m.corners.size()), pyb::ssize_t(3)});
  pyb::array_t<int> span({static_cast<pyb::ssize_t>(m.corners.size()), pyb::ssize_t(2)});
  auto w = corners.mutable_unchecked<2>();
  auto ws = span.mutable_unchecked<2>();
  Array weights(static_cast<pyb::ssize_t>(m.corners.size()));
  auto ww = weights.mutable_unchecked<1>();
  for (size_t i = 0; i < m.corners.size(); ++i) {
    const Corner& c = m.corners[i];
    w(i, 0) = c.circle.c.x(), w(i, 1) = c.circle.c.y(), w(i, 2) = c.circle.r;
    ws(i, 0) = c.first, ws(i, 1) = c.last;
    ww(i) = c.weight;
  }
  d["corners"] = corners;
  d["corner_span"] = span;
  d["corner_weights"] = weights;
  d["smoothed"] = to_array(m.smoothed);
  d["key_points"] = pyb::array_t<int>(static_cast<pyb::ssize_t>(m.key_points.size()), m.key_points.data());
  d["scale"] = m.scale;
  d["noise_px"] = m.noise_px;
  return d;
}

}  // namespace

void export_shape(pyb::module_& m) {
  pyb::class_<RoundnessParams>(m, "RoundnessParams")
      .def(pyb::init<>())
      .def_readwrite("std_diameter", &RoundnessParams::std_diameter)
      .def_readwrite("spacing", &RoundnessParams::spacing)
      .def_readwrite("min_window_px", &RoundnessParams::min_window_px)
      .def_readwrite("loess_span", &RoundnessParams::loess_span)
      .def_readwrite("max_dev", &RoundnessParams::max_dev)
      .def_readwrite("max_dev_px", &RoundnessParams::max_dev_px)
      .def_readwrite("inside_factor", &RoundnessParams::inside_factor)
      .def_readwrite("fit_tolerance", &RoundnessParams::fit_tolerance)
      .def_readwrite("pixel_tolerance", &RoundnessParams::pixel_tolerance)
      .def_readwrite("flat_factor", &RoundnessParams::flat_factor)
      .def_readwrite("min_corner_points", &RoundnessParams::min_corner_points)
      .def_readwrite("phases", &RoundnessParams::phases)
      .def_readwrite("corner_method", &RoundnessParams::corner_method)
      .def_readwrite("curvature_window", &RoundnessParams::curvature_window)
      .def_readwrite("curvature_window_px", &RoundnessParams::curvature_window_px)
      .def_readwrite("corner_split", &RoundnessParams::corner_split)
      .def_readwrite("corner_level", &RoundnessParams::corner_level)
      .def_readwrite("corner_softness", &RoundnessParams::corner_softness)
      .def_readwrite("resolved_radius_px", &RoundnessParams::resolved_radius_px)
      .def_readwrite("run_hysteresis", &RoundnessParams::run_hysteresis)
      .def_readwrite("sphericity_tie_px", &RoundnessParams::sphericity_tie_px)
      .def_readwrite("sphericity_ties", &RoundnessParams::sphericity_ties)
      .def_readwrite("window_phases", &RoundnessParams::window_phases)
      .def_readwrite("window_spread", &RoundnessParams::window_spread)
      .def_readwrite("smoothing_phases", &RoundnessParams::smoothing_phases)
      .def_readwrite("smoothing_spread", &RoundnessParams::smoothing_spread)
      .def_readwrite("noise_px", &RoundnessParams::noise_px)
      .def_readwrite("noise_est_window_px", &RoundnessParams::noise_est_window_px)
      .def_readwrite("noise_floor_px", &RoundnessParams::noise_floor_px)
      .def_readwrite("noise_tolerance", &RoundnessParams::noise_tolerance)
      .def_readwrite("noise_fit_tolerance", &RoundnessParams::noise_fit_tolerance)
      .def_readwrite("noise_window", &RoundnessParams::noise_window)
      .def_readwrite("corner_merge_gap", &RoundnessParams::corner_merge_gap)
      .def_readwrite("corner_wedge_flank", &RoundnessParams::corner_wedge_flank)
      .def_readwrite("corner_wedge_straight", &RoundnessParams::corner_wedge_straight)
      .def_readwrite("noise_arc_merge", &RoundnessParams::noise_arc_merge)
      .def_readwrite("noise_merge_floor_px", &RoundnessParams::noise_merge_floor_px)
      .def_readwrite("noise_window_floor_px", &RoundnessParams::noise_window_floor_px)
      .def("check", &RoundnessParams::check);
  m.def(
      "measure",
      [](const Array& outline, const RoundnessParams& prm) {
        const Polygon p = to_polygon(outline);
        Measurement r;
        {
          pyb::gil_scoped_release nogil;
          r = measure(p, prm);
        }
        return to_dict(r);
      },
      pyb::arg("outline"), pyb::arg_v("params", RoundnessParams{}, "RoundnessParams()"));
  m.def("thread_limit", &thread_limit, "Most threads one call may ask for (8 per core, at least 64).");
  m.def(
      "measure_batch",
      [](const std::vector<Array>& outlines, const RoundnessParams& prm, int threads) {
        std::vector<Polygon> ps;
        ps.reserve(outlines.size());
        for (const Array& a : outlines) ps.push_back(to_polygon(a));
        BatchResult br;
        {
          pyb::gil_scoped_release nogil;
          br = measure_batch(ps, prm, threads);
        }
        pyb::list out;
        for (size_t i = 0; i < ps.size(); ++i) {
          if (br.errors[i].empty()) out.append(to_dict(br.results[i]));
          else out.append(pyb::str(br.errors[i]));
        }
        return out;
      },
      pyb::arg("outlines"), pyb::arg_v("params", RoundnessParams{}, "RoundnessParams()"), pyb::arg("threads") = 0,
      "Measure many outlines on `threads` threads (0: all). Failed items are error strings.");
  m.def("curvature_closed", [](const Array& a, int half) { return curvature_closed(to_polygon(a), half); },
        pyb::arg("points"), pyb::arg("half"));
  m.def("loess_closed", [](const Array& a, double span, int min_points) { return to_array(loess_closed(to_polygon(a), span, min_points)); }, pyb::arg("points"), pyb::arg("span"), pyb::arg("min_points") = 0);
  m.def("discretise_closed", [](const Array& a, double tol) { return discretise_closed(to_polygon(a), tol); });
  m.def("fit_circle", [](const Array& a) { return to_tuple(fit_circle(to_polygon(a))); });
}

}  // namespace clumpcore::py
