// The median the pipeline's outlier tests compare against.
#ifndef UTIL_MEDIAN_H_
#define UTIL_MEDIAN_H_

#include <algorithm>
#include <vector>

namespace nerf {

// The middle value of `values` (not empty); for an even count the upper of the two middle ones.
inline double UpperMedian(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

}  // namespace nerf

#endif  // UTIL_MEDIAN_H_
