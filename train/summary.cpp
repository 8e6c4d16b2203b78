#include "train/summary.hpp"

#include <algorithm>
#include <cmath>

#include "data/colormaps.hpp"
#include "data/kitti_io.hpp"
#include "data/maps.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "hmp/geometry.hpp"
#include "hmp/motion_parser.hpp"
#include "hmp/photometric.hpp"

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
  const Shape img{1, 3, m.h, m.w};
  const Tensor t = g.input(img, "summary_target"), p = g.input(img, "summary_prev"), n = g.input(img, "summary_next");
  const Tensor k = g.input(Shape{1, 4}, "summary_K");
  const nets::DepthOutput dt = model.depth().forward(g, t, false);
  const nets::DepthOutput dn = model.depth().forward(g, n, false);
  const nets::MotionOutput mo = model.motion().forward(g, t, {p, n}, false);
  const Tensor f_ts = model.flow().forward(g, t, n).full, f_st = model.flow().forward(g, n, t).full;
  m.depth = ops::slice_channels(g, dt.depth[0], 0, 1);
  m.edges = dt.edges.empty() ? Tensor() : dt.edges[0];
  m.flow = f_ts;
  const Tensor T = hmp::pose_vec2mat(g, mo.pose[1]);
  const hmp::MotionParse parse =
      hmp::parse_motion(g, m.depth, ops::slice_channels(g, dn.depth[0], 0, 1), f_ts, f_st, T, k);
  m.vis = parse.visibility;
  m.mask = mo.mask.empty() ? Tensor() : ops::slice_channels(g, mo.mask[0], 1, 1);
  m.motion = ops::mul(g, parse.object, m.mask.defined() ? ops::mul(g, parse.visibility, m.mask) : parse.visibility);
  const Tensor synth = hmp::inverse_warp(g, n, m.depth, T, k);
  m.error = hmp::photometric_map(g, t, synth, 0.0f);  // mean over channels of |I_t - I^_t|
  for (const Tensor& x : {m.depth, m.edges, m.flow, m.vis, m.mask, m.motion, m.error})
    if (x.defined()) g.fetch(x);
  g.set_input(t, target.data);
  g.set_input(p, prev.data);
  g.set_input(n, next.data);
  g.set_input(k, K);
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
