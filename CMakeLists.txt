cmake_minimum_required(VERSION 3.18)
project(BipedLab VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(BIPEDLAB_WERROR "treat warnings as errors" OFF)
set(BIPEDLAB_SANITIZE "" CACHE STRING "sanitizer build: '', 'address' (ASan+UBSan) or 'thread'")
option(BIPEDLAB_CORE_ONLY "build only core and its unit tests (sanitizer runs)" OFF)
option(BIPEDLAB_FUZZ "build the libFuzzer targets (clang; core, learn, sim and net only)" OFF)

include(cmake/Warnings.cmake)
include(cmake/Sanitizers.cmake)
include(cmake/Layering.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.2 REQUIRED)
if(NOT BIPEDLAB_FUZZ)
  find_package(GTest REQUIRED)
endif()
find_package(Threads REQUIRED)

enable_testing()
set(BIPEDLAB_RESOURCES "${CMAKE_SOURCE_DIR}/resources")

if(BIPEDLAB_FUZZ)
  # everything instrumented for libFuzzer, ASan and UBSan; the fuzz targets add the driver
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(core)
  add_subdirectory(learn)
  # the session fuzzer's resident drives the simulated robot
  find_package(mujoco REQUIRED)
  add_subdirectory(sim)
  add_subdirectory(net)
  add_subdirectory(tests/fuzz)
  bipedlab_check_layering()
  return()
endif()

add_subdirectory(core)
add_subdirectory(learn)
if(NOT BIPEDLAB_CORE_ONLY)
  # the MuJoCo configuration needs qhull's headers (Debian libqhull-dev) to be present
  find_package(mujoco REQUIRED)
  add_subdirectory(sim)
  add_subdirectory(net)
  add_subdirectory(rec)
  add_subdirectory(db)
  add_subdirectory(hw)
  add_subdirectory(jobs)
  add_subdirectory(ui)
  add_subdirectory(app)
  add_subdirectory(bench)
endif()
add_subdirectory(tests)

bipedlab_check_layering()
