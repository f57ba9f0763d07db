#include "hcp/data/dataset_summary.h"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <sstream>

namespace hcp::data {
namespace {

ArrayStats empty_stats(const std::string& name, const ArrayInfo& info) {
  ArrayStats stats;
  stats.name = name;
  stats.type = info.type;
  stats.step_shape = info.step_shape;
  stats.per_dimension = !info.is_image() && info.step_numel() <= kMaxPerDimension;
  const std::size_t slots = stats.per_dimension ? static_cast<std::size_t>(info.step_numel()) : 1;
  stats.min.assign(slots, std::numeric_limits<double>::infinity());
  stats.max.assign(slots, -std::numeric_limits<double>::infinity());
  return stats;
}

template <typename T>
void accumulate(ArrayStats& stats, const T* data, std::int64_t numel) {
  const std::int64_t slots = static_cast<std::int64_t>(stats.min.size());
  for (std::int64_t i = 0; i < numel; ++i) {
    const std::size_t slot = static_cast<std::size_t>(slots == 1 ? 0 : i % slots);
    const double value = static_cast<double>(data[i]);
    stats.min[slot] = std::min(stats.min[slot], value);
    stats.max[slot] = std::max(stats.max[slot], value);
  }
}

// `tensor` is [n, step_shape...] of the type in `stats` (validated by the caller).
void accumulate(ArrayStats& stats, const at::Tensor& tensor) {
  const at::Tensor data = tensor.cpu().contiguous();
  if (stats.type == ElementType::kUInt8) {
    accumulate(stats, data.data_ptr<std::uint8_t>(), data.numel());
  } else {
    accumulate(stats, data.data_ptr<float>(), data.numel());
  }
}

// Collects the summary episode by episode.
class SummaryBuilder {
 public:
  SummaryBuilder(const std::string& file, const DatasetMeta& meta, const ArrayInfo& actions,
                 const std::vector<ArrayInfo>& obs) {
    summary_.file = file;
    summary_.env = meta.env;
    summary_.env_args = meta.env_args;
    summary_.actions = empty_stats("actions", actions);
    for (const ArrayInfo& info : obs) summary_.obs.push_back(empty_stats("obs/" + info.name, info));
    keys_.reserve(obs.size());
    for (const ArrayInfo& info : obs) keys_.push_back(info.name);
  }

  void add(const Episode& episode) {
    const std::int64_t n = episode.length();
    if (summary_.num_episodes == 0) {
      summary_.min_length = summary_.max_length = n;
    }
    summary_.min_length = std::min(summary_.min_length, n);
    summary_.max_length = std::max(summary_.max_length, n);
    summary_.num_episodes += 1;
    summary_.total_steps += n;
    accumulate(summary_.actions, episode.actions);
    for (std::size_t k = 0; k < keys_.size(); ++k) {
      accumulate(summary_.obs[k], episode.obs.at(keys_[k]));
    }
  }

  DatasetSummary finish() {
    if (summary_.num_episodes > 0) {
      summary_.mean_length =
          static_cast<double>(summary_.total_steps) / static_cast<double>(summary_.num_episodes);
    }
    return summary_;
  }

 private:
  DatasetSummary summary_;
  std::vector<std::string> keys_;  // obs keys in the order of summary_.obs
};

ArrayInfo info_of(const std::string& name, const at::Tensor& tensor) {
  ArrayInfo info;
  info.name = name;
  info.type = tensor.scalar_type() == at::kByte ? ElementType::kUInt8 : ElementType::kFloat32;
  const auto sizes = tensor.sizes();
  info.step_shape.assign(sizes.begin() + 1, sizes.end());
  return info;
}

std::string number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string out = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) out += (i ? ", " : "") + std::to_string(shape[i]);
  return out + "]";
}

std::string padded(const std::string& text, std::size_t width) {
  return text.size() >= width ? text : text + std::string(width - text.size(), ' ');
}

void format_array(std::ostringstream& out, const ArrayStats& stats, std::size_t name_width,
                  std::size_t shape_width) {
  out << "  " << padded(stats.name, name_width) << "  "
      << padded(shape_text(stats.step_shape), shape_width) << "  "
      << padded(element_type_name(stats.type), 7);
  if (!stats.per_dimension) {
    out << "  range " << number(stats.min.at(0)) << " .. " << number(stats.max.at(0)) << "\n";
    return;
  }
  out << "\n";
  std::size_t min_width = 0;  // aligns the ".." column
  for (const double value : stats.min) min_width = std::max(min_width, number(value).size());
  for (std::size_t d = 0; d < stats.min.size(); ++d) {
    out << "      " << padded("[" + std::to_string(d) + "]", 5)
        << padded(number(stats.min[d]), min_width) << " .. " << number(stats.max[d]) << "\n";
  }
}

}  // namespace

DatasetSummary summarize_dataset(const DatasetFile& file) {
  SummaryBuilder builder(file.path().string(), file.meta(), file.actions_info(), file.obs_info());
  for (std::size_t i = 0; i < file.num_episodes(); ++i) builder.add(file.read_episode(i));
  return builder.finish();
}

DatasetSummary summarize_episodes(const std::vector<Episode>& episodes, const DatasetMeta& meta,
                                  const std::string& source) {
  validate_episodes(episodes, source);  // also guarantees at least one episode
  const Episode& first = episodes.front();
  std::vector<ArrayInfo> obs;
  for (const auto& [key, tensor] : first.obs) obs.push_back(info_of(key, tensor));
  SummaryBuilder builder(source, meta, info_of("actions", first.actions), obs);
  for (const Episode& episode : episodes) builder.add(episode);
  return builder.finish();
}

std::string format_dataset_summary(const DatasetSummary& summary) {
  std::ostringstream out;
  out << "dataset   " << summary.file << "\n";
  out << "env       " << (summary.env.empty() ? "(none)" : summary.env) << "\n";
  out << "env_args  " << summary.env_args << "\n";
  out << "episodes  " << summary.num_episodes << ", " << summary.total_steps
      << " steps (episode length min " << summary.min_length << ", mean "
      << number(summary.mean_length) << ", max " << summary.max_length << ")\n";

  std::size_t name_width = summary.actions.name.size();
  std::size_t shape_width = shape_text(summary.actions.step_shape).size();
  for (const ArrayStats& stats : summary.obs) {
    name_width = std::max(name_width, stats.name.size());
    shape_width = std::max(shape_width, shape_text(stats.step_shape).size());
  }
  out << "arrays    shape per step, dtype, range (per dimension for low-dim arrays)\n";
  format_array(out, summary.actions, name_width, shape_width);
  for (const ArrayStats& stats : summary.obs) format_array(out, stats, name_width, shape_width);

  if (!summary.mode_counts.empty()) {
    std::size_t mode_width = 0;
    for (const auto& entry : summary.mode_counts)
      mode_width = std::max(mode_width, entry.first.size());
    out << "modes     episodes per mode\n";
    for (const auto& [mode, count] : summary.mode_counts) {
      out << "  " << padded(mode, mode_width) << "  " << count << "\n";
    }
  }
  return out.str();
}

}  // namespace hcp::data
