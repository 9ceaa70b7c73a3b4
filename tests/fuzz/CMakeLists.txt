# libFuzzer targets, a build of their own (clang, -fsanitize=fuzzer,address,undefined):
#   cmake -S tests/fuzz -B build-fuzz -G Ninja && cmake --build build-fuzz
#   bash tests/fuzz/run.sh            (what scripts/run-tests.sh runs: every target, bounded time)
# Every tests/fuzz/fuzz_<name>.cpp becomes the executable fuzz_<name>, linked with td_fuzz_parsers
# (the readers under test, compiled from their sources with the sanitizers and no LibTorch). A target
# that needs more (e.g. the checkpoint reader and the system LibTorch) adds a tests/fuzz/fuzz_<name>.cmake
# that receives the target name in TD_FUZZ_TARGET and calls target_sources / target_link_libraries.
# Its seed inputs live in tests/fuzz/corpus/fuzz_<name>/.
cmake_minimum_required(VERSION 3.22)

# The main build adds every folder under tests/ that has a CMakeLists.txt: nothing to build there.
if(NOT CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  return()
endif()

if(NOT CMAKE_CXX_COMPILER)
  set(CMAKE_CXX_COMPILER clang++)
endif()
project(trajdiff_fuzz LANGUAGES CXX)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "tests/fuzz needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++, "
                      "not ${CMAKE_CXX_COMPILER_ID}")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

get_filename_component(TD_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

# Undefined behaviour aborts (a finding), it is not only printed.
set(TD_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)

add_library(td_fuzz_parsers STATIC
  ${TD_ROOT}/engine/core/atomic_file.cpp
  ${TD_ROOT}/engine/core/log.cpp
  ${TD_ROOT}/engine/data/pcd.cpp
  ${TD_ROOT}/engine/data/scene.cpp
  ${TD_ROOT}/engine/data/dataset.cpp
  ${TD_ROOT}/engine/eval/trajectory.cpp
  ${TD_ROOT}/engine/eval/geometry.cpp
)
target_compile_features(td_fuzz_parsers PUBLIC cxx_std_17)
target_include_directories(td_fuzz_parsers PUBLIC ${TD_ROOT})
target_compile_options(td_fuzz_parsers PUBLIC ${TD_SANITIZE} -O1 -g PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(td_fuzz_parsers PUBLIC -fsanitize=address,undefined)
target_link_libraries(td_fuzz_parsers PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)

file(GLOB TD_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${TD_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE td_fuzz_parsers)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cmake)
    set(TD_FUZZ_TARGET ${name})
    include(${CMAKE_CURRENT_SOURCE_DIR}/${name}.cmake)
  endif()
endforeach()
