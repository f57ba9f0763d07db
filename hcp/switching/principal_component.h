// The scalar feature of the switch-time rule (docs/switch_time.md, the paper's Sec. IV-C): the
// projection of a flattened action chunk on the first principal component of the FINAL samples'
// flattened chunks, centred on their mean.
//
// The direction comes from power iteration on the sample covariance (n - 1), started
// deterministically from the centred row of largest norm (the first on ties); its sign is fixed so
// that the component of largest magnitude is positive (the first on ties). Zero variance (one
// row, or all rows equal) gives the first unit vector e_0, so every projection is 0. Torch-free.
#pragma once

#include <cstddef>
#include <vector>

namespace hcp::switching {

/// A centring point and a unit direction, both of the rows' length.
struct Projection {
  std::vector<double> mean;
  std::vector<double> direction;
};

/// The mean and first principal direction of `rows` (equal lengths >= 1). Throws hcp::Error for
/// no rows, ragged or empty rows, or NaN/Inf entries.
Projection first_principal_component(const std::vector<std::vector<double>>& rows);

/// (row - mean) . direction for a row of n floats (a flattened chunk); throws hcp::Error when
/// n differs from the projection's dimension.
double project(const Projection& projection, const float* row, std::size_t n);

/// The same for a row of doubles.
double project(const Projection& projection, const std::vector<double>& row);

}  // namespace hcp::switching
