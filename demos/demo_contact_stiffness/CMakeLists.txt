add_executable(demo_contact_stiffness main.cpp)
target_link_libraries(demo_contact_stiffness PRIVATE bullet_ext::bullet_ext CLI11::CLI11 bullet_ext_warnings)
install(TARGETS demo_contact_stiffness RUNTIME DESTINATION bin)
