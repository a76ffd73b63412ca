# bench_contact: our full contact (overlap + forces + contact point) against the narrow
# phases of Bullet, libccd, Box2D and (when installed) FCL, on the same poses.
#
#   cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release -DBULLET_EXT_BENCHMARKS=ON
#   cmake --build build-bench --target bench_contact
#   build-bench/tests/benchmarks/bench_contact --benchmark_repetitions=5 \
#       --benchmark_report_aggregates_only=true --benchmark_out=bench.json
#   python3 tests/benchmarks/ratio_table.py bench.json
find_package(benchmark REQUIRED)
find_package(box2d REQUIRED)
if(NOT TARGET PkgConfig::CCD)
  pkg_check_modules(CCD REQUIRED IMPORTED_TARGET ccd)
endif()

option(BULLET_EXT_BENCH_FCL "Add FCL to bench_contact when FCL is installed" ON)
if(BULLET_EXT_BENCH_FCL)
  find_package(fcl 0.6 QUIET)
endif()

add_executable(bench_contact bench_contact.cpp)
target_link_libraries(bench_contact PRIVATE
  bullet_ext::bullet_ext benchmark::benchmark PkgConfig::CCD box2d::box2d bullet_ext_warnings)
# Bullet's headers come in through bullet_ext's plain include path; list them again as SYSTEM
# here so that their own warnings stay out of -Werror builds of the benchmark.
target_include_directories(bench_contact SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS})
if(BULLET_EXT_BENCH_FCL AND fcl_FOUND)
  target_link_libraries(bench_contact PRIVATE fcl)
  target_compile_definitions(bench_contact PRIVATE BULLET_EXT_BENCH_FCL=1)
  message(STATUS "bench_contact: FCL ${fcl_VERSION} found, BM_FCL/* enabled")
endif()

# bench_world: a 1000-box pile per step, volume and penetration methods against Bullet.
#   build-bench/tests/benchmarks/bench_world --benchmark_counters_tabular=true
add_executable(bench_world bench_world.cpp)
target_link_libraries(bench_world PRIVATE bullet_ext::bullet_ext benchmark::benchmark bullet_ext_warnings)
target_include_directories(bench_world SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS})

# bench_shapes: spheres against Bullet's sphere-sphere algorithm and our box-box, and
# tessellated cylinder pairs, in one run.
#   build-bench/tests/benchmarks/bench_shapes --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
add_executable(bench_shapes bench_shapes.cpp)
target_link_libraries(bench_shapes PRIVATE bullet_ext::bullet_ext benchmark::benchmark bullet_ext_warnings)
target_include_directories(bench_shapes SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS})
