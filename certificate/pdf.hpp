// The certificate as a PDF drawn with cairo: A4 portrait, real text (DejaVu fonts embedded as
// subsets, so `pdftotext` reads it back), vector plots.
//
// Every page has the running header (the certificate id left, "page i of n" right), the
// virtual-rig notice below it when the runs were simulated, and a footer (title, station,
// software). Sections: summary, station, rig equipment, unit, method, conditions, results
// (a table repeated-header across pages, then one plot per group of same-unit results: each
// estimate with its ±U bar against its limits), decision rule, traceability, raw-data hashes,
// authorisation and signature. The pages are counted by a first drawing pass.
// Input: the signed document; missing optional fields print "—". Throws CertificateError when
// cairo fails. Thread-safe (no shared state).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace fogrig::certificate {

// The PDF file's bytes.
std::string render_pdf(const nlohmann::json& certificate);

}  // namespace fogrig::certificate
