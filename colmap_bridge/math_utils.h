// Small numeric helpers shared by the libraries.
#pragma once

#include <algorithm>
#include <vector>

namespace wtmvs::bridge {

// The upper median (element n/2 in sorted order) of a non-empty vector.
inline double Median(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

}  // namespace wtmvs::bridge
