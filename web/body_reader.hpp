// Internal to web/: a JSON request body read with core's strict reader (core/json_reader.hpp).
//
//   const auto answer = read_body(json_body(req), [](core::ObjectReader& rd) { ... });
//
// read(reader) runs on the body (an object: json_body checked it); a core::JsonFieldError it
// throws becomes a BadRequest naming the field: "unknown body field x", "x is required", "x must
// be a string", otherwise "x <problem>" (body_error, api_control.cpp). Other errors pass through.
#pragma once

#include <nlohmann/json.hpp>

#include "core/json_reader.hpp"
#include "web/errors.hpp"

namespace fogrig::web::detail {

BadRequest body_error(const core::JsonFieldError& e);

template <class F>
auto read_body(const nlohmann::json& body, F&& read) {
  try {
    core::ObjectReader r(body, "");
    return read(r);
  } catch (const core::JsonFieldError& e) {
    throw body_error(e);
  }
}

}  // namespace fogrig::web::detail
