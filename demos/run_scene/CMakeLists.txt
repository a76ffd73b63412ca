# run_scene: a JSON scene in a Bullet world with the volume contact model, the penetration
# penalty or Bullet's own contacts; the energy ledger as CSV, a JSON summary on stdout.
# It reads JSON through contact_probe's positioned parser (line and column of errors).
#
# run_scene_core is the scene parser and runner as a library: the demos build their scenes
# as JSON documents and run them through it (runner.h, RunHooks).
add_library(run_scene_core STATIC scene.cpp mass_properties.cpp runner.cpp
            ${PROJECT_SOURCE_DIR}/demos/contact_probe/json_text.cpp)
target_include_directories(run_scene_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/demos/contact_probe ${PROJECT_SOURCE_DIR}/demos/common)
target_link_libraries(run_scene_core PUBLIC bullet_ext::bullet_ext nlohmann_json::nlohmann_json
                      PRIVATE bullet_ext_warnings)

add_executable(run_scene main.cpp)
target_compile_definitions(run_scene PRIVATE RUN_SCENE_VERSION="${PROJECT_VERSION}")
target_link_libraries(run_scene PRIVATE run_scene_core CLI11::CLI11 bullet_ext_warnings)
install(TARGETS run_scene RUNTIME DESTINATION bin)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/demos/scenes/ DESTINATION share/bullet_ext/scenes
        FILES_MATCHING PATTERN "*.json")
