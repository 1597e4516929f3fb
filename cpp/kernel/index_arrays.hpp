// Pair indices between numpy and C++, for both compiled modules' bindings.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace taskqp {

namespace nb = nanobind;

using IndexArray = nb::ndarray<const int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

inline std::vector<int64_t> indices(const IndexArray& a) { return {a.data(), a.data() + a.shape(0)}; }

// A vector of indices handed to Python as a numpy array that owns it (no copy).
inline nb::ndarray<nb::numpy, int64_t, nb::ndim<1>> index_array(std::vector<int64_t>&& values) {
  auto* owned = new std::vector<int64_t>(std::move(values));
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<int64_t>*>(p); });
  return {owned->data(), {owned->size()}, owner};
}

// Throws if an index is outside 0..count−1 (what names the caller, for the message).
inline void check_indices(const IndexArray& a, int64_t count, const char* what) {
  for (size_t i = 0; i < a.shape(0); ++i) {
    if (a.data()[i] < 0 || a.data()[i] >= count) {
      throw nb::value_error((std::string(what) + ": pair index out of range").c_str());
    }
  }
}

}  // namespace taskqp
