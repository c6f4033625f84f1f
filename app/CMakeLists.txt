# The mains stay thin: command parsing and wiring; the work lives in the libraries.
# An OBJECT library: every command file is linked, so its static registration runs.
file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/runtime/*.cpp)
file(GLOB command_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*_test.cpp)
if(command_tests)
  list(REMOVE_ITEM command_sources ${command_tests})
endif()
add_library(fogrig_app_commands OBJECT ${command_sources})
add_library(fogrig::app_commands ALIAS fogrig_app_commands)
target_link_libraries(fogrig_app_commands PUBLIC fogrig::options fogrig::web fogrig::procedures fogrig::sim
  fogrig::storage fogrig::daq fogrig::rig fogrig::pipelines fogrig::orbital_sim fogrig::certificate fogrig::acceptance fogrig::export
  fogrig::service fogrig::lab fogrig::lab_api CLI11::CLI11)
add_executable(fogrig fogrig_main.cpp)
target_link_libraries(fogrig PRIVATE fogrig::app_commands)
add_executable(fogrigd fogrigd_main.cpp)
target_link_libraries(fogrigd PRIVATE fogrig::app_commands)
fogrig_speed_up(fogrig_app_commands app)  # precompiled Beast/Asio, json, CLI11 (cmake/build_speed.cmake)

# What `fogrig demo` needs, and all scripts/demo builds: the two programs and the operator page.
add_custom_target(fogrig_programs)
add_dependencies(fogrig_programs fogrig fogrigd)
if(TARGET fogrig_web_ui)
  add_dependencies(fogrig_programs fogrig_web_ui)
endif()
