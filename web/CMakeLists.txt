# web reaches the procedure engine only through the std::function hooks of ApiContext (filled
# in by app/), so it does not link fogrig::procedures: its tests build without the engine.
fogrig_add_library(web DEPS fogrig::storage OpenSSL::Crypto Boost::boost Threads::Threads nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog)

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
