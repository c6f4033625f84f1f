# web reaches the procedure engine only through the std::function hooks of ApiContext (filled
# in by app/), so it does not link fogrig::procedures: its tests build without the engine.
fogrig_add_library(web DEPS fogrig::storage fogrig::export OpenSSL::SSL OpenSSL::Crypto Boost::boost Threads::Threads nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
  TEST_DEPS fogrig::web_testing)
# Test support (web/testing/, linked only by tests): a server on a real socket over a temp
# database, and a reader of the live stream.
fogrig_add_library(web_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/testing DEPS fogrig::web fogrig::storage_testing GTest::gtest)

# The OpenAPI document (docs/api/openapi.json) is compiled in, so the daemon serves the
# document of the code it runs wherever it is installed. Regenerated when the file changes.
set(fogrig_openapi_json ${PROJECT_SOURCE_DIR}/docs/api/openapi.json)
set(fogrig_openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/openapi_embedded.cpp)
add_custom_command(OUTPUT ${fogrig_openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${fogrig_openapi_json} -DOUT=${fogrig_openapi_cpp}
          -DSYMBOL=fogrig::web::detail::kOpenApiJson -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_text.cmake
  DEPENDS ${fogrig_openapi_json} ${CMAKE_CURRENT_SOURCE_DIR}/embed_text.cmake
  COMMENT "Embedding docs/api/openapi.json")
target_sources(fogrig_web PRIVATE ${fogrig_openapi_cpp})
target_compile_definitions(fogrig_web PRIVATE FOGRIG_VERSION="${PROJECT_VERSION}")

# The operator page (web/ui, docs/operator-page.md): `npm ci` into the build tree, then esbuild
# bundles the ES modules and uPlot into ${CMAKE_BINARY_DIR}/web/static (never the source tree).
# fogrig demo and fogrigd (when its config names no static_dir) serve that directory; without
# it they fall back to the placeholder page in web/static.
option(FOGRIG_WEB_UI "Build the operator page (needs node and npm)" ON)
set(fogrig_web_ui_dir "")
if(FOGRIG_WEB_UI)
  find_program(FOGRIG_NPM npm)
  find_program(FOGRIG_NODE node)
  if(NOT FOGRIG_NPM OR NOT FOGRIG_NODE)
    message(FATAL_ERROR "FOGRIG_WEB_UI: the operator page needs node and npm (not found). Install them "
                        "(scripts/install-deps: Debian's nodejs and npm packages) or configure with "
                        "-DFOGRIG_WEB_UI=OFF (the daemon then serves the placeholder page of web/static).")
  endif()
  set(ui_src ${CMAKE_CURRENT_SOURCE_DIR}/ui)
  set(npm_dir ${CMAKE_CURRENT_BINARY_DIR}/npm)
  set(fogrig_web_ui_dir ${CMAKE_BINARY_DIR}/web/static)
  set(FOGRIG_WEB_NODE_MODULES ${npm_dir}/node_modules CACHE INTERNAL "node_modules of the operator page")
  configure_file(${ui_src}/package.json ${npm_dir}/package.json COPYONLY)
  configure_file(${ui_src}/package-lock.json ${npm_dir}/package-lock.json COPYONLY)
  set(npm_stamp ${npm_dir}/node_modules/.package-lock.json)
  add_custom_command(OUTPUT ${npm_stamp}
    COMMAND ${FOGRIG_NPM} ci --no-audit --no-fund --prefer-offline --loglevel=error
    WORKING_DIRECTORY ${npm_dir}
    DEPENDS ${ui_src}/package.json ${ui_src}/package-lock.json
    COMMENT "npm ci (operator page: uPlot, esbuild, playwright-core)")
  file(GLOB ui_sources CONFIGURE_DEPENDS ${ui_src}/src/*.js ${ui_src}/src/*.css ${ui_src}/*.html)
  set(ui_outputs ${fogrig_web_ui_dir}/index.html ${fogrig_web_ui_dir}/app.js ${fogrig_web_ui_dir}/app.css)
  add_custom_command(OUTPUT ${ui_outputs}
    COMMAND ${FOGRIG_NODE} ${ui_src}/build.mjs --out ${fogrig_web_ui_dir} --node-modules ${npm_dir}/node_modules
    DEPENDS ${npm_stamp} ${ui_src}/build.mjs ${ui_sources}
    COMMENT "Building the operator page into ${fogrig_web_ui_dir}")
  add_custom_target(fogrig_web_ui ALL DEPENDS ${ui_outputs})
endif()
target_sources(fogrig_web PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/ui/static_dir.cpp)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/ui/static_dir.cpp PROPERTIES COMPILE_DEFINITIONS
  "FOGRIG_WEB_UI_DIR=\"${fogrig_web_ui_dir}\";FOGRIG_WEB_PLACEHOLDER_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/static\"")
