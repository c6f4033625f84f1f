#include "lab/table_specs.hpp"

namespace fogrig::lab {

std::vector<TableSpec> table_specs(bool results_have_stream) {
  using K = Kind;
  std::vector<TableSpec> t;
  t.push_back({"runs",
               {{"id", K::integer, nullptr},
                {"procedure", K::text, nullptr},
                {"params", K::text, nullptr},
                {"plan", K::text, nullptr},
                {"rig_config", K::text, nullptr},
                {"sim_config", K::text, nullptr},
                {"status", K::text, nullptr},
                {"created_at", K::text, nullptr},
                {"started_at", K::text, nullptr},
                {"ended_at", K::text, nullptr},
                {"operator", K::text, nullptr},
                {"reason", K::text, nullptr},
                {"progress", K::text, nullptr}},
               {"id"},
               true});
  t.push_back({"segments",
               {{"id", K::integer, nullptr},
                {"run_id", K::integer, nullptr},
                {"stream", K::integer, nullptr},
                {"label", K::text, nullptr},
                {"kind", K::text, nullptr},
                {"first_sample", K::integer, nullptr},
                {"last_sample", K::integer, nullptr},
                {"conditions", K::text, nullptr}},
               {"id"},
               true});
  t.push_back(
      {"streams",
       {{"run_id", K::integer, nullptr}, {"stream", K::integer, nullptr}, {"layout", K::text, nullptr}},
       {"run_id", "stream"},
       true});
  t.push_back({"units",
               {{"serial", K::text, nullptr},
                {"part_number", K::text, nullptr},
                {"unit_type", K::text, nullptr},
                {"hardware_revision", K::text, nullptr},
                {"firmware", K::text, nullptr},
                {"first_seen", K::text, nullptr},
                {"last_seen", K::text, nullptr}},
               {"serial"},
               true});
  t.push_back({"run_units",
               {{"run_id", K::integer, nullptr},
                {"stream", K::integer, nullptr},
                {"serial", K::text, nullptr},
                {"unit_name", K::text, nullptr},
                {"source", K::text, nullptr}},
               {"run_id", "stream"},
               true});
  t.push_back({"events",
               {{"id", K::integer, nullptr},
                {"run_id", K::integer, nullptr},
                {"time", K::text, nullptr},
                {"sample", K::integer, nullptr},
                {"level", K::text, nullptr},
                {"source", K::text, nullptr},
                {"message", K::text, nullptr},
                {"data", K::text, nullptr}},
               {"id"},
               false});
  t.push_back({"results",
               {{"id", K::integer, nullptr},
                {"run_id", K::integer, nullptr},
                {"pipeline", K::text, nullptr},
                {"version", K::integer, nullptr},
                {"result", K::text, nullptr},
                {"created_at", K::text, nullptr},
                {"stream", K::integer, results_have_stream ? nullptr : "0"}},
               {"id"},
               false});
  t.push_back({"acceptances",
               {{"id", K::integer, nullptr},
                {"created_at", K::text, nullptr},
                {"unit_serial", K::text, nullptr},
                {"spec_name", K::text, nullptr},
                {"spec_version", K::text, nullptr},
                {"spec_sha256", K::text, nullptr},
                {"spec", K::text, nullptr},
                {"decision_rule", K::text, nullptr},
                {"outcome", K::text, nullptr},
                {"runs", K::text, nullptr},
                {"record", K::text, nullptr},
                {"authorised_by", K::text, nullptr}},
               {"id"},
               false});
  t.push_back({"certificates",
               {{"id", K::integer, nullptr},
                {"certificate_id", K::text, nullptr},
                {"acceptance_id", K::integer, nullptr},
                {"issued_at", K::text, nullptr},
                {"document", K::text, nullptr}},
               {"id"},
               false});
  t.push_back({"sample_chunks",
               {{"run_id", K::integer, "c.run_id"},
                {"stream", K::integer, "c.stream"},
                {"first_index", K::integer, "c.first_index"},
                {"last_index", K::integer, "c.last_index"},
                {"count", K::integer, "c.count"},
                {"encoding", K::integer, "c.encoding"},
                {"summary", K::blob, "c.summary"},
                {"data", K::blob, "c.data"},
                {"run_month", K::text, "substr(r.created_at, 1, 7) || '-01'"},
                {"rig_chunk_id", K::integer, "c.id"}},
               {"run_id", "stream", "first_index", "run_month"},
               true});
  return t;
}

void append_text(std::string& out, std::string_view s) {
  for (const char ch : s) {
    switch (ch) {
      case '\\':
        out += "\\\\";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        out += ch;
    }
  }
}

void append_hex(std::string& out, std::span<const std::uint8_t> b) {
  static constexpr char kHex[] = "0123456789abcdef";
  out += "\\\\x";
  const std::size_t at = out.size();
  out.resize(at + 2 * b.size());
  char* p = out.data() + at;
  for (const std::uint8_t v : b) {
    *p++ = kHex[v >> 4];
    *p++ = kHex[v & 15];
  }
}

}  // namespace fogrig::lab
