// epc-synth renderer: a ray caster against the ground plane and boxes (static boxes in the
// world, cars as boxes in their own moving frames) over a bounding-volume hierarchy rebuilt per
// frame; supersampled colour, ground truth from the pixel-centre ray. See docs/synth.md.
#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include "data/synth.hpp"
#include "data/synth_texture.hpp"

namespace epc::data::synth {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Ray {
  Eigen::Vector3d o, d, inv, oi;  // oi = o * inv (per component), for the node tests
};
Ray make_ray(const Eigen::Vector3d& o, Eigen::Vector3d d) {
  d = d.unaryExpr([](double v) { return std::abs(v) < 1e-12 ? (v < 0 ? -1e-12 : 1e-12) : v; });
  const Eigen::Vector3d inv = d.cwiseInverse();
  return {o, d, inv, o.cwiseProduct(inv)};
}

struct AABB {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  void grow(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void grow(const AABB& b) {
    grow(b.lo);
    grow(b.hi);
  }
};

// Slab test. Returns the entry distance (and the entry axis) of a ray that starts outside.
template <bool Inclusive>
inline bool slab(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Ray& r, double tmax, double& tnear,
                 int& axis) {
  double t0 = (lo.x() - r.o.x()) * r.inv.x(), t1 = (hi.x() - r.o.x()) * r.inv.x();
  if (t0 > t1) std::swap(t0, t1);
  double tn = t0, tf = t1;
  int ax = 0;
  t0 = (lo.y() - r.o.y()) * r.inv.y();
  t1 = (hi.y() - r.o.y()) * r.inv.y();
  if (t0 > t1) std::swap(t0, t1);
  if (t0 > tn) { tn = t0; ax = 1; }
  tf = std::min(tf, t1);
  t0 = (lo.z() - r.o.z()) * r.inv.z();
  t1 = (hi.z() - r.o.z()) * r.inv.z();
  if (t0 > t1) std::swap(t0, t1);
  if (t0 > tn) { tn = t0; ax = 2; }
  tf = std::min(tf, t1);
  if (!(tn <= tf) || tn <= 1e-9 || (Inclusive ? tn > tmax : tn >= tmax)) return false;
  tnear = tn;
  axis = ax;
  return true;
}
// Node test: may start inside; inclusive of tmax (ties are resolved by before()).
inline bool overlaps(const AABB& b, const Ray& r, double tmax, double& tnear) {
  double t0 = b.lo.x() * r.inv.x() - r.oi.x(), t1 = b.hi.x() * r.inv.x() - r.oi.x();
  double tn = std::min(t0, t1), tf = std::max(t0, t1);
  t0 = b.lo.y() * r.inv.y() - r.oi.y();
  t1 = b.hi.y() * r.inv.y() - r.oi.y();
  tn = std::max(tn, std::min(t0, t1));
  tf = std::min(tf, std::max(t0, t1));
  t0 = b.lo.z() * r.inv.z() - r.oi.z();
  t1 = b.hi.z() * r.inv.z() - r.oi.z();
  tn = std::max(tn, std::min(t0, t1));
  tf = std::min(tf, std::max(t0, t1));
  tnear = tn;
  return tn <= tf && tf > 0 && tn <= tmax;
}

struct Hit {
  static constexpr int32_t kGround = -3;
  double t = kInf;
  int32_t owner = SurfacePoint::kSky;  // kGround, kStatic (box index in scene.boxes) or object index
  int32_t box = -1;                    // static box index, or part index of the object
  int axis = 1, sign = -1;             // face, in the owner's frame
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // hit point in the owner's frame
};

// Ordering of coincident hits, so that the nearest hit never depends on the traversal order.
inline bool before(double t, int32_t owner, int32_t box, const Hit& h) {
  return t < h.t || (t == h.t && (owner < h.owner || (owner == h.owner && box < h.box)));
}

// The scene geometry at one instant.
class Geometry {
 public:
  Geometry(const Scene& s, double frame) : s_(s) {
    const int n_obj = int(s.objects.size());
    to_world_.resize(n_obj);
    shade_rot_.resize(n_obj);
    obj_box_.resize(n_obj);
    std::vector<Entry> entries;
    entries.reserve(s.boxes.size() + n_obj);
    for (size_t i = 0; i < s.boxes.size(); ++i) entries.push_back({{s.boxes[i].lo, s.boxes[i].hi}, SurfacePoint::kStatic, int32_t(i)});
    for (int k = 0; k < n_obj; ++k) {
      const Object& o = s.objects[k];
      to_world_[k] = s.object_to_world(k, frame);
      shade_rot_[k] = o.motion == Motion::Static ? o.pose.linear()
                      : o.motion == Motion::Lane || o.motion == Motion::Crossing ? rot_y(o.heading)
                                                 : o.relative.linear();
      AABB local;
      for (const Box& b : o.parts) local.grow(AABB{b.lo, b.hi});
      AABB world;
      for (int c = 0; c < 8; ++c)
        world.grow(to_world_[k] * Eigen::Vector3d{(c & 1 ? local.hi : local.lo).x(), (c & 2 ? local.hi : local.lo).y(),
                                                  (c & 4 ? local.hi : local.lo).z()});
      entries.push_back({world, int32_t(k), -1});
      obj_box_[k] = world;
    }
    entries_ = std::move(entries);
    nodes_.reserve(2 * entries_.size() + 1);
    if (!entries_.empty()) {
      build(0, int(entries_.size()));
      collapse(0);
    }
  }

