# TrajDiff Workstation: top-level build (one library target per folder, the app links them).
cmake_minimum_required(VERSION 3.22)
project(trajdiff_workstation VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TD_BUILD_TESTS "Build the tests" ON)
option(TD_BUILD_BENCH "Build the benchmarks" ON)
option(TD_BUILD_GUI "Build renderers, panels and the studio (needs GL, OSMesa, GLFW, ImGui)" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(TdHelpers)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
# LibTorch: Debian's libtorch-dev by default, or an official (CUDA) build with -DTorch_DIR=...
find_package(Torch REQUIRED)

# The interpreter that can import torch (Debian's python3-torch), for reference tests.
td_find_torch_python(TD_TORCH_PYTHON)

add_subdirectory(engine)
if(TD_BUILD_GUI)
  foreach(dir renderers studio panels)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
      add_subdirectory(${dir})
    endif()
  endforeach()
endif()
add_subdirectory(app)

if(TD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
