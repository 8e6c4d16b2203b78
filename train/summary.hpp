#pragma once
// The visual summary written at each validation: one PNG, 2 columns x 4 rows of panels at
// the network's size, so that a person can see training work:
//   input I_t            | depth D_t (inverse depth on magma, as monodepth2 shows it)
//   edges E_t            | optical flow F_t->t+1 (Middlebury colour wheel)
//   visibility V         | moving-object mask S
//   3-D motion V S M_d   | photometric error of the rigid reconstruction of I_t from I_t+1
//   (RGB = XYZ, 1 m = full colour)
// With the frame's ground-truth obj_map (epc-synth --raw-motion-gt writes one), a fifth row
// holds it in the right column, under S and on S's colours (moving = obj_map > 0 = magma(1),
// static = magma(0)); its left panel stays black. Every panel is captioned at its top-left
// ("input I_t", "depth D_t", "edges E_t", "flow F t->t+1", "visibility V", "mask S",
// "3-D motion V S M_d", "rigid photometric error", "obj_map (ground truth)"): white text
// (data/bitmap_font.hpp) on a dark strip, at scale 1 below 384 px of panel width, then one more
// per 384 px (2 at 832), clipped at the panel's border. A panel whose output the model lacks
// (edges without the edge decoder) is black, its caption ending in "(not in model)".
// Colour maps: data/colormaps.hpp.
#include <filesystem>
#include <memory>
#include <optional>

#include "data/image_ops.hpp"
#include "data/kitti_io.hpp"
#include "engine/graph.hpp"
#include "nets/model.hpp"

namespace epc::train {

// The caption scale of the summary's panels at that width (1 up to 383 px, 2 at 832).
int summary_caption_scale(int panel_width);

class SummaryWriter {
 public:
  // prev, target, next: consecutive frames at the model's size; K [4] at that size. obj_map:
  // the target's ground-truth moving objects (0 = static) at any size (resized to the model's
  // by nearest neighbour); without it the grid has 4 rows.
  SummaryWriter(Context& ctx, nets::Model& model, const data::PlanarImage& prev, const data::PlanarImage& target,
                const data::PlanarImage& next, const std::array<float, 4>& K,
                const std::optional<data::LabelMap>& obj_map = std::nullopt);
  ~SummaryWriter();
  void write(const std::filesystem::path& png);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace epc::train
