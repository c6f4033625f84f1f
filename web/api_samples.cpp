// GET /api/v1/runs/{id}/samples: min/max/mean decimation of one channel of a stream.
//
// Units: angular-rate channels in deg/h by default (unit=dph|dps|rad_s), because FOG biases
// and Earth rate are thought of in °/h; accelerometer channels (lv6 unit, channels 4..6) in
// m/s² (unit=m_s2); temperature channels t1..tN in °C (unit=degC).
#include <fmt/format.h>

#include <limits>
#include <string>

#include "core/units.hpp"
#include "web/api_routes.hpp"
#include "web/samples_json.hpp"

namespace fogrig::web {
namespace {

enum class Quantity { angular_rate, acceleration, temperature };

struct Channel {
  Quantity quantity;
  std::string name;  // as the SampleReader takes it
};

Channel resolve_channel(const storage::StreamLayout& layout, const std::string& name) {
  std::string known;
  for (int i = 0; i < layout.rate_channels; ++i) {
    const auto layout_name = layout.rate_channel_name(i);
    const auto generic = fmt::format("g{}", i + 1);
    known += (known.empty() ? "" : ", ") + layout_name;
    if (name == layout_name || name == generic) {
      const bool accel = layout.unit_type == "lv6" && i >= 3;
      return {accel ? Quantity::acceleration : Quantity::angular_rate, name};
    }
  }
  for (int i = 0; i < layout.temp_channels; ++i) {
    const auto t = fmt::format("t{}", i + 1);
    known += ", " + t;
    if (name == t) return {Quantity::temperature, name};
  }
  throw BadRequest(fmt::format("channel '{}' is not in this stream; it has: {}", name, known), "channel");
}

// The unit name and the factor from SI.
std::pair<std::string, double> output_unit(Quantity q, const Query& query) {
  switch (q) {
    case Quantity::angular_rate: {
      const auto u = query.choice("unit", {"dph", "dps", "rad_s"}, "dph");
      if (u == "dps") return {"deg/s", units::rads_to_dps(1.0)};
      if (u == "rad_s") return {"rad/s", 1.0};
      return {"deg/h", units::rads_to_dph(1.0)};
    }
    case Quantity::acceleration:
      query.choice("unit", {"m_s2"}, "m_s2");
      return {"m/s^2", 1.0};
    case Quantity::temperature:
      query.choice("unit", {"degC"}, "degC");
      return {"degC", 1.0};
  }
  return {"", 1.0};
}

}  // namespace

SamplesQuery parse_samples_query(const Query& q) {
  q.only_keys({"stream", "channel", "from", "to", "max_points", "unit"});
  SamplesQuery sq;
  sq.stream = static_cast<int>(q.integer("stream", 0, 1000, 0));
  sq.max_points = static_cast<int>(q.integer("max_points", 1, 10000, 1000));
  constexpr auto kMax = std::numeric_limits<std::int64_t>::max();
  sq.from = q.opt_integer("from", 0, kMax);
  sq.to = q.opt_integer("to", 0, kMax);
  if (sq.from && sq.to && *sq.from > *sq.to) {
    throw BadRequest(fmt::format("from ({}) must not be greater than to ({})", *sq.from, *sq.to), "from");
  }
  return sq;
}

nlohmann::json samples_json(std::int64_t run, const Query& q, const SamplesQuery& sq,
                            const storage::StreamInfo& info, const DecimateFn& decimate) {
  const Channel channel = resolve_channel(info.layout, q.get_or("channel", "g1"));
  const auto [unit, scale] = output_unit(channel.quantity, q);
  const auto from = sq.from.value_or(info.first_index);
  const auto to = sq.to.value_or(info.last_index);
  nlohmann::json f = nlohmann::json::array(), t = nlohmann::json::array(), mn = nlohmann::json::array(),
                 mx = nlohmann::json::array(), mean = nlohmann::json::array(),
                 count = nlohmann::json::array();
  if (info.samples > 0 && from <= to) {
    for (const auto& b : decimate(channel.name, from, to, sq.max_points)) {
      f.push_back(b.from);
      t.push_back(b.to);
      mn.push_back(b.min * scale);
      mx.push_back(b.max * scale);
      mean.push_back(b.mean * scale);
      count.push_back(b.count);
    }
  }
  return {{"run", run},
          {"stream", sq.stream},
          {"channel", channel.name},
          {"unit", unit},
          {"rate_hz", info.layout.rate_hz},
          {"first_index", info.first_index},
          {"last_index", info.last_index},
          {"from", f},
          {"to", t},
          {"min", mn},
          {"max", mx},
          {"mean", mean},
          {"count", count}};
}

namespace detail {

void add_sample_routes(Router& r, const ApiEnv& env) {
  r.add("GET", "/api/v1/runs/{id}/samples", [env](const Request& req, const PathParams& p) {
    const auto sq = parse_samples_query(req.query);
    const auto id = p.id("id");
    auto stores = env.stores->lease();
    require_run(stores.runs(), id);
    const std::optional<storage::StreamInfo> info = stores.samples().stream(id, sq.stream);
    if (!info) throw NotFound(fmt::format("run {} has no stream {}", id, sq.stream), "stream");
    return Response::json(samples_json(
        id, req.query, sq, *info, [&](const std::string& channel, std::int64_t from, std::int64_t to, int n) {
          return stores.samples().decimate(id, sq.stream, channel, from, to, n);
        }));
  });
}

}  // namespace detail
}  // namespace fogrig::web
