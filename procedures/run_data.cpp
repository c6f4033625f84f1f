#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/units.hpp"
#include "procedures/run_analysis.hpp"
#include "procedures/run_truth.hpp"

namespace fogrig::procedures {

int segments_stream(const std::vector<storage::SegmentRecord>& segments, int stream) {
  for (const auto& s : segments)
    if (s.stream == stream) return stream;
  return 0;
}

namespace {

// How far stream `to`'s sample indices lie from stream `from`'s at the sample `at` of `from`:
// the units of a batch share the rig clock when their time tags count it (on the virtual rig
// they do; on a real rig when the units are synchronised), and each stream counts its indices
// from its own first sample. Found from the time tags: a sample of `to` whose tag lies a whole
// number of periods from `from`'s sample `at` (the first stored at or after it) gives the
// offset; two samples must agree, and the offset must be within kMaxStreamOffset samples —
// free-running clocks (tags with another origin, or another phase) give none, and the streams
// are then taken as aligned by index.
constexpr std::int64_t kMaxStreamOffset = 512;

std::optional<std::int64_t> stream_offset(const storage::SampleReader& reader, std::int64_t run, int from,
                                          int to, std::int64_t at, double rate_hz) {
  const auto ref = reader.read(run, from, at, at + 16);
  if (ref.empty() || !(rate_hz > 0)) return std::nullopt;
  const core::RawSample& r = ref.front();
  const auto cand =
      reader.read(run, to, std::max<std::int64_t>(0, r.index - kMaxStreamOffset), r.index + kMaxStreamOffset);
  const double period_us = 1e6 / rate_hz;
  std::optional<std::int64_t> found;
  int agree = 0;
  for (const auto& c : cand) {
    auto d = static_cast<std::int64_t>(static_cast<std::int32_t>(c.time_us - r.time_us));  // mod 2³², signed
    const double periods = static_cast<double>(d) / period_us;
    const auto k = static_cast<std::int64_t>(std::llround(periods));
    if (std::abs(periods - static_cast<double>(k)) * period_us > 1.0) return std::nullopt;  // another phase
    const std::int64_t off = c.index - k - r.index;
    if (std::abs(off) > kMaxStreamOffset) return std::nullopt;
    if (found && *found != off) return std::nullopt;
    found = off;
    if (++agree == 2) break;
  }
  return agree == 2 ? found : std::nullopt;
}

}  // namespace

StoredRun load_run_data(const std::string& db_path, std::int64_t run, const LoadOptions& options) {
  StoredRun d;
  storage::RunStore store(db_path);
  auto rec = store.get_run(run);
  if (!rec) throw std::invalid_argument("run " + std::to_string(run) + " does not exist in " + db_path);
  d.run = std::move(*rec);
  storage::SampleReader reader(db_path);
  const int stream = options.stream;
  const auto info = reader.stream(run, stream);
  if (!info)
    throw std::invalid_argument("run " + std::to_string(run) + " has no recorded samples" +
                                (stream == 0 ? std::string() : " on stream " + std::to_string(stream)));
  d.layout = info->layout;
  auto channels = storage::ChannelSelection::all(d.layout);
  if (!options.temperatures) channels.temp.clear();
  channels.index = options.indices;
  channels.rate_counts = options.rate_counts;
  const auto segments = store.segments(run);
  const int seg_stream = segments_stream(segments, stream);
  const std::optional<storage::StreamInfo> seg_info =
      seg_stream == stream ? info : reader.stream(run, seg_stream);
  const bool same_rate = seg_info && seg_info->layout.rate_hz == d.layout.rate_hz;
  for (const auto& seg : segments) {
    if (seg.stream != seg_stream || seg.last_sample < seg.first_sample) continue;
    if (options.want && !options.want(seg)) continue;
    StoredSegment sd;
    sd.segment = seg;
    if (seg_stream != stream && same_rate) {
      // Another unit's segment: its range on this stream's clock (the sample of the same time),
      // and the encoder readings' times with it.
      if (const auto off = stream_offset(reader, run, seg_stream, stream, seg.first_sample, d.layout.rate_hz);
          off && *off != 0) {
        sd.segment.first_sample += *off;
        sd.segment.last_sample += *off;
        const double shift_s = static_cast<double>(*off) / d.layout.rate_hz;
        for (const char* key : {"table_angle_start_s", "table_angle_end_s"})
          if (sd.segment.conditions.contains(key) && sd.segment.conditions[key].is_number())
            sd.segment.conditions[key] = sd.segment.conditions[key].get<double>() + shift_s;
        // Within this stream's samples: a range beyond them holds none of the segment's data.
        sd.segment.first_sample = std::max(sd.segment.first_sample, info->first_index);
        sd.segment.last_sample = std::min(sd.segment.last_sample, info->last_index);
        if (sd.segment.last_sample < sd.segment.first_sample) continue;
      }
    }
    auto cols = reader.read_columns(run, stream, sd.segment.first_sample, sd.segment.last_sample, channels);
    sd.missing =
        (sd.segment.last_sample - sd.segment.first_sample + 1) - static_cast<std::int64_t>(cols.size());
    sd.index = std::move(cols.index);
    sd.rate = std::move(cols.rate);
    sd.rate_counts = std::move(cols.rate_counts);
    sd.temp_c = std::move(cols.temp);
    d.segments.push_back(std::move(sd));
  }
  return d;
}

namespace {

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Samples to drop at the start and the end of a static or rate segment where the table still
// moves (see run_analysis.hpp).
std::pair<std::size_t, std::size_t> unsettled_ends(const pipelines::SegmentData& s, double rate_hz) {
  const std::size_t n = s.samples();
  const auto block = static_cast<std::size_t>(std::max(1.0, std::round(0.1 * rate_hz)));
  const std::size_t blocks = n / block;
  if (blocks < 8) return {0, 0};
  std::vector<std::vector<double>> means(s.rate_rads.size(), std::vector<double>(blocks));
  std::vector<double> med(s.rate_rads.size()), thr(s.rate_rads.size());
  for (std::size_t j = 0; j < s.rate_rads.size(); ++j) {
    for (std::size_t b = 0; b < blocks; ++b) {
      double sum = 0;
      for (std::size_t k = b * block; k < (b + 1) * block; ++k) sum += s.rate_rads[j][k];
      means[j][b] = sum / static_cast<double>(block);
    }
    med[j] = median_of(means[j]);
    std::vector<double> dev(blocks);
    for (std::size_t b = 0; b < blocks; ++b) dev[b] = std::abs(means[j][b] - med[j]);
    const double sigma = 1.4826 * median_of(dev);
    thr[j] = 10.0 * sigma + units::dph_to_rads(5.0) + (s.kind == "rate" ? 1e-4 * std::abs(med[j]) : 0.0);
  }
  auto settled = [&](std::size_t b) {
    for (std::size_t j = 0; j < means.size(); ++j)
      if (std::abs(means[j][b] - med[j]) > thr[j]) return false;
    return true;
  };
  std::size_t lead = 0, trail = 0;
  while (lead < blocks / 4 && !settled(lead)) ++lead;
  while (trail < blocks / 4 && !settled(blocks - 1 - trail)) ++trail;
  const std::size_t tail_rest = n - blocks * block;  // partial block at the end goes with the trail
  return {lead * block, trail > 0 ? trail * block + tail_rest : 0};
}

}  // namespace

pipelines::RunData to_pipeline_data(StoredRun d, LoadStats* stats) {
  pipelines::RunData out;
  out.run = d.run.id;
  out.site = run_site(d.run);
  out.rate_hz = d.layout.rate_hz;
  std::int64_t fill = 0, trimmed = 0;
  nlohmann::json trimmed_segments = nlohmann::json::object();
  for (auto& sd : d.segments) {
    pipelines::SegmentData s;
    s.label = sd.segment.label;
    s.kind = sd.segment.kind;
    try {
      s.conditions = pipelines::SegmentConditions::from_json(sd.segment.conditions);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("segment '" + s.label + "': " + e.what());
    }
    s.start_s = static_cast<double>(sd.segment.first_sample) / d.layout.rate_hz;
    const bool motion = s.kind == "turn" || s.kind == "rate";
    if (!motion || sd.missing == 0 || sd.index.empty()) {
      s.rate_rads = std::move(sd.rate);
      s.temp_c = std::move(sd.temp_c);
    } else {
      // Rebuild the full index range, interpolating the gaps linearly.
      const std::int64_t first = sd.segment.first_sample, last = sd.segment.last_sample;
      const auto n = static_cast<std::size_t>(last - first + 1);
      auto fill_channel = [&]<typename T>(const std::vector<T>& v) {
        std::vector<T> full(n);
        std::size_t k = 0;  // next stored sample
        for (std::size_t i = 0; i < n; ++i) {
          const std::int64_t idx = first + static_cast<std::int64_t>(i);
          while (k < sd.index.size() && sd.index[k] < idx) ++k;
          if (k < sd.index.size() && sd.index[k] == idx) {
            full[i] = v[k];
          } else if (k == 0) {
            full[i] = v.front();
          } else if (k >= sd.index.size()) {
            full[i] = v.back();
          } else {
            const double t = static_cast<double>(idx - sd.index[k - 1]) /
                             static_cast<double>(sd.index[k] - sd.index[k - 1]);
            full[i] = static_cast<T>(v[k - 1] + t * (v[k] - v[k - 1]));
          }
        }
        return full;
      };
      for (const auto& ch : sd.rate) s.rate_rads.push_back(fill_channel(ch));
      for (const auto& ch : sd.temp_c) s.temp_c.push_back(ch.empty() ? ch : fill_channel(ch));
      fill += sd.missing;
    }
    if (s.samples() == 0) continue;  // a segment with nothing stored carries no information
    if (s.kind == "static" || s.kind == "rate") {
      const auto ends = unsettled_ends(s, d.layout.rate_hz);
      const std::size_t lead = ends.first, trail = ends.second;
      if (lead + trail > 0) {
        const std::size_t n0 = s.samples();
        auto trim = [&](auto& chans) {
          for (auto& ch : chans) {
            if (ch.size() != n0) continue;
            ch.erase(ch.end() - static_cast<std::ptrdiff_t>(trail), ch.end());
            ch.erase(ch.begin(), ch.begin() + static_cast<std::ptrdiff_t>(lead));
          }
        };
        trim(s.rate_rads);
        trim(s.temp_c);
        if (s.start_s) *s.start_s += static_cast<double>(lead) / d.layout.rate_hz;
        trimmed += static_cast<std::int64_t>(lead + trail);
        trimmed_segments[s.label] = lead + trail;
      }
    }
    out.segments.push_back(std::move(s));
  }
  if (stats) {
    stats->filled = fill;
    stats->trimmed = trimmed;
    stats->trimmed_segments = trimmed_segments;
  }
  return out;
}

}  // namespace fogrig::procedures
