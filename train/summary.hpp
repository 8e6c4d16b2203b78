#pragma once
// The visual summary written at each validation: one PNG, 2 columns x 4 rows of panels at
// the network's size, so that a person can see training work:
//   input I_t            | depth D_t (inverse depth on magma, as monodepth2 shows it)
//   edges E_t            | optical flow F_t->t+1 (Middlebury colour wheel)
//   visibility V         | moving-object mask S
//   3-D motion V S M_d   | photometric error of the rigid reconstruction of I_t from I_t+1
//   (RGB = XYZ, 1 m = full colour)
// Colour maps: data/colormaps.hpp.
#include <filesystem>
#include <memory>

#include "data/image_ops.hpp"
#include "engine/graph.hpp"
#include "nets/model.hpp"

namespace epc::train {

class SummaryWriter {
 public:
  // prev, target, next: consecutive frames at the model's size; K [4] at that size.
  SummaryWriter(Context& ctx, nets::Model& model, const data::PlanarImage& prev, const data::PlanarImage& target,
                const data::PlanarImage& next, const std::array<float, 4>& K);
  ~SummaryWriter();
  void write(const std::filesystem::path& png);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace epc::train
