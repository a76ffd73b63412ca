add_executable(demo_bounce main.cpp)
target_link_libraries(demo_bounce PRIVATE run_scene_core CLI11::CLI11 bullet_ext_warnings)
install(TARGETS demo_bounce RUNTIME DESTINATION bin)