  // Nearest hit in (0, tmax). `hint`: a hit of a nearby ray, whose surface is tried first (a
  // tight bound prunes the traversal; the result does not depend on it).
  bool nearest(const Ray& r, double tmax, Hit& hit, const Hit* hint = nullptr) const {
    hit = Hit{};
    hit.t = tmax;
    // Ground plane y = H over its finite extent.
    if (r.d.y() > 0) {
      const double t = (kCameraHeight - r.o.y()) * r.inv.y();
      if (t > 1e-9 && t < hit.t) {
        const Eigen::Vector3d p = r.o + t * r.d;
        if (std::abs(p.x()) <= s_.ground_half_width && p.z() >= s_.z_min && p.z() <= s_.z_max) {
          hit.t = t;
          hit.owner = Hit::kGround;
          hit.box = -1;
          hit.axis = 1;
          hit.sign = -1;
        }
      }
    }
    if (hint && hint->owner == SurfacePoint::kStatic) test_static<false>(hint->box, r, hit);
    else if (hint && hint->owner >= 0) test_object<false>(hint->owner, r, hit);
    traverse<false>(r, hit);
    if (hit.owner == SurfacePoint::kSky) return false;
    if (hit.owner == Hit::kGround || hit.owner == SurfacePoint::kStatic) {
      hit.p = r.o + hit.t * r.d;
    }
    return true;
  }

  // Is anything hit in (0, tmax)? `last`: in: an occluder to try first; out: the occluder found.
  bool any(const Ray& r, double tmax, Hit* last = nullptr) const {
    if (r.d.y() > 0) {
      const double t = (kCameraHeight - r.o.y()) * r.inv.y();
      if (t > 1e-9 && t < tmax) {
        const Eigen::Vector3d p = r.o + t * r.d;
        if (std::abs(p.x()) <= s_.ground_half_width && p.z() >= s_.z_min && p.z() <= s_.z_max) return true;
      }
    }
    Hit hit;
    hit.t = tmax;
    if (last && last->owner == SurfacePoint::kStatic && test_static<true>(last->box, r, hit)) return true;
    if (last && last->owner >= 0 && test_object<true>(last->owner, r, hit)) return true;
    const bool found = traverse<true>(r, hit);
    if (found && last) *last = hit;
    return found;
  }

  const Eigen::Isometry3d& to_world(int k) const { return to_world_[k]; }
  const Eigen::Matrix3d& shade_rotation(int k) const { return shade_rot_[k]; }

 private:
  struct Entry {
    AABB box;
    int32_t owner;  // kStatic or object index
    int32_t index;  // static box index
  };
  struct Node {
    AABB box;
    int32_t first = 0, count = 0;  // leaf: entries [first, first + count)
    int32_t right = -1;            // inner: left child is the next node
  };

