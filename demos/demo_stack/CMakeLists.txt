add_executable(demo_stack main.cpp)
target_link_libraries(demo_stack PRIVATE run_scene_core CLI11::CLI11 bullet_ext_warnings)
install(TARGETS demo_stack RUNTIME DESTINATION bin)
