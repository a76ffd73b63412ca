# contact_probe: the contact model on pairs of bodies from a JSON case file, JSON Lines out.
add_executable(contact_probe main.cpp probe.cpp json_text.cpp)
target_compile_definitions(contact_probe PRIVATE CONTACT_PROBE_VERSION="${PROJECT_VERSION}")
target_link_libraries(contact_probe PRIVATE bullet_ext::bullet_ext nlohmann_json::nlohmann_json
                      CLI11::CLI11 bullet_ext_warnings)
install(TARGETS contact_probe RUNTIME DESTINATION bin)
