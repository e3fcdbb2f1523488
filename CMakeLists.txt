cmake_minimum_required(VERSION 3.18)
project(clumpcore LANGUAGES CXX VERSION 0.9.5)
option(CLUMPCORE_BUILD_PYTHON "build the pybind11 module clumpcore._core" ON)
option(CLUMPCORE_BUILD_TESTS "build the native unit tests (ctest)" OFF)
set(CLUMPCORE_SANITIZE "" CACHE STRING "sanitizers for the core and the native tests, e.g. address,undefined")
if(CLUMPCORE_BUILD_TESTS)
  enable_testing()
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

if(CLUMPCORE_SANITIZE)
  # every undefined-behaviour report is an error, not a warning the tests run past
  add_compile_options(-fsanitize=${CLUMPCORE_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${CLUMPCORE_SANITIZE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/extern)
include(clumpcore_deps)

add_subdirectory(cpp)
