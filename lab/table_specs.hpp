// The rig's tables as the push sends them (lab-internal): each table's columns in the lab's
// order with their kind and the rig's SELECT expression, its natural key, and whether its rows
// change after their insert; and the COPY text format's escapes. Pure: no I/O.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fogrig::lab {

enum class Kind { integer, text, blob };

struct Column {
  const char* name;  // in the lab's table
  Kind kind;
  const char* expr;  // in the rig's SELECT (nullptr: the same name)
};

struct TableSpec {
  const char* name;
  std::vector<Column> cols;
  std::vector<const char*> keys;  // natural key, after rig_id
  bool mutable_rows;              // DO UPDATE (changed rows) rather than DO NOTHING
};

// The tables in push order (a run before its rows). `results_have_stream`: the rig's results
// table has the `stream` column (a later rig schema); without it the lab gets 0.
std::vector<TableSpec> table_specs(bool results_have_stream);

// Appends a value in COPY's text format: backslash, tab, newline and carriage return escaped.
void append_text(std::string& out, std::string_view s);
// Appends bytes as a bytea literal in COPY's text format (\x then hex).
void append_hex(std::string& out, std::span<const std::uint8_t> b);

}  // namespace fogrig::lab
