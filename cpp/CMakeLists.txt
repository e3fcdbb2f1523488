# core library: pure C++, knows nothing about Python or files
add_library(clumpcore_core STATIC
  src/geometry.cpp
  src/contour.cpp
  src/medial_axis.cpp
  src/mic.cpp
  src/outline_fit.cpp
  src/corners_chord.cpp
  src/corners_curvature.cpp
  src/roundness.cpp
  src/clump.cpp
  src/synthetic.cpp
  src/dem/contact.cpp
  src/dem/wall.cpp
  src/dem/servo.cpp
  src/dem/grid.cpp
  src/dem/world.cpp
  src/dem/contacts.cpp
  src/dem/measures.cpp
  src/dem/step_size.cpp
  src/dem/state.cpp
)
target_include_directories(clumpcore_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(clumpcore_core PUBLIC Eigen3::Eigen PRIVATE CGAL::CGAL)
if(OpenMP_CXX_FOUND)
  target_link_libraries(clumpcore_core PUBLIC OpenMP::OpenMP_CXX)
  target_compile_definitions(clumpcore_core PUBLIC CLUMPCORE_OPENMP=1)
endif()
clumpcore_warnings(clumpcore_core)

if(CLUMPCORE_BUILD_PYTHON)
  pybind11_add_module(_core MODULE
    bindings/module.cpp
    bindings/export_geometry.cpp
    bindings/export_shape.cpp
    bindings/export_clump.cpp
    bindings/export_dem.cpp
  )
  target_link_libraries(_core PRIVATE clumpcore_core)
  clumpcore_warnings(_core)
  install(TARGETS _core DESTINATION clumpcore)
endif()

if(CLUMPCORE_BUILD_TESTS)
  add_executable(clumpcore_tests
    tests/main.cpp
    tests/test_geometry.cpp
    tests/test_contour.cpp
    tests/test_medial_axis.cpp
    tests/test_shape.cpp
    tests/test_clump.cpp
    tests/test_dem_contact.cpp
    tests/test_dem_grid.cpp
    tests/test_dem_servo.cpp
    tests/test_dem_world.cpp
    tests/test_dem_state.cpp
  )
  target_link_libraries(clumpcore_tests PRIVATE clumpcore_core doctest::doctest)
  clumpcore_warnings(clumpcore_tests)
  include(doctest)
  doctest_discover_tests(clumpcore_tests)
endif()
