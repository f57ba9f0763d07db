#include "envs/avoiding/avoiding_modes.h"

#include <cmath>

#include "envs/avoiding/avoiding_geometry.h"
#include "hcp/core/error.h"

namespace hcp::envs::avoiding {
namespace {

// The gap of `x` among a row's splits, or -1 exactly on a split.
int gap_of(const Row& row, double x) {
  for (int k = 0; k < row.num_splits; ++k) {
    if (x == row.splits[k]) return -1;
    if (x < row.splits[k]) return k;
  }
  return row.num_splits;
}

}  // namespace

RowChoices row_choices(const task::Path2& measured) {
  RowChoices rows{-1, -1, -1};
  std::array<bool, 3> decided{false, false, false};
  for (const task::Point2& c : measured) {
    for (int r = 0; r < 3; ++r) {
      if (decided[r]) continue;
      const Row& row = kRows[r];
      // D3IL's window test reads y - 0.03 <= row_y <= y + 0.03 for rows 1 and 2.
      const bool reached = r < 2 ? (c.y - kRowWindow <= row.y && row.y <= c.y + kRowWindow)
                                 : c.y >= row.y;
      if (!reached) continue;
      rows[r] = gap_of(row, c.x);
      decided[r] = true;
    }
  }
  return rows;
}

int mode_of(const RowChoices& rows) {
  for (int r = 0; r < 3; ++r) {
    if (rows[r] < 0 || rows[r] >= kRows[r].num_choices()) return -1;
  }
  return (rows[0] * 3 + rows[1]) * 4 + rows[2];
}

RowChoices rows_of(int mode) {
  if (mode < 0 || mode >= kNumModes) {
    throw Error("avoiding: mode " + std::to_string(mode) + " is outside 0.." +
                std::to_string(kNumModes - 1));
  }
  return {mode / 12, (mode / 4) % 3, mode % 4};
}

std::string mode_name(int mode) {
  if (mode < 0 || mode >= kNumModes) return "none";
  const RowChoices rows = rows_of(mode);
  static const char* row1[] = {"L", "R"};
  static const char* row2[] = {"L", "mid", "R"};
  return std::string("R1-") + row1[rows[0]] + " R2-" + row2[rows[1]] + " R3-" +
         std::to_string(rows[2]);
}

int AvoidingModeLabeller::num_modes() const { return kNumModes; }

task::ModeLabel AvoidingModeLabeller::label(const std::vector<task::Observation>& observations) const {
  task::Path2 measured;
  measured.reserve(observations.size());
  for (size_t k = 0; k < observations.size(); ++k) {
    const auto it = observations[k].find("state");
    if (it == observations[k].end() || it->second.data.size() != 4) {
      throw Error("avoiding labeller: observation " + std::to_string(k) +
                  " has no 4-value 'state' (des_x, des_y, c_x, c_y)");
    }
    measured.push_back({it->second.data[2], it->second.data[3]});
  }
  const RowChoices rows = row_choices(measured);
  task::ModeLabel label;
  label.mode = mode_of(rows);
  label.choices.assign(rows.begin(), rows.end());
  label.name = mode_name(label.mode);
  return label;
}

}  // namespace hcp::envs::avoiding
