#include "train/summary.hpp"

#include <algorithm>
#include <cmath>

#include "data/colormaps.hpp"
#include "data/kitti_io.hpp"
#include "data/maps.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "nets/pair_forward.hpp"

namespace epc::train {
namespace {

using data::RGB8;

uint8_t to_byte(double v) { return uint8_t(std::clamp(v, 0.0, 1.0) * 255.0 + 0.5); }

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

}  // namespace

struct SummaryWriter::Impl {
  Graph g;
  int w = 0, h = 0;
  Tensor depth, edges, flow, vis, mask, motion, error;
  data::PlanarImage target;
  explicit Impl(Context& ctx) : g(ctx) {}
};

SummaryWriter::SummaryWriter(Context& ctx, nets::Model& model, const data::PlanarImage& prev,
                             const data::PlanarImage& target, const data::PlanarImage& next,
                             const std::array<float, 4>& K)
    : impl_(std::make_unique<Impl>(ctx)) {
  Impl& m = *impl_;
  Graph& g = m.g;
  m.w = target.width;
  m.h = target.height;
  m.target = target;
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
  const size_t hw = size_t(w) * size_t(h);
  data::ImageRGB out;
  out.width = 2 * w;
  out.height = 4 * h;
  out.rgb.assign(size_t(out.width) * size_t(out.height) * 3, 0);
  auto put = [&](int col, int row, size_t i, RGB8 c) {
    const size_t x = size_t(col * w) + i % size_t(w), y = size_t(row * h) + i / size_t(w);
    uint8_t* px = &out.rgb[(y * size_t(out.width) + x) * 3];
    px[0] = c[0];
    px[1] = c[1];
    px[2] = c[2];
  };
  auto paste = [&](int col, int row, const data::ImageRGB& im) {
    for (size_t i = 0; i < hw; ++i) put(col, row, i, {im.rgb[3 * i], im.rgb[3 * i + 1], im.rgb[3 * i + 2]});
  };
  auto map = [&](const Tensor& t, int channels) {
    data::Map r(w, h, channels);
    r.data = m.g.read(t);
    return r;
  };
  // Values in [0, 1] (unit) or normalised by their 99th percentile, on magma.
  auto scalar_panel = [&](int col, int row, const Tensor& t, bool unit) {
    if (!t.defined()) return;
    const std::vector<float> v = m.g.read(t);
    const double top = unit ? 1.0 : robust_max(v);
    for (size_t i = 0; i < hw; ++i) put(col, row, i, data::magma(std::isfinite(v[i]) ? float(v[i] / top) : 0.0f));
  };
  for (size_t i = 0; i < hw; ++i)
    put(0, 0, i, {to_byte(m.target.data[i]), to_byte(m.target.data[hw + i]), to_byte(m.target.data[2 * hw + i])});
  paste(1, 0, data::colorize_depth(map(m.depth, 1)));
  scalar_panel(0, 1, m.edges, true);
  paste(1, 1, data::colorize_flow(map(m.flow, 2)));
  scalar_panel(0, 2, m.vis, true);
  scalar_panel(1, 2, m.mask, true);
  paste(0, 3, data::colorize_motion(map(m.motion, 3), 1.0f));
  scalar_panel(1, 3, m.error, false);
  data::write_png_rgb(png, out);
}

}  // namespace epc::train
