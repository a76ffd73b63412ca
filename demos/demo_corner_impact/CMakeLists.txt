add_executable(demo_corner_impact main.cpp)
target_link_libraries(demo_corner_impact PRIVATE run_scene_core CLI11::CLI11 bullet_ext_warnings)
install(TARGETS demo_corner_impact RUNTIME DESTINATION bin)
