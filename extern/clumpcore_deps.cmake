# Third-party packages clumpcore builds against. Nothing here is vendored: each one comes
# from the system (Debian: libcgal-dev libeigen3-dev doctest-dev) or from pip (pybind11).

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# CGAL is header-only since 5.0; we only need its 2D segment Delaunay graph.
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL 5.0 REQUIRED)
if(NOT CGAL_FOUND)
  message(FATAL_ERROR "CGAL not found: on Debian run 'apt-get install libcgal-dev'")
endif()

find_package(OpenMP COMPONENTS CXX)

if(CLUMPCORE_BUILD_PYTHON)
  if(NOT pybind11_DIR)
    find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
    execute_process(COMMAND "${Python_EXECUTABLE}" -m pybind11 --cmakedir
                    OUTPUT_VARIABLE _pb11_dir OUTPUT_STRIP_TRAILING_WHITESPACE)
    set(pybind11_DIR "${_pb11_dir}")
  endif()
  find_package(pybind11 CONFIG REQUIRED)
endif()

if(CLUMPCORE_BUILD_TESTS)
  find_package(doctest CONFIG)
  if(NOT doctest_FOUND)
    message(FATAL_ERROR "doctest not found: on Debian run 'apt-get install doctest-dev'")
  endif()
endif()

# warnings on for our own targets only
function(clumpcore_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
  endif()
endfunction()
