# GoogleTest suites: one executable per file, each test registered with CTest.
find_package(GTest REQUIRED)
include(GoogleTest)

# Shared helpers for the suites (random shapes and poses, counting allocator).
add_library(bullet_ext_testing STATIC testing/test_shapes.cpp testing/bullet_world.cpp testing/scratch_files.cpp)
target_include_directories(bullet_ext_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bullet_ext_testing PUBLIC bullet_ext::bullet_ext GTest::gtest PRIVATE bullet_ext_warnings)

function(bullet_ext_test name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE bullet_ext_testing GTest::gtest_main bullet_ext_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

bullet_ext_test(test_overlap3d)
bullet_ext_test(test_prism_overlap)
bullet_ext_test(test_overlap2d)
bullet_ext_test(test_contact)
bullet_ext_test(test_shapes)
bullet_ext_test(test_allocation)
bullet_ext_test(test_world)
bullet_ext_test(test_world_api)
bullet_ext_test(test_world_allocation)
bullet_ext_test(test_sphere)
bullet_ext_test(test_tessellation)
bullet_ext_test(test_mesh_solid)
bullet_ext_test(test_world_shapes)
bullet_ext_test(test_world_patches)

# Independent geometry oracle: qhull's halfspace intersection.
find_package(Qhull REQUIRED)
bullet_ext_test(test_qhull_oracle)
target_link_libraries(test_qhull_oracle PRIVATE Qhull::qhull_r)

# Normal continuity against Bullet's box-box and libccd's MPR.
bullet_ext_test(test_normal_continuity)
target_link_libraries(test_normal_continuity PRIVATE PkgConfig::CCD)

# The probe tool's command-line contract (runs the built contact_probe).
if(BULLET_EXT_DEMOS)
  bullet_ext_test(test_contact_probe)
  target_compile_definitions(test_contact_probe PRIVATE
    CONTACT_PROBE_PATH="$<TARGET_FILE:contact_probe>"
    PROBE_CASES_DIR="${PROJECT_SOURCE_DIR}/demos/cases")
  target_link_libraries(test_contact_probe PRIVATE nlohmann_json::nlohmann_json)
  add_dependencies(test_contact_probe contact_probe)
endif()

# The scene runner's command-line contract (runs the built run_scene on demos/scenes).
if(BULLET_EXT_DEMOS)
  bullet_ext_test(test_run_scene)
  target_compile_definitions(test_run_scene PRIVATE
    RUN_SCENE_PATH="$<TARGET_FILE:run_scene>"
    SCENES_DIR="${PROJECT_SOURCE_DIR}/demos/scenes")
  target_link_libraries(test_run_scene PRIVATE nlohmann_json::nlohmann_json)
  add_dependencies(test_run_scene run_scene)
endif()

# The libccd penetration kernels (MPR, GJK-EPA) on polyhedra.
bullet_ext_test(test_penetration)

# The headless demos: --help and a --quick run of each (runs the built binaries).
if(BULLET_EXT_DEMOS)
  bullet_ext_test(test_demos)
  target_compile_definitions(test_demos PRIVATE DEMOS_BIN_DIR="${PROJECT_BINARY_DIR}/demos")
  target_link_libraries(test_demos PRIVATE nlohmann_json::nlohmann_json)
  add_dependencies(test_demos demo_closed_path_2d demo_closed_path_3d demo_corner_impact demo_normal_sweep
                   demo_bounce demo_stack demo_pile demo_benchmark_scenes demo_pareto demo_stability)
endif()

# Where point methods fail: every method on each documented case (demos/demo_stability).
if(BULLET_EXT_DEMOS)
  add_subdirectory(stability)
endif()
