add_executable(demo_pile main.cpp)
target_link_libraries(demo_pile PRIVATE run_scene_core CLI11::CLI11 bullet_ext_warnings)
install(TARGETS demo_pile RUNTIME DESTINATION bin)
