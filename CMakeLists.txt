cmake_minimum_required(VERSION 3.16)
project(bullet_ext VERSION 0.1.0 LANGUAGES C CXX)

# Options: everything optional is prefixed BULLET_EXT_.
option(BULLET_EXT_TESTS "Build the GoogleTest suites" ON)
option(BULLET_EXT_DEMOS "Build the headless demos (contact_probe, ...)" ON)
option(BULLET_EXT_BENCHMARKS "Build the Google Benchmark targets (bench_contact)" OFF)
option(BULLET_EXT_SANITIZERS "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BULLET_EXT_WERROR "Treat compiler warnings as errors" OFF)
option(BULLET_EXT_OPENMP "Compute the force stage's overlaps in parallel (OpenMP; measured slower on a 2-vCPU machine)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Dependencies: Debian packages only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
pkg_check_modules(CCD REQUIRED IMPORTED_TARGET ccd)

# One warning policy for every target of this project.
add_library(bullet_ext_warnings INTERFACE)
target_compile_options(bullet_ext_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion $<$<BOOL:${BULLET_EXT_WERROR}>:-Werror>)
if(BULLET_EXT_SANITIZERS)
  target_compile_options(bullet_ext_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(bullet_ext_warnings INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(bullet_ext)

if(BULLET_EXT_DEMOS OR BULLET_EXT_TESTS)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(CLI11 REQUIRED)
endif()
if(BULLET_EXT_DEMOS OR BULLET_EXT_TESTS)
  add_subdirectory(demos)
endif()
if(BULLET_EXT_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BULLET_EXT_BENCHMARKS)
  add_subdirectory(tests/benchmarks)
endif()