  // Binned SAH build (16 bins, best of the three axes); leaves of at most 4 entries.
  int build(int first, int count) {
    const int id = int(nodes_.size());
    nodes_.emplace_back();
    AABB b, cb;
    for (int i = first; i < first + count; ++i) {
      b.grow(entries_[i].box);
      cb.grow(centre(entries_[i].box));
    }
    nodes_[id].box = b;
    if (count <= 4) {
      nodes_[id].first = first;
      nodes_[id].count = count;
      return id;
    }
    // Binned SAH over all three axes.
    const Eigen::Vector3d ext = cb.hi - cb.lo;
    constexpr int kBins = 16;
    double best = std::numeric_limits<double>::infinity();
    int best_axis = -1, best_split = -1;
    for (int axis = 0; axis < 3; ++axis) {
      const double lo = cb.lo[axis], width = ext[axis];
      if (!(width > 0)) continue;
      AABB bin_box[kBins];
      int bin_n[kBins] = {};
      for (int i = first; i < first + count; ++i) {
        const int k = std::min(kBins - 1, int((centre(entries_[i].box)[axis] - lo) / width * kBins));
        bin_box[k].grow(entries_[i].box);
        ++bin_n[k];
      }
      for (int split = 1; split < kBins; ++split) {
        AABB l, r;
        int nl = 0, nr = 0;
        for (int k = 0; k < split; ++k)
          if (bin_n[k]) { l.grow(bin_box[k]); nl += bin_n[k]; }
        for (int k = split; k < kBins; ++k)
          if (bin_n[k]) { r.grow(bin_box[k]); nr += bin_n[k]; }
        if (nl == 0 || nr == 0) continue;
        const double cost = area(l) * nl + area(r) * nr;
        if (cost < best) { best = cost; best_axis = axis; best_split = split; }
      }
    }
    int mid = first + count / 2;
    if (best_axis >= 0) {
      const double lo = cb.lo[best_axis], width = ext[best_axis];
      Entry* m = std::stable_partition(entries_.data() + first, entries_.data() + first + count, [&](const Entry& e) {
        return std::min(kBins - 1, int((centre(e.box)[best_axis] - lo) / width * kBins)) < best_split;
      });
      mid = int(m - entries_.data());
    }
    if (mid == first || mid == first + count) {  // all centres in one bin: median by index
      mid = first + count / 2;
    }
    build(first, mid - first);
    const int right = build(mid, first + count - mid);
    nodes_[id].right = right;
    return id;
  }
  static Eigen::Vector3d centre(const AABB& b) { return 0.5 * (b.lo + b.hi); }
  static double area(const AABB& b) {
    const Eigen::Vector3d e = b.hi - b.lo;
    return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
  }

  // Tests one static box / one object (all its parts): true if it is hit before hit.t (then
  // `hit` is updated; in shadow mode only owner and box are set).
  template <bool shadow>
  bool test_static(int32_t index, const Ray& r, Hit& hit) const {
    const Box& b = s_.boxes[index];
    double t;
    int ax;
    if (!slab<!shadow>(b.lo, b.hi, r, hit.t, t, ax)) return false;
    if (!shadow && !before(t, SurfacePoint::kStatic, index, hit)) return false;
    hit.owner = SurfacePoint::kStatic;
    hit.box = index;
    if (shadow) return true;
    hit.t = t;
    hit.axis = ax;
    hit.sign = r.d[ax] > 0 ? -1 : 1;
    return true;
  }
  template <bool shadow>
  bool test_object(int32_t k, const Ray& r, Hit& hit) const {
    double te;
    if (!overlaps(obj_box_[k], r, hit.t, te)) return false;
    const Eigen::Isometry3d& T = to_world_[k];
    const auto rt = T.linear().transpose();
    const Ray lr = make_ray(rt * (r.o - T.translation()), rt * r.d);
    const Object& o = s_.objects[k];
    bool found = false;
    for (size_t i = 0; i < o.parts.size(); ++i) {
      double t;
      int ax;
      if (!slab<!shadow>(o.parts[i].lo, o.parts[i].hi, lr, hit.t, t, ax)) continue;
      if (!shadow && !before(t, k, int32_t(i), hit)) continue;
      hit.owner = k;
      hit.box = int32_t(i);
      if (shadow) return true;
      hit.t = t;
      hit.axis = ax;
      hit.sign = lr.d[ax] > 0 ? -1 : 1;
      hit.p = lr.o + t * lr.d;
      found = true;
    }
    return found;
  }

