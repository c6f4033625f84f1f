#include "certificate/verify.hpp"

#include "storage/sample_digest.hpp"

namespace fogrig::certificate {

using nlohmann::json;

namespace {

// Finds the first floating-point number not written in its canonical spelling (the one
// nlohmann::json writes: the shortest that reads back to the same double). 17 significant
// digits can over-resolve a double, so "0.012400000000000003" may read back to the value
// written "0.012400000000000002": an altered digit that leaves the value, hence the signature,
// intact. Such a file is refused rather than verified.
struct NumberSpelling : nlohmann::json_sax<json> {
  std::string bad, canonical;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t v, const string_t& s) override {
    const std::string c = json(v).dump();
    if (c != s && bad.empty()) {
      bad = s;
      canonical = c;
    }
    return true;
  }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    return false;
  }
};

}  // namespace

json parse_certificate(std::string_view text) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    throw CertificateError(std::string("malformed certificate JSON: ") + e.what());
  }
  if (!doc.is_object()) throw CertificateError("malformed certificate JSON: not an object");
  NumberSpelling check;
  json::sax_parse(text, &check);
  if (!check.bad.empty())
    throw CertificateError("malformed certificate JSON: the number " + check.bad +
                           " is not written as fogrig writes it (" + check.canonical +
                           "): the file was edited");
  return doc;
}

VerifyOutcome verify_certificate(const json& doc, const storage::SampleReader* reader,
                                 const std::optional<PublicKey>& expected_key) {
  VerifyOutcome out;
  const std::string id =
      doc.is_object() && doc.contains("certificate_id") && doc.at("certificate_id").is_string()
          ? doc.at("certificate_id").get<std::string>()
          : "";
  if (id.empty()) throw CertificateError("certificate: certificate_id: missing or not a string");
  const SignatureCheck sig = verify_signature(doc, expected_key);
  out.details.push_back(sig.message);
  if (!sig.valid) {
    out.message = sig.message;
    return out;
  }
  std::size_t runs_checked = 0;
  if (reader) {
    const json* runs = nullptr;
    if (doc.contains("method") && doc.at("method").is_object() && doc.at("method").contains("runs"))
      runs = &doc.at("method").at("runs");
    if (!runs || !runs->is_array())
      throw CertificateError("certificate: method.runs: missing or not an array");
    for (std::size_t i = 0; i < runs->size(); ++i) {
      const json& r = (*runs)[i];
      const std::string key = "certificate: method.runs[" + std::to_string(i) + "]";
      if (!r.is_object() || !r.contains("id") || !r.at("id").is_number_integer())
        throw CertificateError(key + ".id: missing or not an integer");
      if (!r.contains("samples_sha256") || !r.at("samples_sha256").is_string())
        throw CertificateError(key + ".samples_sha256: missing or not a string");
      const auto run = r.at("id").get<std::int64_t>();
      const std::string want = r.at("samples_sha256").get<std::string>();
      std::string have;
      try {
        have = storage::run_samples_digest(*reader, run).sha256;
      } catch (const std::invalid_argument& e) {
        out.message = "run " + std::to_string(run) + ": " + e.what() +
                      " (the database does not hold the run's samples)";
        out.details.push_back(out.message);
        return out;
      }
      if (have != want) {
        out.message = "sample digest of run " + std::to_string(run) + " differs: certificate " + want +
                      ", database " + have;
        out.details.push_back(out.message);
        return out;
      }
      out.details.push_back("run " + std::to_string(run) + ": samples digest " + have.substr(0, 16) +
                            "… matches");
      ++runs_checked;
    }
  }
  out.ok = true;
  out.message = "verified: " + id + " (" + sig.message +
                (reader ? ", samples of " + std::to_string(runs_checked) + " run(s) unchanged"
                        : ", samples not checked: no --db") +
                ")";
  return out;
}

}  // namespace fogrig::certificate
