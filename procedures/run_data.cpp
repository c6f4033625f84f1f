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
  const auto segments = store.segments(run);
  const int seg_stream = segments_stream(segments, stream);
  for (const auto& seg : segments) {
    if (seg.stream != seg_stream || seg.last_sample < seg.first_sample) continue;
    if (options.want && !options.want(seg)) continue;
    auto cols = reader.read_columns(run, stream, seg.first_sample, seg.last_sample, channels);
    StoredSegment sd;
    sd.segment = seg;
    sd.missing = (seg.last_sample - seg.first_sample + 1) - static_cast<std::int64_t>(cols.size());
    sd.index = std::move(cols.index);
    sd.rate = std::move(cols.rate);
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
      auto fill_channel = [&](const std::vector<double>& v) {
        std::vector<double> full(n);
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
            full[i] = v[k - 1] + t * (v[k] - v[k - 1]);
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
      const auto [lead, trail] = unsettled_ends(s, d.layout.rate_hz);
      if (lead + trail > 0) {
        const std::size_t n0 = s.samples();
        for (auto* chans : {&s.rate_rads, &s.temp_c})
          for (auto& ch : *chans) {
            if (ch.size() != n0) continue;
            ch.erase(ch.end() - static_cast<std::ptrdiff_t>(trail), ch.end());
            ch.erase(ch.begin(), ch.begin() + static_cast<std::ptrdiff_t>(lead));
          }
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
