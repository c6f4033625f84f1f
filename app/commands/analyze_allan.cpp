// fogrig analyze allan --input FILE.csv --rate-hz R [--unit dph|dps|rads]
//                      [--taus octave|decade|all|<τ1,τ2,…>] [--json]
// Overlapping Allan deviation with 68.3 % confidence intervals and the IEEE-952 coefficients
// (GLS on the AVAR estimates' full covariance, terms chosen by AIC, a standard error and a 95 %
// upper bound for every coefficient) of every rate column of a CSV (architecture.md, command-line contract).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

#include "app/commands/registry.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/allan.hpp"
#include "procedures/pipelines/csv_table.hpp"
#include "procedures/pipelines/noise.hpp"

namespace fogrig::app {
namespace {

struct AllanArgs {
  std::string input;
  double rate_hz = 0.0;
  std::string unit = "dph";
  std::string taus = "octave";
  bool json = false;
};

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
  pipelines::CsvTable table;
  try {
    // The time column is checked but not kept: the rate is given, and 58 MB less is written.
    table = pipelines::read_csv_file(a.input, pipelines::CsvReadOptions{0, {"t_s", "time"}});
  } catch (const pipelines::CsvError& e) {
    if (e.kind() == pipelines::CsvError::Kind::cannot_open)
      throw CommandError("cannot open --input '" + a.input + "'");
    throw CommandError(a.input + ": " + e.what());
  }
  // The rate columns, each analysed on its own thread (the machine's cores shared out: with
  // fewer channels than cores, each channel's kernel also splits over threads).
  std::vector<std::size_t> rate_columns;
  for (std::size_t c = 0; c < table.names.size(); ++c) {
    const std::string& name = table.names[c];
    if (table.columns[c].size() < 3)
      throw CommandError(a.input + ": column '" + name + "' has " + std::to_string(table.columns[c].size()) +
                         " rows (need ≥ 3)");
    rate_columns.push_back(c);
  }
  struct ChannelResult {
    pipelines::AllanCurve curve;                   // input unit, the --taus set
    std::optional<pipelines::CoefficientFit> fit;  // SI
  };
  std::vector<ChannelResult> results(rate_columns.size());
  const int cores = pipelines::allan_threads(0);
  const std::size_t workers = std::min<std::size_t>(rate_columns.size(), static_cast<std::size_t>(cores));
  pipelines::AllanOptions channel_opt = opt;
  channel_opt.threads = workers == 0 ? 1 : std::max(1, cores / static_cast<int>(workers));
  auto analyse = [&](std::size_t k) {
    const pipelines::CsvColumn& y = table.columns[rate_columns[k]];
    ChannelResult& r = results[k];
    r.curve = pipelines::overlapping_adev(y, a.rate_hz, channel_opt);
    // Coefficients always from the octave curve (a sparse or dense --taus list must not change
    // them), scaled to rad/s: every term is linear in the rate unit.
    pipelines::AllanOptions octave;
    octave.threads = channel_opt.threads;
    pipelines::AllanCurve si = opt.taus.kind == pipelines::TauSpec::Kind::octave
                                   ? r.curve
                                   : pipelines::overlapping_adev(y, a.rate_hz, octave);
    for (auto& p : si.points) {
      p.adev *= to_rads;
      p.ci_lo *= to_rads;
      p.ci_hi *= to_rads;
    }
    if (si.points.size() >= 2) r.fit = pipelines::fit_allan_model(si);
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
               {"alternatives", std::move(alternatives)}};
    }
    nlohmann::json ch = {{"name", table.names[rate_columns[k]]}};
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
  if (channels.empty()) throw CommandError(a.input + ": no rate columns (only t_s/time)");
  if (a.json) {
    std::cout << nlohmann::json{{"unit", a.unit}, {"rate_hz", a.rate_hz}, {"channels", channels}}.dump()
              << "\n";
    return 0;
  }
  for (const auto& ch : channels) {
    std::printf("channel %s (adev in %s, 68.3 %% interval)\n%12s %14s %14s %14s %10s\n",
                ch["name"].get<std::string>().c_str(), a.unit.c_str(), "tau_s", "adev", "ci_lo", "ci_hi",
                "n");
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

CommandAction setup(CLI::App& sub) {
  auto args = std::make_shared<AllanArgs>();
  sub.add_option("--input", args->input,
                 "CSV with a header row, one rate column per channel (t_s/time ignored)")
      ->required();
  sub.add_option("--rate-hz", args->rate_hz, "sample rate, Hz")->required();
  sub.add_option("--unit", args->unit, "unit of the rate columns: dph (default), dps or rads");
  sub.add_option("--taus", args->taus, "octave (default), decade, all, or a list of τ in seconds: 1,10,100");
  sub.add_flag("--json", args->json, "print JSON instead of a table");
  return [args] { return run_allan(*args); };
}

}  // namespace

FOGRIG_COMMAND("analyze/allan", "Overlapping Allan deviation and IEEE-952 noise coefficients of a rate CSV",
               setup);

}  // namespace fogrig::app
