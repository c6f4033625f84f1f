# The station's services over the run database: an acceptance (select the unit's runs, load
# them, check the sheet and the equipment, assess, store) and a certificate (the record joined
# with the station, signed, rendered). One implementation for `fogrig accept` / `fogrig
# certificate`, the daemon's HTTP routes and the demo; the web layer reaches it through hooks.
fogrig_add_library(service DEPS fogrig::acceptance fogrig::certificate fogrig::storage
  nlohmann_json::nlohmann_json fmt::fmt
  TEST_DEPS fogrig::storage_testing)
# The shipped sheets (specs/), the daemon's default acceptance.specs_dir (a file of its own: a
# path in a definition keeps a unit out of the unity units and of the cache across clones).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/shipped_specs.cpp PROPERTIES
  COMPILE_DEFINITIONS "FOGRIG_SPECS_DIR=\"${PROJECT_SOURCE_DIR}/specs\"")
