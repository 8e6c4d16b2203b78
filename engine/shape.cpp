// Shape is host-only (no device code): the file readers (engine/safetensors_read.cpp) use it
// without the rest of the engine.
#include <string>

#include "engine/error.hpp"
#include "engine/tensor.hpp"

namespace epc {

Shape::Shape(std::initializer_list<int64_t> dims) : Shape(std::vector<int64_t>(dims)) {}

Shape::Shape(const std::vector<int64_t>& dims) {
  if (dims.empty() || dims.size() > 4)
    throw Error("tensor rank must be 1..4, got " + std::to_string(dims.size()));
  rank_ = dims.size();
  for (size_t i = 0; i < rank_; ++i) {
    if (dims[i] < 0) throw Error("negative tensor dimension in shape of rank " + std::to_string(rank_));
    dims_[i] = dims[i];
  }
}

int64_t Shape::numel() const {
  if (rank_ == 0) return 0;
  int64_t n = 1;
  for (size_t i = 0; i < rank_; ++i) n *= dims_[i];
  return n;
}

std::array<int64_t, 4> Shape::padded4() const {
  std::array<int64_t, 4> p{1, 1, 1, 1};
  for (size_t i = 0; i < rank_; ++i) p[4 - rank_ + i] = dims_[i];
  return p;
}

std::string Shape::str() const {
  std::string s = "[";
  for (size_t i = 0; i < rank_; ++i) s += (i ? ", " : "") + std::to_string(dims_[i]);
  return s + "]";
}

bool Shape::operator==(const Shape& o) const {
  if (rank_ != o.rank_) return false;
  for (size_t i = 0; i < rank_; ++i)
    if (dims_[i] != o.dims_[i]) return false;
  return true;
}

}  // namespace epc
