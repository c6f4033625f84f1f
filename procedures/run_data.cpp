#include <stdexcept>

#include "procedures/run_analysis.hpp"
#include "procedures/run_truth.hpp"

namespace fogrig::procedures {

RunData load_run_data(const std::string& db_path, std::int64_t run,
                      const std::function<bool(const storage::SegmentRecord&)>& want) {
  RunData d;
  {
    storage::RunStore store(db_path);
    auto rec = store.get_run(run);
    if (!rec) throw std::invalid_argument("run " + std::to_string(run) + " does not exist in " + db_path);
    d.run = std::move(*rec);
    storage::SampleReader reader(db_path);
    const auto streams = reader.streams(run);
    bool found = false;
    for (const auto& s : streams)
      if (s.stream == 0) {
        d.layout = s.layout;
        found = true;
      }
    if (!found) throw std::invalid_argument("run " + std::to_string(run) + " has no recorded samples");
    for (const auto& seg : store.segments(run)) {
      if (seg.stream != 0 || seg.last_sample < seg.first_sample) continue;
      if (want && !want(seg)) continue;
      SegmentData sd;
      sd.segment = seg;
      const auto samples = reader.read(run, 0, seg.first_sample, seg.last_sample);
      const int nr = d.layout.rate_channels, nt = d.layout.temp_channels;
      sd.rate.assign(nr, {});
      sd.temp_c.assign(nt, {});
      for (auto& v : sd.rate) v.reserve(samples.size());
      for (auto& v : sd.temp_c) v.reserve(samples.size());
      sd.index.reserve(samples.size());
      for (const auto& s : samples) {
        sd.index.push_back(s.index);
        for (int c = 0; c < nr; ++c) sd.rate[c].push_back(s.rate[c] * d.layout.rate_lsb(c));
        for (int c = 0; c < nt; ++c) sd.temp_c[c].push_back(s.temp[c] * d.layout.temp_lsb_c);
      }
      sd.missing = (seg.last_sample - seg.first_sample + 1) - static_cast<std::int64_t>(samples.size());
      d.segments.push_back(std::move(sd));
    }
  }
  return d;
}

pipelines::RunData to_pipeline_data(const RunData& d, std::int64_t* filled) {
  pipelines::RunData out;
  out.run = d.run.id;
  out.site = run_site(d.run);
  out.rate_hz = d.layout.rate_hz;
  std::int64_t fill = 0;
  for (const auto& sd : d.segments) {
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
      s.rate_rads = sd.rate;
      s.temp_c = sd.temp_c;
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
      for (const auto& ch : sd.temp_c) s.temp_c.push_back(fill_channel(ch));
      fill += sd.missing;
    }
    if (s.samples() == 0) continue;  // a segment with nothing stored carries no information
    out.segments.push_back(std::move(s));
  }
  if (filled) *filled = fill;
  return out;
}

}  // namespace fogrig::procedures