  // Returns true on any hit (shadow mode stops there); otherwise fills `hit` with the nearest.
  // Collapses the binary hierarchy into one with 4 children per node, boxes in float (padded
  // outwards by 1 mm + 1e-6 relative, so that the float test never culls what the exact double
  // test would hit), tested 4 at a time.
  struct Node4 {
    alignas(16) float bmin[3][4];
    alignas(16) float bmax[3][4];
    int32_t ref[4];  // leaf: first entry; inner: Node4 index
    int32_t cnt[4];  // leaf: entry count; inner: 0
    int n = 0;
  };
  static float pad_down(double v) {
    const double p = v - (1e-3 + 1e-6 * std::abs(v));
    float f = float(p);
    if (double(f) > p) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
    return f;
  }
  static float pad_up(double v) {
    const double p = v + (1e-3 + 1e-6 * std::abs(v));
    float f = float(p);
    if (double(f) < p) f = std::nextafter(f, std::numeric_limits<float>::infinity());
    return f;
  }
  int collapse(int b) {
    std::vector<int> kids;
    if (nodes_[b].count > 0) kids.push_back(b);
    else kids = {b + 1, nodes_[b].right};
    while (kids.size() < 4) {
      int best = -1;
      double best_area = -1;
      for (size_t k = 0; k < kids.size(); ++k)
        if (nodes_[kids[k]].count == 0 && area(nodes_[kids[k]].box) > best_area) {
          best_area = area(nodes_[kids[k]].box);
          best = int(k);
        }
      if (best < 0) break;
      const int c = kids[best];
      kids[best] = c + 1;
      kids.insert(kids.begin() + best + 1, nodes_[c].right);
    }
    const int id = int(nodes4_.size());
    nodes4_.emplace_back();
    Node4 q;
    q.n = int(kids.size());
    for (int k = 0; k < 4; ++k) {
      const AABB& bb = nodes_[kids[std::min(k, q.n - 1)]].box;
      q.bmin[0][k] = pad_down(bb.lo.x());
      q.bmin[1][k] = pad_down(bb.lo.y());
      q.bmin[2][k] = pad_down(bb.lo.z());
      q.bmax[0][k] = pad_up(bb.hi.x());
      q.bmax[1][k] = pad_up(bb.hi.y());
      q.bmax[2][k] = pad_up(bb.hi.z());
      q.ref[k] = 0;
      q.cnt[k] = 0;
    }
    for (int k = 0; k < q.n; ++k) {
      const Node& c = nodes_[kids[k]];
      if (c.count > 0) {
        q.ref[k] = c.first;
        q.cnt[k] = c.count;
      } else {
        q.ref[k] = collapse(kids[k]);
      }
    }
    nodes4_[id] = q;
    return id;
  }

