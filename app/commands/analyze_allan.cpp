// fogrig analyze allan --input FILE.csv --rate-hz R [--unit dph|dps|rads] [--columns a,b,…]
//                      [--taus octave|decade|all|<τ1,τ2,…>] [--json]
// Overlapping Allan deviation with 68.3 % confidence intervals and the IEEE-952 coefficients
// (GLS on the AVAR estimates' full covariance, terms chosen by AIC, a standard error and a 95 %
// upper bound for every coefficient) of every rate column of a CSV (architecture.md, command-line contract).
// The columns by their names (daq/csv_columns.hpp): fogrig's own CSVs give their rates with units
// (`g1_dps` → converted to --unit; `a1_mps2` → ADEV in m/s², no gyro coefficients), bare columns
// are in --unit, and index, counter, time, temperature and status columns are left out. A column
// that cannot be analysed (constant, too short) is reported by name and the others analysed.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string_view>
#include <thread>
#include <vector>

#include "app/commands/registry.hpp"
#include "core/units.hpp"
#include "daq/csv_columns.hpp"
#include "daq/csv_table.hpp"
#include "procedures/pipelines/allan.hpp"
#include "procedures/pipelines/noise.hpp"

namespace fogrig::app {
namespace {

struct AllanArgs {
  std::string input;
  double rate_hz = 0.0;
  std::string unit = "dph";
  std::string taus = "octave";
  std::vector<std::string> columns;  // --columns: only these (by header name)
  bool json = false;
};

// The header row of the file (the first line that is not blank or a '#' comment).
std::vector<std::string> header_names(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw CommandError("cannot open --input '" + path + "'");
  std::string line;
  while (std::getline(f, line)) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    return daq::split_csv_header(line);
  }
  throw CommandError(path + ": no header row (expected column names, e.g. t_s,g1,g2)");
}

// A column the file holds and the command analyses: its unit and its factor to the output unit.
struct RateColumn {
  std::string name;
  bool accel = false;  // m/s²: ADEV in m/s², no gyro coefficients
  double scale = 1.0;  // column value × scale = output unit (--unit for gyros, m/s² for accelerometers)
};

// The columns to analyse and those to skip, from the header, --columns and --unit.
std::vector<RateColumn> pick_columns(const std::string& input, const std::vector<std::string>& names,
                                     const AllanArgs& a, double unit_rads, std::vector<std::string>& skip) {
  std::vector<RateColumn> picked;
  std::vector<std::string> ignored;
  auto take = [&](const std::string& name, bool asked) {
    const daq::CsvColumnKind k = daq::classify_csv_column(name);
    if (k.role == daq::CsvColumnRole::ignored) {
      if (asked)
        throw CommandError("--columns " + name + ": not a rate column (" + k.unit + ", by its name)");
      ignored.push_back(name);
      return false;
    }
    RateColumn c{name, k.role == daq::CsvColumnRole::accel, 1.0};
    if (k.role == daq::CsvColumnRole::gyro) c.scale = k.to_si / unit_rads;
    picked.push_back(c);
    return true;
  };
  if (a.columns.empty()) {
    for (const auto& n : names) take(n, false);
  } else {
    for (const auto& want : a.columns) {
      if (std::find(names.begin(), names.end(), want) == names.end()) {
        std::string have;
        for (const auto& n : names) have += (have.empty() ? "" : ", ") + n;
        std::string why = "--columns ";
        why += want;
        why += ": no such column in ";
        why += input;
        why += " (columns: ";
        why += have;
        why += ")";
        throw CommandError(why);
      }
      take(want, true);
    }
  }
  // In the file's order, whatever the order of --columns.
  auto position = [&](const RateColumn& c) {
    return std::find(names.begin(), names.end(), c.name) - names.begin();
  };
  std::stable_sort(picked.begin(), picked.end(),
                   [&](const RateColumn& x, const RateColumn& y) { return position(x) < position(y); });
  for (const auto& n : names) {
    bool kept = false;
    for (const auto& c : picked) kept = kept || c.name == n;
    if (!kept) skip.push_back(n);
  }
  if (picked.empty()) {
    std::string list;
    for (const auto& n : ignored) list += (list.empty() ? "" : ", ") + n;
    throw CommandError(input + ": no rate column (left out by their names: " + list +
                       "; name rates like g1_dps, or give bare columns with --unit)");
  }
  return picked;
}

double unit_to_rads(const std::string& unit) {
  if (unit == "dph") return units::dph_to_rads(1.0);
  if (unit == "dps") return units::dps_to_rads(1.0);
  if (unit == "rads") return 1.0;
  throw CommandError("unknown --unit '" + unit + "' (use dph, dps or rads)");
}

nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

int run_allan(const AllanArgs& a) {
  const double to_rads = unit_to_rads(a.unit);
  if (!(a.rate_hz > 0.0) || !std::isfinite(a.rate_hz))
    throw CommandError("--rate-hz must be a positive number");
  pipelines::AllanOptions opt;
  try {
    opt.taus = pipelines::TauSpec::parse(a.taus);
  } catch (const std::invalid_argument& e) {
    throw CommandError(std::string("--") + e.what());
  }
  const std::vector<std::string> names = header_names(a.input);
  std::vector<std::string> skip;
  const std::vector<RateColumn> wanted = pick_columns(a.input, names, a, to_rads, skip);
  daq::CsvTable table;
  try {
    // Only the analysed columns are kept (the others are checked as numbers, then dropped).
    table = daq::read_csv_file(a.input, daq::CsvReadOptions{0, skip});
  } catch (const daq::CsvError& e) {
    if (e.kind() == daq::CsvError::Kind::cannot_open)
      throw CommandError("cannot open --input '" + a.input + "'");
    throw CommandError(a.input + ": " + e.what());
  }
  // The rate columns, each analysed on its own thread (the machine's cores shared out: with
  // fewer channels than cores, each channel's kernel also splits over threads). A column that
  // is too short or constant is reported and left out.
  std::vector<std::size_t> rate_columns;
  std::vector<RateColumn> kinds;
  nlohmann::json skipped = nlohmann::json::array();
  for (const RateColumn& want : wanted) {
    const std::size_t c = table.find(want.name);
    if (c == daq::CsvTable::npos) continue;
    daq::CsvColumn& y = table.columns[c];
    if (y.size() < 3) {
      skipped.push_back(
          {{"name", want.name}, {"reason", "too short: " + std::to_string(y.size()) + " rows (need ≥ 3)"}});
      continue;
    }
    if (std::all_of(y.begin(), y.end(), [&](double v) { return v == y.front(); })) {
      skipped.push_back({{"name", want.name},
                         {"reason", "constant: every one of its " + std::to_string(y.size()) + " values is " +
                                        nlohmann::json(y.front()).dump()}});
      continue;
    }
    if (want.scale != 1.0)
      for (double& v : y) v *= want.scale;
    rate_columns.push_back(c);
    kinds.push_back(want);
  }
  struct ChannelResult {
    pipelines::AllanCurve curve;                   // input unit, the --taus set
    std::optional<pipelines::CoefficientFit> fit;  // SI
  };
  std::vector<ChannelResult> results(rate_columns.size());
  const int cores = core::hardware_threads();
  const std::size_t workers = std::min<std::size_t>(rate_columns.size(), static_cast<std::size_t>(cores));
  core::ThreadExecutor per_channel(workers == 0 ? 1 : std::max(1, cores / static_cast<int>(workers)));
  pipelines::AllanOptions channel_opt = opt;
  channel_opt.executor = &per_channel;
  auto analyse = [&](std::size_t k) {
    const daq::CsvColumn& y = table.columns[rate_columns[k]];
    ChannelResult& r = results[k];
    r.curve = pipelines::overlapping_adev(y, a.rate_hz, channel_opt);
    // Coefficients always from the octave curve (a sparse or dense --taus list must not change
    // them), scaled to rad/s: every term is linear in the rate unit.
    pipelines::AllanOptions octave;
    octave.executor = &per_channel;
    pipelines::AllanCurve si = opt.taus.kind == pipelines::TauSpec::Kind::octave
                                   ? r.curve
                                   : pipelines::overlapping_adev(y, a.rate_hz, octave);
    for (auto& p : si.points) {
      p.adev *= to_rads;
      p.ci_lo *= to_rads;
      p.ci_hi *= to_rads;
    }
    // K from the block-mean REML of the column itself (its unit times to_rads: rad/s).
    if (si.points.size() >= 2 && !kinds[k].accel)
      r.fit = pipelines::fit_noise_model(si, std::span<const double>(y.data(), y.size()), a.rate_hz, to_rads);
  };
  {
    std::atomic<std::size_t> next{0};
    std::vector<std::exception_ptr> errors(rate_columns.size());
    auto loop = [&] {
      for (std::size_t k; (k = next.fetch_add(1)) < rate_columns.size();) {
        try {
          analyse(k);
        } catch (...) {
          errors[k] = std::current_exception();
        }
      }
    };
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < workers; ++t) pool.emplace_back(loop);
    loop();
    for (auto& t : pool) t.join();
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);  // the first failing channel in column order
  }
  nlohmann::json channels = nlohmann::json::array();
  for (std::size_t k = 0; k < rate_columns.size(); ++k) {
    const pipelines::AllanCurve& curve = results[k].curve;
    nlohmann::json coeff = nullptr, coeff_se = nullptr, upper = nullptr, resolved = nullptr, model = nullptr;
    if (const auto& f = results[k].fit) {
      static constexpr const char* kKeys[pipelines::kNoiseTerms] = {"Q_arcsec", "N_deg_rth", "B_dph",
                                                                    "K_dph_rth", "R_dph_h"};
      const pipelines::NoiseCoefficients v = pipelines::to_report_units(f->value),
                                         se = pipelines::to_report_units(f->std_error),
                                         up = pipelines::to_report_units(f->upper_95);
      coeff = coeff_se = upper = resolved = nlohmann::json::object();
      for (int t = 0; t < pipelines::kNoiseTerms; ++t) {
        coeff[kKeys[t]] = finite_or_null(v.get(t));
        coeff_se[kKeys[t]] = finite_or_null(se.get(t));
        upper[kKeys[t]] = finite_or_null(up.get(t));
        resolved[kKeys[t]] = f->is_resolved(t);
      }
      nlohmann::json alternatives = nlohmann::json::array();
      for (std::size_t i = 1; i < f->models.size() && alternatives.size() < 4; ++i)
        alternatives.push_back({{"terms", pipelines::terms_label(f->models[i].terms)},
                                {"delta_aic", f->models[i].aic - f->aic}});
      model = {{"kept", pipelines::terms_label(f->kept)},
               {"aic", f->aic},
               {"chi2_per_dof", f->chi2_per_dof},
               {"alternatives", std::move(alternatives)},
               {"k_method", f->k_method}};
    }
    nlohmann::json ch = {{"name", table.names[rate_columns[k]]}, {"unit", kinds[k].accel ? "mps2" : a.unit}};
    std::vector<double> tau, adev, lo, hi;
    std::vector<std::int64_t> n;
    for (const auto& p : curve.points) {
      tau.push_back(p.tau_s);
      adev.push_back(p.adev);
      n.push_back(p.n);
      lo.push_back(p.ci_lo);
      hi.push_back(p.ci_hi);
    }
    ch["tau_s"] = tau;
    ch["adev"] = adev;
    ch["n"] = n;
    ch["ci_lo"] = lo;
    ch["ci_hi"] = hi;
    ch["coefficients"] = coeff;
    ch["coefficients_std_error"] = coeff_se;
    ch["upper_95"] = upper;
    ch["resolved"] = resolved;
    ch["model"] = model;
    channels.push_back(std::move(ch));
  }
  if (channels.empty()) {
    std::string why;
    for (const auto& sk : skipped)
      why +=
          (why.empty() ? "" : "; ") + sk["name"].get<std::string>() + ": " + sk["reason"].get<std::string>();
    throw CommandError(a.input + ": no column could be analysed (" + why + ")");
  }
  if (a.json) {
    std::cout << nlohmann::json{{"unit", a.unit},
                                {"rate_hz", a.rate_hz},
                                {"channels", channels},
                                {"skipped", skipped}}
                     .dump()
              << "\n";
    return 0;
  }
  for (const auto& sk : skipped)
    std::printf("column %s not analysed: %s\n\n", sk["name"].get<std::string>().c_str(),
                sk["reason"].get<std::string>().c_str());
  for (const auto& ch : channels) {
    std::printf("channel %s (adev in %s, 68.3 %% interval)\n%12s %14s %14s %14s %10s\n",
                ch["name"].get<std::string>().c_str(), ch["unit"].get<std::string>().c_str(), "tau_s", "adev",
                "ci_lo", "ci_hi", "n");
    for (std::size_t k = 0; k < ch["tau_s"].size(); ++k)
      std::printf("%12.6g %14.6g %14.6g %14.6g %10lld\n", ch["tau_s"][k].get<double>(),
                  ch["adev"][k].get<double>(), ch["ci_lo"][k].get<double>(), ch["ci_hi"][k].get<double>(),
                  static_cast<long long>(ch["n"][k].get<std::int64_t>()));
    if (!ch["coefficients"].is_null()) {
      static constexpr const char* kRows[][3] = {{"Q", "Q_arcsec", "arcsec"},
                                                 {"N", "N_deg_rth", "deg/rth"},
                                                 {"B", "B_dph", "deg/h"},
                                                 {"K", "K_dph_rth", "deg/h/rth"},
                                                 {"R", "R_dph_h", "deg/h/h"}};
      auto num = [](const nlohmann::json& j) { return j.is_number() ? j.get<double>() : std::nan(""); };
      std::printf("  model %s (AIC)\n", ch["model"]["kept"].get<std::string>().c_str());
      for (const auto& row : kRows) {
        const double v = num(ch["coefficients"][row[1]]), se = num(ch["coefficients_std_error"][row[1]]);
        if (ch["resolved"][row[1]].get<bool>())
          std::printf("  %s %.4g ± %.2g %s\n", row[0], v, se, row[2]);
        else
          std::printf("  %s not resolved (< %.2g) %s\n", row[0], num(ch["upper_95"][row[1]]), row[2]);
      }
      std::printf("\n");
    }
  }
  return 0;
}

CommandAction setup_analyze_allan(CLI::App& sub) {
  auto args = std::make_shared<AllanArgs>();
  sub.add_option(
         "--input", args->input,
         "CSV with a header row: rate columns by name and unit (g1_dps, a1_mps2) or bare (in --unit); "
         "index, counter, time, temperature and status columns are left out")
      ->required();
  sub.add_option("--rate-hz", args->rate_hz, "sample rate, Hz")->required();
  sub.add_option("--unit", args->unit,
                 "unit of the bare rate columns and of the gyros' ADEV: dph (default), dps or rads");
  sub.add_option("--columns", args->columns, "only these columns (header names, comma-separated)")
      ->delimiter(',');
  sub.add_option("--taus", args->taus, "octave (default), decade, all, or a list of τ in seconds: 1,10,100");
  sub.add_flag("--json", args->json, "print JSON instead of a table");
  return [args] { return run_allan(*args); };
}

}  // namespace

FOGRIG_COMMAND("analyze/allan", "Overlapping Allan deviation and IEEE-952 noise coefficients of a rate CSV",
               setup_analyze_allan);

}  // namespace fogrig::app
