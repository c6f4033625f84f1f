# Integration and end-to-end tests (real ptys, sockets, SQLite files, the CLI binaries).
file(GLOB integration_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(integration_sources)
  fogrig_add_tests(NAME integration_tests
    SOURCES ${integration_sources} ${CMAKE_CURRENT_SOURCE_DIR}/child_process.cpp
    LIBS fogrig::web fogrig::procedures fogrig::storage fogrig::sim fogrig::daq)
  add_dependencies(integration_tests fogrig fogrigd)
  target_compile_definitions(integration_tests PRIVATE
    FOGRIG_CLI="$<TARGET_FILE:fogrig>" FOGRIGD="$<TARGET_FILE:fogrigd>")
endif()

# The operator page in a real browser (test/browser, docs/operator-page.md): Debian's chromium,
# headless, driven by playwright-core from the page's node_modules; label `browser`.
if(TARGET fogrig_web_ui)
  find_program(FOGRIG_CHROMIUM NAMES chromium chromium-browser)
  if(FOGRIG_CHROMIUM)
    add_test(NAME browser.operator_page
      COMMAND ${FOGRIG_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/operator_page.mjs
              --fogrig $<TARGET_FILE:fogrig> --static-dir ${CMAKE_BINARY_DIR}/web/static
              --node-modules ${FOGRIG_WEB_NODE_MODULES} --chromium ${FOGRIG_CHROMIUM}
              --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
    set_tests_properties(browser.operator_page PROPERTIES LABELS browser TIMEOUT 120)
  else()
    message(WARNING "chromium not found: the browser test of the operator page is not registered "
                    "(scripts/install-deps installs Debian's chromium)")
  endif()
endif()
