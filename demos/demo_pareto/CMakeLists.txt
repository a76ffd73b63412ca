add_executable(demo_pareto main.cpp)
target_link_libraries(demo_pareto PRIVATE run_scene_core CLI11::CLI11 bullet_ext_warnings)
install(TARGETS demo_pareto RUNTIME DESTINATION bin)
