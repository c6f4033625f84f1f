# Integration and end-to-end tests (real ptys, sockets, SQLite files, the CLI binaries).
file(GLOB integration_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# The HDF5 export read back with h5py (test/hdf5_dump.py; Debian's python3-h5py, which
# scripts/install-deps installs): the first python3 that imports h5py (Debian's, then PATH's).
set(FOGRIG_H5PY_PYTHON "")
find_program(FOGRIG_PATH_PYTHON3 python3)
foreach(py /usr/bin/python3 ${FOGRIG_PATH_PYTHON3})
  if(NOT FOGRIG_H5PY_PYTHON AND EXISTS ${py})
    execute_process(COMMAND ${py} -c "import h5py" RESULT_VARIABLE h5py_rc OUTPUT_QUIET ERROR_QUIET)
    if(h5py_rc EQUAL 0)
      set(FOGRIG_H5PY_PYTHON ${py})
    endif()
  endif()
endforeach()
if(FOGRIG_H5PY_PYTHON)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/hdf5_export_e2e_test.cpp PROPERTIES
    COMPILE_DEFINITIONS "FOGRIG_H5PY_PYTHON=\"${FOGRIG_H5PY_PYTHON}\"")
else()
  list(REMOVE_ITEM integration_sources ${CMAKE_CURRENT_SOURCE_DIR}/hdf5_export_e2e_test.cpp)
  message(WARNING "no python3 with h5py: the HDF5 export round-trip test is not registered "
                  "(scripts/install-deps installs Debian's python3-h5py)")
endif()
if(integration_sources)
  fogrig_add_tests(NAME integration_tests
    SOURCES ${integration_sources} ${CMAKE_CURRENT_SOURCE_DIR}/child_process.cpp
    LIBS fogrig::web fogrig::procedures fogrig::storage fogrig::sim fogrig::daq fogrig::storage_testing
         fogrig::web_testing fogrig::lab_testing)
  add_dependencies(integration_tests fogrig fogrigd)
endif()

# The operator page in a real browser (test/browser, docs/operator-page.md): Debian's chromium,
# headless, driven by playwright-core from the page's node_modules; label `browser`.
if(TARGET fogrig_web_ui)
  find_program(FOGRIG_CHROMIUM NAMES chromium chromium-browser)
  if(FOGRIG_CHROMIUM)
    add_test(NAME browser.operator_page
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/private_ptys.sh ${FOGRIG_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/operator_page.mjs
              --fogrig $<TARGET_FILE:fogrig> --static-dir ${CMAKE_BINARY_DIR}/web/static
              --node-modules ${FOGRIG_WEB_NODE_MODULES} --chromium ${FOGRIG_CHROMIUM}
              --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
    set_tests_properties(browser.operator_page PROPERTIES LABELS browser TIMEOUT 120)
    # The acceptance pages (units, a unit's trends, acceptances, fleet) against fogrigd on
    # `fogrig sim` with three units, a station key and a specs directory.
    add_test(NAME browser.acceptance_pages
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/private_ptys.sh ${FOGRIG_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/acceptance_pages.mjs
              --fogrig $<TARGET_FILE:fogrig> --fogrigd $<TARGET_FILE:fogrigd>
              --static-dir ${CMAKE_BINARY_DIR}/web/static
              --node-modules ${FOGRIG_WEB_NODE_MODULES} --chromium ${FOGRIG_CHROMIUM}
              --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
    set_tests_properties(browser.acceptance_pages PROPERTIES LABELS browser TIMEOUT 120)
    # The start form asking for the serial of a unit that gives no identity.
    add_test(NAME browser.unit_serial
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/private_ptys.sh ${FOGRIG_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/unit_serial.mjs
              --fogrig $<TARGET_FILE:fogrig> --fogrigd $<TARGET_FILE:fogrigd>
              --static-dir ${CMAKE_BINARY_DIR}/web/static
              --node-modules ${FOGRIG_WEB_NODE_MODULES} --chromium ${FOGRIG_CHROMIUM}
              --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
    set_tests_properties(browser.unit_serial PROPERTIES LABELS browser TIMEOUT 120)
  else()
    message(WARNING "chromium not found: the browser test of the operator page is not registered "
                    "(scripts/install-deps installs Debian's chromium)")
  endif()
endif()

# Load (issue 9): wrk against the API while fogrigd acquires 4 units of 200 Hz in real time
# (bench/load_bench.sh, 5 s per endpoint; 60 s with FOGRIG_LONG=1); fails on any lost frame,
# stream gap or non-2xx reply. Needs wrk (scripts/install-deps).
find_program(FOGRIG_WRK wrk)
if(FOGRIG_WRK)
  add_test(NAME load.four_units
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/private_ptys.sh ${PROJECT_SOURCE_DIR}/bench/load_bench.sh ${CMAKE_BINARY_DIR} ci 4)
  set_tests_properties(load.four_units PROPERTIES LABELS load TIMEOUT 600)
else()
  message(WARNING "wrk not found: the load test is not registered (scripts/install-deps installs it)")
endif()
