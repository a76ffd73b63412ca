add_executable(demo_normal_sweep main.cpp)
target_link_libraries(demo_normal_sweep PRIVATE bullet_ext::bullet_ext CLI11::CLI11 bullet_ext_warnings)
target_include_directories(demo_normal_sweep PRIVATE ${PROJECT_SOURCE_DIR}/demos/common)
install(TARGETS demo_normal_sweep RUNTIME DESTINATION bin)
