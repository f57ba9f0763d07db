// A named scalar: the unit of every metrics row, progress line and results table.
#pragma once

#include <string>

namespace hcp {

struct Metric {
  std::string name;
  double value = 0.0;
};

}  // namespace hcp
