# demo_tessellation: force error of tessellated smooth shapes against the exact shape, and cost.
add_executable(demo_tessellation main.cpp)
target_link_libraries(demo_tessellation PRIVATE bullet_ext::bullet_ext CLI11::CLI11 bullet_ext_warnings)
install(TARGETS demo_tessellation RUNTIME DESTINATION bin)