  // Returns true on any hit (shadow mode stops there); otherwise fills `hit` with the nearest.
  template <bool shadow>
  bool traverse(const Ray& r, Hit& hit) const {
    if (nodes4_.empty()) return false;
    struct Item {
      int32_t ref, cnt;
      float tnear;
    };
    Item stack[256];
    int sp = 0;
    stack[sp++] = {0, 0, 0.0f};
    const float ox = float(r.o.x()), oy = float(r.o.y()), oz = float(r.o.z());
    const float ix = float(r.inv.x()), iy = float(r.inv.y()), iz = float(r.inv.z());
    const float oix = ox * ix, oiy = oy * iy, oiz = oz * iz;
    auto tmax_f = [&] { return float(hit.t) * (1.0f + 1e-6f) + 1e-6f; };  // rounded outwards
    bool found = false;
    while (sp > 0) {
      const Item it = stack[--sp];
      if (it.tnear > tmax_f()) continue;  // a nearer hit was found meanwhile
      if (it.cnt > 0) {
        for (int i = it.ref; i < it.ref + it.cnt; ++i) {
          const Entry& e = entries_[i];
          const bool h = e.owner == SurfacePoint::kStatic ? test_static<shadow>(e.index, r, hit) : test_object<shadow>(e.owner, r, hit);
          if (h && shadow) return true;
          found = found || h;
        }
        continue;
      }
      const Node4& q = nodes4_[it.ref];
      alignas(16) float tn[4];
      int mask = 0;
#if defined(__SSE2__)
      {
        const __m128 vix = _mm_set1_ps(ix), viy = _mm_set1_ps(iy), viz = _mm_set1_ps(iz);
        const __m128 voix = _mm_set1_ps(oix), voiy = _mm_set1_ps(oiy), voiz = _mm_set1_ps(oiz);
        __m128 t0 = _mm_sub_ps(_mm_mul_ps(_mm_load_ps(q.bmin[0]), vix), voix);
        __m128 t1 = _mm_sub_ps(_mm_mul_ps(_mm_load_ps(q.bmax[0]), vix), voix);
        __m128 vn = _mm_max_ps(_mm_setzero_ps(), _mm_min_ps(t0, t1)), vf = _mm_max_ps(t0, t1);
        t0 = _mm_sub_ps(_mm_mul_ps(_mm_load_ps(q.bmin[1]), viy), voiy);
        t1 = _mm_sub_ps(_mm_mul_ps(_mm_load_ps(q.bmax[1]), viy), voiy);
        vn = _mm_max_ps(vn, _mm_min_ps(t0, t1));
        vf = _mm_min_ps(vf, _mm_max_ps(t0, t1));
        t0 = _mm_sub_ps(_mm_mul_ps(_mm_load_ps(q.bmin[2]), viz), voiz);
        t1 = _mm_sub_ps(_mm_mul_ps(_mm_load_ps(q.bmax[2]), viz), voiz);
        vn = _mm_max_ps(vn, _mm_min_ps(t0, t1));
        vf = _mm_min_ps(vf, _mm_max_ps(t0, t1));
        const __m128 ok = _mm_and_ps(_mm_cmple_ps(vn, vf), _mm_cmple_ps(vn, _mm_set1_ps(tmax_f())));
        mask = _mm_movemask_ps(ok) & ((1 << q.n) - 1);
        _mm_store_ps(tn, vn);
      }
#else
      {
        const float tm = tmax_f();
        for (int k = 0; k < q.n; ++k) {
          float t0 = q.bmin[0][k] * ix - oix, t1 = q.bmax[0][k] * ix - oix;
          float a = std::max(0.0f, std::min(t0, t1)), b = std::max(t0, t1);
          t0 = q.bmin[1][k] * iy - oiy;
          t1 = q.bmax[1][k] * iy - oiy;
          a = std::max(a, std::min(t0, t1));
          b = std::min(b, std::max(t0, t1));
          t0 = q.bmin[2][k] * iz - oiz;
          t1 = q.bmax[2][k] * iz - oiz;
          a = std::max(a, std::min(t0, t1));
          b = std::min(b, std::max(t0, t1));
          tn[k] = a;
          if (a <= b && a <= tm) mask |= 1 << k;
        }
      }
#endif
      if (!mask) continue;
      // Push the hit children far to near, so that the nearest is popped first.
      int order[4], m = 0;
      for (int k = 0; k < 4; ++k)
        if (mask & (1 << k)) {
          int j = m++;
          while (j > 0 && tn[order[j - 1]] < tn[k]) {
            order[j] = order[j - 1];
            --j;
          }
          order[j] = k;
        }
      for (int j = 0; j < m; ++j) stack[sp++] = {q.ref[order[j]], q.cnt[order[j]], tn[order[j]]};
    }
    return found;
  }

  const Scene& s_;
  std::vector<Entry> entries_;
  std::vector<Node> nodes_;
  std::vector<Node4> nodes4_;
  std::vector<Eigen::Isometry3d> to_world_;
  std::vector<Eigen::Matrix3d> shade_rot_;
  std::vector<AABB> obj_box_;
};

template <class F>
void parallel_rows(int height, int threads, F&& f) {
  threads = std::max(1, std::min(threads, height));
  if (threads == 1) {
    for (int y = 0; y < height; ++y) f(y);
    return;
  }
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k)
    pool.emplace_back([&, k] {
      for (int y = k; y < height; y += threads) f(y);
    });
  for (auto& t : pool) t.join();
}

Eigen::Vector3d axis_normal(int axis, int sign) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  n[axis] = sign;
  return n;
}

