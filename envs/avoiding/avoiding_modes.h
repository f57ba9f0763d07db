// The 24 solution families of Avoiding and D3IL's rule for labelling an episode with one
// (D3IL's ObstacleAvoidanceEnv.check_mode; docs/envs_avoiding.md, "Modes").
//
// The rule reads the measured positions c in time order:
//   row 1 (y = -0.10): at the first position with |y - (-0.10)| <= 0.03: 0 if x < 0.5, 1 if x > 0.5
//   row 2 (y =  0.08): at the first position with |y - 0.08| <= 0.03:
//                      0 if x < 0.425, 1 if 0.425 < x < 0.575, 2 if x > 0.575
//   row 3 (y >= 0.26): at the first position with y >= 0.26:
//                      0 if x < 0.35, 1 if 0.35 < x < 0.5, 2 if 0.5 < x < 0.65, 3 if x > 0.65
// Each row is decided once. A row never reached, or decided exactly on a boundary, has no
// choice (-1), and then the episode has no mode (-1). (D3IL's code sets no bit on a boundary
// either, except x = 0.5 exactly in row 3, which it counts as the rightmost gap: a tie of
// probability zero that we leave unlabelled.) 0 means the smaller x ("left" in our figures).
//
// mode = (row1 * 3 + row2) * 4 + row3, in 0..23.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "hcp/task/env.h"

namespace hcp::envs::avoiding {

/// The choice made in each row, -1 where undecided.
using RowChoices = std::array<int, 3>;

/// D3IL's rule over the measured positions of one episode, in time order.
RowChoices row_choices(const task::Path2& measured);

/// (row1 * 3 + row2) * 4 + row3, or -1 when a row is undecided.
int mode_of(const RowChoices& rows);

/// The rows of mode 0..23; throws hcp::Error for any other number.
RowChoices rows_of(int mode);

/// "R1-L R2-mid R3-2": row 1 L/R, row 2 L/mid/R, row 3 gap 0..3 from the left; "none" for -1.
std::string mode_name(int mode);

/// The labeller of the Avoiding env: D3IL's rule on c (state[2:4]) of every observation.
class AvoidingModeLabeller : public task::ModeLabeller {
 public:
  int num_modes() const override;
  /// Throws hcp::Error when an observation has no 4-value "state".
  task::ModeLabel label(const std::vector<task::Observation>& observations) const override;
};

}  // namespace hcp::envs::avoiding
