// The daemon's acceptance and certificate hooks of the API (web::ApiHooks accept and
// certificate): POST /api/v1/acceptances runs service::run_acceptance on the daemon's database
// (whose lock the daemon holds, so the service takes none) with the station's equipment and
// sheets; the certificate routes issue with the station key. Service errors become HTTP errors
// (bad input: web::BadRequest naming the field; an unknown acceptance: web::NotFound "id").
#pragma once

#include "app/runtime/daemon.hpp"
#include "web/api.hpp"

namespace fogrig::app {

// Sets hooks.accept and hooks.fleet (app/runtime/fleet_report.hpp) always and hooks.certificate when
// options.station_key is given (the key is read now: a key that is not an Ed25519 private key throws
// std::invalid_argument naming station.key).
void add_acceptance_hooks(web::ApiHooks& hooks, const DaemonOptions& options);

}  // namespace fogrig::app