// Colour of a ray (camera-space direction d_cam with z = 1, world direction d).
// Colour of a traced ray; inv_f: angular size of the texture filter (radians; one pixel).
Eigen::Vector3d hit_colour(const Scene& s, const Geometry& g, const Ray& r, double inv_f, const Hit& hit) {
  const double len = r.d.norm();
  if (hit.owner == SurfacePoint::kSky) return sky_colour(s, (1.0 / len) * r.d, inv_f);
  SurfaceSample ss;
  const Eigen::Vector3d n_local = axis_normal(hit.axis, hit.sign);
  Eigen::Vector3d n_world;
  ss.axis = hit.axis;
  ss.sign = hit.sign;
  ss.p = hit.p;
  if (hit.owner == Hit::kGround) {
    ss.material = Material::Ground;
    n_world = n_local;
  } else if (hit.owner == SurfacePoint::kStatic) {
    const Box& b = s.boxes[hit.box];
    ss.material = b.material;
    ss.seed = b.seed;
    ss.lo = b.lo;
    ss.hi = b.hi;
    n_world = n_local;
  } else {
    const Box& b = s.objects[hit.owner].parts[hit.box];
    ss.material = b.material;
    ss.seed = b.seed;
    ss.lo = b.lo;
    ss.hi = b.hi;
    n_world = g.shade_rotation(hit.owner) * n_local;
  }
  // Footprint of the sample on the surface: distance x angular size, stretched by the incidence.
  const double dist = hit.t * len;
  const Eigen::Vector3d nw_true =
      hit.owner >= 0 ? Eigen::Vector3d(g.to_world(hit.owner).linear() * n_local) : n_local;
  const double cosi = std::max(std::abs(nw_true.dot(r.d)) / len, 0.25);
  const double fp = dist * inv_f / cosi;
  return shade(s, surface_albedo(s, ss, fp), n_world);
}

// Identity of the surface a ray hit (sky, or owner + box + face), for edge detection.
inline uint64_t surface_key(const Hit& h) {
  return (uint64_t(uint32_t(h.owner + 8)) << 40) ^ (uint64_t(uint32_t(h.box + 1)) << 3) ^ uint64_t(h.axis * 2 + (h.sign > 0));
}

}  // namespace

