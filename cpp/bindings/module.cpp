// clumpcore._core: the native module. One export file per area.
#include "convert.hpp"

PYBIND11_MODULE(_core, m) {
  namespace pyb = pybind11;
  m.doc() = "clumpcore native core (C++17): geometry, shape measurement, clumps, DEM";
  pyb::register_exception<clumpcore::InputError>(m, "InputError", PyExc_ValueError);
  pyb::register_exception<clumpcore::ComputeError>(m, "ComputeError", PyExc_RuntimeError);
#ifdef CLUMPCORE_OPENMP
  m.attr("has_openmp") = true;
#else
  m.attr("has_openmp") = false;
#endif
  clumpcore::py::export_geometry(m);
  clumpcore::py::export_shape(m);
  clumpcore::py::export_clump(m);
  clumpcore::py::export_dem(m);
}
