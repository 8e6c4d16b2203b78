#include "train/summary.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "data/bitmap_font.hpp"
#include "data/colormaps.hpp"
#include "data/kitti_io.hpp"
#include "data/maps.hpp"
#include "engine/error.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "nets/pair_forward.hpp"

namespace epc::train {
namespace {

using data::RGB8;

// 99th percentile of finite values (robust normalisation of a panel).
double robust_max(const std::vector<float>& v) {
  std::vector<float> f;
  for (float x : v)
    if (std::isfinite(x)) f.push_back(std::abs(x));
  if (f.empty()) return 1.0;
  const size_t k = std::min(f.size() - 1, size_t(double(f.size()) * 0.99));
  std::nth_element(f.begin(), f.begin() + long(k), f.end());
  return std::max(double(f[k]), 1e-6);
}

// The obj_map at w x h on the colours of S: moving (> 0) magma(1), static magma(0). Nearest
// neighbour (source pixel floor((x + 0.5) * sw / w)), so that an object's border stays sharp.
data::ImageRGB obj_map_image(const data::LabelMap& obj, int w, int h) {
  if (obj.width <= 0 || obj.height <= 0 || obj.labels.size() != size_t(obj.width) * size_t(obj.height))
    throw Error("summary: the obj_map's labels do not match its size " + std::to_string(obj.width) + "x" +
                std::to_string(obj.height));
  const RGB8 moving = data::magma(1.0f), still = data::magma(0.0f);
  data::ImageRGB im = data::black_image(w, h);
  for (int y = 0; y < h; ++y) {
    const size_t sy = std::min(size_t(obj.height) - 1, size_t((2 * y + 1) * obj.height) / size_t(2 * h));
    for (int x = 0; x < w; ++x) {
      const size_t sx = std::min(size_t(obj.width) - 1, size_t((2 * x + 1) * obj.width) / size_t(2 * w));
      const RGB8& c = obj.labels[sy * size_t(obj.width) + sx] > 0 ? moving : still;
      std::copy(c.begin(), c.end(), &im.rgb[(size_t(y) * size_t(w) + size_t(x)) * 3]);
    }
  }
  return im;
}

}  // namespace

int summary_caption_scale(int panel_width) { return std::max(1, panel_width / 384); }

struct SummaryWriter::Impl {
  Graph g;
  int w = 0, h = 0;
  Tensor depth, edges, flow, vis, mask, motion, error;
  data::PlanarImage target;
  std::optional<data::ImageRGB> obj_map;  // at w x h, coloured
  explicit Impl(Context& ctx) : g(ctx) {}
};

SummaryWriter::SummaryWriter(Context& ctx, nets::Model& model, const data::PlanarImage& prev,
                             const data::PlanarImage& target, const data::PlanarImage& next,
                             const std::array<float, 4>& K,
                             const std::optional<data::LabelMap>& obj_map)
    : impl_(std::make_unique<Impl>(ctx)) {
  Impl& m = *impl_;
  Graph& g = m.g;
  m.w = target.width;
  m.h = target.height;
  m.target = target;
  if (obj_map) m.obj_map = obj_map_image(*obj_map, m.w, m.h);
  const Shape img{1, 3, m.h, m.w}, pair{2, 3, m.h, m.w};
  nets::PairInputs in;
  in.pair_ts = g.input(pair, "summary_target_next");
  in.pair_st = g.input(pair, "summary_next_target");
  in.target = ops::slice_batch(g, in.pair_ts, 0, 1);
  in.next = ops::slice_batch(g, in.pair_ts, 1, 1);
  in.prev = g.input(img, "summary_prev");
  in.K = g.input(Shape{1, 4}, "summary_K");
  const nets::DepthOutput depth = model.depth().forward(g, in.pair_ts, nets::Mode::Infer);  // D_t and D_t+1
  in.depth_t = ops::slice_channels(g, ops::slice_batch(g, depth.depth[0], 0, 1), 0, 1);
  in.depth_next = ops::slice_channels(g, ops::slice_batch(g, depth.depth[0], 1, 1), 0, 1);
  const nets::PairOutputs p = nets::pair_forward(g, model.flow(), model.motion(), in, {.rigid_error = true});
  m.depth = in.depth_t;
  m.edges = depth.edges.empty() ? Tensor() : ops::slice_batch(g, depth.edges[0], 0, 1);
  m.flow = p.flow_ts;
  m.vis = p.parse.visibility;
  m.mask = p.mask;
  m.motion = ops::mul(g, p.parse.object, m.mask.defined() ? ops::mul(g, p.parse.visibility, m.mask) : p.parse.visibility);
  m.error = p.rigid_error;
  for (const Tensor& x : {m.depth, m.edges, m.flow, m.vis, m.mask, m.motion, m.error})
    if (x.defined()) g.fetch(x);
  std::vector<float> both(target.data);
  both.insert(both.end(), next.data.begin(), next.data.end());
  g.set_input(in.pair_ts, both);
  both.assign(next.data.begin(), next.data.end());
  both.insert(both.end(), target.data.begin(), target.data.end());
  g.set_input(in.pair_st, both);
  g.set_input(in.prev, prev.data);
  g.set_input(in.K, K);
}

SummaryWriter::~SummaryWriter() = default;

void SummaryWriter::write(const std::filesystem::path& png) {
  Impl& m = *impl_;
  m.g.run();
  const int w = m.w, h = m.h;
  struct Panel {
    int col, row;
    std::string caption;
    data::ImageRGB image;
  };
  std::vector<Panel> panels;
  auto map = [&](const Tensor& t, int channels) {
    data::Map r(w, h, channels);
    r.data = m.g.read(t);
    return r;
  };
  // Values in [0, 1] (unit) or normalised by their 99th percentile, on magma.
  auto scalar_image = [&](const Tensor& t, bool unit) {
    const std::vector<float> v = m.g.read(t);
    const double top = unit ? 1.0 : robust_max(v);
    data::ImageRGB im = data::black_image(w, h);
    for (size_t i = 0; i < v.size(); ++i) {
      const RGB8 c = data::magma(std::isfinite(v[i]) ? float(v[i] / top) : 0.0f);
      std::copy(c.begin(), c.end(), &im.rgb[3 * i]);
    }
    return im;
  };
  auto scalar_panel = [&](int col, int row, const std::string& caption, const Tensor& t, bool unit) {
    if (t.defined())
      panels.push_back({col, row, caption, scalar_image(t, unit)});
    else
      panels.push_back({col, row, caption + " (not in model)", data::black_image(w, h)});
  };
  panels.push_back({0, 0, "input I_t", data::to_rgb8(m.target)});
  panels.push_back({1, 0, "depth D_t", data::colorize_depth(map(m.depth, 1))});
  scalar_panel(0, 1, "edges E_t", m.edges, true);
  panels.push_back({1, 1, "flow F t->t+1", data::colorize_flow(map(m.flow, 2))});
  scalar_panel(0, 2, "visibility V", m.vis, true);
  scalar_panel(1, 2, "mask S", m.mask, true);
  panels.push_back({0, 3, "3-D motion V S M_d", data::colorize_motion(map(m.motion, 3), 1.0f)});
  scalar_panel(1, 3, "rigid photometric error", m.error, false);
  if (m.obj_map) panels.push_back({1, 4, "obj_map (ground truth)", *m.obj_map});

  const int scale = summary_caption_scale(w);
  data::ImageRGB out = data::black_image(2 * w, (m.obj_map ? 5 : 4) * h);
  for (Panel& p : panels) {
    data::draw_caption(p.image, 0, 0, p.caption, scale);  // in the panel, so that it clips at the panel's border
    for (int y = 0; y < h; ++y)
      std::copy_n(&p.image.rgb[size_t(y) * size_t(w) * 3], size_t(w) * 3,
                  &out.rgb[(size_t(p.row * h + y) * size_t(out.width) + size_t(p.col * w)) * 3]);
  }
  // Written beside and renamed over the file, so that a killed run never leaves half an image
  // (a leftover NAME.tmp.PID is removed when the run resumes, as the checkpoints' are).
  const std::filesystem::path tmp = png.string() + ".tmp." + std::to_string(::getpid());
  data::write_png_rgb(tmp, out);
  std::filesystem::rename(tmp, png);
}

}  // namespace epc::train