View render_view(const Scene& scene, const Intrinsics& K, int frame, int camera, const RenderOptions& opt) {
  const Geometry g(scene, double(frame));
  const Eigen::Isometry3d cw = scene.camera_to_world(double(frame), camera);
  const int W = K.width, H = K.height, ss = std::max(1, opt.supersample);
  View v;
  v.width = W;
  v.height = H;
  v.rgb.assign(size_t(W) * H * 3, 0);
  v.depth.assign(size_t(W) * H, std::numeric_limits<float>::infinity());
  v.label.assign(size_t(W) * H, 0);
  v.points.assign(size_t(W) * H, SurfacePoint{});
  auto ray_at = [&](double u, double w) {
    const Eigen::Vector3d d{(u - K.cx) / K.fx, (w - K.cy) / K.fy, 1.0};
    return make_ray(cw.translation(), cw.linear() * d);
  };
  // Adaptive mode: the surface hit at every pixel corner; a pixel whose corners and centre all
  // hit one face is shaded once with a pixel-sized footprint (the textures are band-limited),
  // the others get ss x ss samples (textures band-limited to the pixel in both cases).
  std::vector<uint64_t> corner;
  if (opt.adaptive && ss > 1) {
    corner.assign(size_t(W + 1) * (H + 1), 0);
    parallel_rows(H + 1, opt.threads, [&](int j) {
      Hit prev;
      for (int i = 0; i <= W; ++i) {
        Hit h;
        g.nearest(ray_at(i - 0.5, j - 0.5), kInf, h, &prev);
        corner[size_t(j) * (W + 1) + i] = surface_key(h);
        prev = h;
      }
    });
  }
  parallel_rows(H, opt.threads, [&](int y) {
    Hit prev;  // hints come from the previous pixel of the row: the same for any thread count
    for (int x = 0; x < W; ++x) {
      const size_t idx = size_t(y) * W + x;
      const Ray rc = ray_at(x, y);
      Hit centre;
      g.nearest(rc, kInf, centre, &prev);
      prev = centre;
      bool uniform = ss == 1;
      if (!corner.empty()) {
        const uint64_t k = surface_key(centre);
        const size_t c0 = size_t(y) * (W + 1) + x;
        uniform = corner[c0] == k && corner[c0 + 1] == k && corner[c0 + W + 1] == k && corner[c0 + W + 2] == k;
      }
      Eigen::Vector3d acc = Eigen::Vector3d::Zero();
      if (uniform) {
        acc = hit_colour(scene, g, rc, 1.0 / K.fx, centre);
      } else {
        // Textures stay band-limited to the pixel (as in the one-sample case); the samples
        // resolve the geometric edges within it.
        const double inv_f = 1.0 / K.fx;
        for (int sy = 0; sy < ss; ++sy)
          for (int sx = 0; sx < ss; ++sx) {
            if (ss % 2 == 1 && sx == ss / 2 && sy == ss / 2) {
              acc = acc + hit_colour(scene, g, rc, inv_f, centre);
              continue;
            }
            const Ray r = ray_at(x + (sx + 0.5) / ss - 0.5, y + (sy + 0.5) / ss - 0.5);
            Hit hit;
            g.nearest(r, kInf, hit, &centre);
            acc = acc + hit_colour(scene, g, r, inv_f, hit);
          }
        acc = (1.0 / (ss * ss)) * acc;
      }
      v.rgb[idx * 3 + 0] = uint8_t(std::lround(std::clamp(acc.x(), 0.0, 1.0) * 255.0));
      v.rgb[idx * 3 + 1] = uint8_t(std::lround(std::clamp(acc.y(), 0.0, 1.0) * 255.0));
      v.rgb[idx * 3 + 2] = uint8_t(std::lround(std::clamp(acc.z(), 0.0, 1.0) * 255.0));
      SurfacePoint& sp = v.points[idx];
      if (centre.owner == SurfacePoint::kSky) {
        sp.owner = SurfacePoint::kSky;
        sp.p = (1.0 / rc.d.norm()) * rc.d;  // not normalized(), which divides
      } else {
        v.depth[idx] = float(centre.t);  // camera z, since the camera-space direction has z = 1
        if (centre.owner >= 0) {
          sp.owner = centre.owner;
          sp.p = centre.p;
          const Object& o = scene.objects[centre.owner];
          if (o.moving()) v.label[idx] = o.label;
        } else {
          sp.owner = SurfacePoint::kStatic;
          sp.p = centre.p;
        }
      }
    }
  });
  return v;
}

