# The stability cases, shared by demo_stability (the table) and tests/stability (the suite).
add_library(stability_cases STATIC stability_cases.cpp)
target_include_directories(stability_cases PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stability_cases PUBLIC run_scene_core PRIVATE bullet_ext_warnings)
add_executable(demo_stability main.cpp)
target_link_libraries(demo_stability PRIVATE stability_cases CLI11::CLI11 bullet_ext_warnings)
install(TARGETS demo_stability RUNTIME DESTINATION bin)
