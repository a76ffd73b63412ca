# demo_closed_path_2d / _3d: the work of three force laws around a closed path (paper §4.2).
add_executable(demo_closed_path_2d main_2d.cpp)
target_link_libraries(demo_closed_path_2d PRIVATE bullet_ext::bullet_ext CLI11::CLI11 bullet_ext_warnings)
target_include_directories(demo_closed_path_2d PRIVATE ${PROJECT_SOURCE_DIR}/demos/common)
add_executable(demo_closed_path_3d main_3d.cpp)
target_link_libraries(demo_closed_path_3d PRIVATE bullet_ext::bullet_ext CLI11::CLI11 bullet_ext_warnings)
target_include_directories(demo_closed_path_3d PRIVATE ${PROJECT_SOURCE_DIR}/demos/common)
install(TARGETS demo_closed_path_2d demo_closed_path_3d RUNTIME DESTINATION bin)