MotionGT motion_ground_truth(const Scene& scene, const Intrinsics& K, const View& left, int frame, int threads) {
  const Geometry g0(scene, double(frame)), g1(scene, double(frame + 1));
  const Eigen::Isometry3d c2_0 = scene.camera_to_world(frame, 2), c3_0 = scene.camera_to_world(frame, 3);
  const Eigen::Isometry3d c2_1 = scene.camera_to_world(frame + 1, 2), c3_1 = scene.camera_to_world(frame + 1, 3);
  const Eigen::Isometry3d w2_0 = c2_0.inverse(), w3_0 = c3_0.inverse(), w2_1 = c2_1.inverse(), w3_1 = c3_1.inverse();
  std::vector<Eigen::Isometry3d> obj0(scene.objects.size()), obj1(scene.objects.size());
  for (size_t k = 0; k < scene.objects.size(); ++k) {
    obj0[k] = scene.object_to_world(int(k), frame);
    obj1[k] = scene.object_to_world(int(k), frame + 1);
  }
  const int W = left.width, H = left.height;
  const double fB = K.fx * kBaseline;
  MotionGT m;
  m.width = W;
  m.height = H;
  const size_t n = size_t(W) * H;
  m.flow_u.assign(n, 0);
  m.flow_v.assign(n, 0);
  m.flow_occ.assign(n, 0);
  m.flow_noc.assign(n, 0);
  m.disp0_occ.assign(n, 0);
  m.disp0_noc.assign(n, 0);
  m.disp1_occ.assign(n, 0);
  m.disp1_noc.assign(n, 0);
  m.obj_map.assign(n, 0);
  auto in_view = [&](double u, double v) { return u >= -0.5 && u < W - 0.5 && v >= -0.5 && v < H - 0.5; };
  auto project = [&](const Eigen::Vector3d& pc, double& u, double& v) {
    u = K.fx * pc.x() / pc.z() + K.cx;
    v = K.fy * pc.y() / pc.z() + K.cy;
  };
  // Visible from camera centre c: nothing between c and X (the point's own surface is at t = 1).
  auto visible = [](const Geometry& g, const Eigen::Vector3d& c, const Eigen::Vector3d& X, Hit& last) {
    return !g.any(make_ray(c, X - c), 1.0 - 1e-5, &last);
  };
  parallel_rows(H, threads, [&](int y) {
    Hit last_sky, last3_0, last2_1, last3_1;  // occluders of the previous pixel, tried first
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y) * W + x;
      const SurfacePoint& sp = left.points[i];
      if (sp.owner == SurfacePoint::kSky) {
        const Eigen::Vector3d dc = w2_1.linear() * sp.p;
        if (dc.z() <= 1e-9) continue;
        double u, v;
        project(dc, u, v);
        const double fu = u - x, fv = v - y;
        if (std::abs(fu) >= 511.9 || std::abs(fv) >= 511.9) continue;
        m.flow_u[i] = float(fu);
        m.flow_v[i] = float(fv);
        m.flow_occ[i] = 1;
        m.flow_noc[i] = in_view(u, v) && !g1.any(make_ray(c2_1.translation(), sp.p), kInf, &last_sky);
        continue;
      }
      const bool object = sp.owner >= 0;
      const Eigen::Vector3d X0 = object ? Eigen::Vector3d(obj0[sp.owner] * sp.p) : sp.p;
      const Eigen::Vector3d X1 = object ? Eigen::Vector3d(obj1[sp.owner] * sp.p) : sp.p;
      if (object && scene.objects[sp.owner].moving()) m.obj_map[i] = scene.objects[sp.owner].label;
      // Frame t, stereo.
      const Eigen::Vector3d p2 = w2_0 * X0;
      if (p2.z() > 1e-6) {
        const double d0 = fB / p2.z();
        if (d0 < kMaxDepthPng) {  // the disparity PNG holds up to 255.996 px
          m.disp0_occ[i] = float(d0);
          const Eigen::Vector3d p3 = w3_0 * X0;
          double u3, v3;
          project(p3, u3, v3);
          if (p3.z() > 1e-6 && in_view(u3, v3) && visible(g0, c3_0.translation(), X0, last3_0))
            m.disp0_noc[i] = float(d0);
        }
      }
      // Frame t+1.
      const Eigen::Vector3d q2 = w2_1 * X1;
      if (q2.z() <= 1e-3) continue;
      double u, v;
      project(q2, u, v);
      const double fu = u - x, fv = v - y;
      const double d1 = fB / q2.z();
      const bool d1_ok = d1 < kMaxDepthPng;
      if (d1_ok) m.disp1_occ[i] = float(d1);
      if (std::abs(fu) >= 511.9 || std::abs(fv) >= 511.9) continue;
      m.flow_u[i] = float(fu);
      m.flow_v[i] = float(fv);
      m.flow_occ[i] = 1;
      if (in_view(u, v) && visible(g1, c2_1.translation(), X1, last2_1)) {
        m.flow_noc[i] = 1;
        const Eigen::Vector3d q3 = w3_1 * X1;
        double u3, v3;
        project(q3, u3, v3);
        if (d1_ok && q3.z() > 1e-6 && in_view(u3, v3) && visible(g1, c3_1.translation(), X1, last3_1))
          m.disp1_noc[i] = float(d1);
      }
    }
  });
  return m;
}

}  // namespace epc::data::synth
