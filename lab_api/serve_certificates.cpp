// The certificate routes of `fogrig lab serve` (docs/lab.md "Certificates"): the certificates a
// rig issued, pushed with its database, served again as the rig serves them
// (GET /api/v1/acceptances/{id}/certificates and /api/v1/certificates/{certificate_id}.*): the
// JSON the rig handed out byte for byte, the HTML and PDF drawn from it by the rig's renderers.
// The lab holds no station key and never signs: a certificate the rig has not issued is not here.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "lab_api/serve_routes.hpp"
#include "service/certificate_service.hpp"
#include "web/api.hpp"

namespace fogrig::lab_api::detail {

void add_certificate_routes(web::Router& router, ReaderPool& pool) {
  using web::PathParams;
  using web::Request;
  using web::Response;
  router.add(
      "GET", "/api/v1/rigs/{rig}/acceptances/{id}/certificates",
      [&pool](const Request& req, const PathParams& p) {
        req.query.only_keys({});
        const auto rig = rig_param(p);
        const auto id = p.id("id");
        const auto issued = pool.with([&](const lab::LabReader& r) {
          if (!r.get_acceptance(rig, id)) {
            require_rig(r, rig);
            throw web::NotFound(fmt::format("acceptance {} of rig '{}' does not exist", id, rig), "id");
          }
          return r.certificates(rig, id);
        });
        return Response::json(
            {{"rig", rig}, {"certificates", service::certificate_list_json(issued)}, {"issuing", false}});
      });
  for (const char* format : {"json", "html", "pdf"}) {
    router.add("GET", fmt::format("/api/v1/rigs/{{rig}}/certificates/{{certificate_id}}.{}", format),
               [&pool, name = std::string(format)](const Request& req, const PathParams& p) {
                 req.query.only_keys({});
                 const auto rig = rig_param(p);
                 const auto& cid = p.str("certificate_id");
                 auto stored = pool.with([&](const lab::LabReader& r) {
                   auto c = r.certificate(rig, cid);
                   if (!c) {
                     require_rig(r, rig);
                     throw web::NotFound(
                         fmt::format("rig '{}' issued no certificate {}", rig, cid.substr(0, 120)),
                         "certificate_id");
                   }
                   return std::move(*c);
                 });
                 const auto f = *service::certificate_format(name);
                 std::string body;
                 try {
                   body = service::render_stored_certificate(stored.document, f);
                 } catch (const certificate::CertificateError& e) {
                   throw web::Conflict(fmt::format("certificate {} of rig '{}': {}", cid, rig, e.what()));
                 }
                 return web::certificate_response(
                     {stored.certificate_id, service::content_type(f), std::move(body)}, name);
               });
  }
}

}  // namespace fogrig::lab_api::detail
