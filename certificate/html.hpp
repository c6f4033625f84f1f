// The certificate as one self-contained HTML page (no external resource; inline CSS and SVG).
//
// Printed (A4, CSS paged media), every page carries in its margin boxes the certificate id,
// "page i of n" and, for the virtual rig, the virtual-rig notice; on screen the same header
// stays at the top of the window. Sections in the order of the PDF (pdf.hpp). Input: the signed
// document of build_certificate + sign_document; missing optional fields print "—".
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace fogrig::certificate {

std::string render_html(const nlohmann::json& certificate);

// HTML text escaping (& < > " ').
std::string html_escape(const std::string& s);

}  // namespace fogrig::certificate
