// Procedural textures of epc-synth: value-noise fBm, filtered pulse trains for bricks, slabs,
// windows and road markings, and per-material patterns. All patterns are band-limited to the
// sample footprint (octaves and edges finer than it fade to their mean), which is what keeps
// supersampled frames free of texture aliasing and consecutive frames photometrically
// consistent.
#include "data/synth_texture.hpp"

#include <algorithm>
#include <cmath>

#include "data/synth_random.hpp"

namespace epc::data::synth {
namespace {

inline double clamp01(double x) { return x < 0 ? 0 : x > 1 ? 1 : x; }
inline double smoothstep(double a, double b, double x) {
  const double t = clamp01((x - a) / (b - a));
  return t * t * (3 - 2 * t);
}
inline Eigen::Vector3d mix(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t) { return a + t * (b - a); }
inline Eigen::Vector3d grey(double g) { return Eigen::Vector3d::Constant(g); }

// Weight of a feature of size `cell` sampled with footprint fp: 1 when cell >= 2 fp, 0 when cell <= fp.
inline double aa(double cell, double fp) { return clamp01(cell / fp - 1.0); }

inline double vnoise(double x, double y, uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int32_t ix = int32_t(fx), iy = int32_t(fy);
  double tx = x - fx, ty = y - fy;
  tx = tx * tx * tx * (tx * (tx * 6 - 15) + 10);
  ty = ty * ty * ty * (ty * (ty * 6 - 15) + 10);
  const double a = unit(hash2(ix, iy, seed)), b = unit(hash2(ix + 1, iy, seed));
  const double c = unit(hash2(ix, iy + 1, seed)), d = unit(hash2(ix + 1, iy + 1, seed));
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

// Band-limited fBm, about -1..1 (mean 0): `octaves` octaves from cell size `cell` down, gain 0.55.
double fbm(double x, double y, uint32_t seed, double cell, int octaves, double fp) {
  double sum = 0, norm = 0, amp = 1, c = cell;
  for (int k = 0; k < octaves; ++k) {
    const double w = aa(c, fp);
    if (w > 0) sum += amp * w * (vnoise(x / c, y / c, seed + 0x9E37u * uint32_t(k)) - 0.5);
    norm += amp;
    amp *= 0.55;
    c *= 0.5;
  }
  return 2.0 * sum / norm;
}

// Fraction of the footprint [x - fp/2, x + fp/2] inside [a, b].
inline double box1(double x, double a, double b, double fp) {
  const double h = 0.5 * fp;
  return clamp01((std::min(x + h, b) - std::max(x - h, a)) / fp);
}
// Fraction of the footprint covered by the lines [k p, k p + w] (a filtered pulse train).
inline double pulse_integral(double x, double p, double w) {
  const double n = std::floor(x / p);
  return n * w + std::min(x - n * p, w);
}
inline double lines(double x, double p, double w, double fp) {
  const double h = 0.5 * fp;
  return clamp01((pulse_integral(x + h, p, w) - pulse_integral(x - h, p, w)) / fp);
}
// Random value in [-0.5, 0.5) per cell of size c, faded out when cells are below the footprint.
inline double cell_tone(double x, double y, double cx, double cy, uint32_t seed, double fp) {
  const double w = aa(std::min(cx, cy) * 0.5, fp);
  if (w <= 0) return 0;
  return w * (unit(hash2(int32_t(std::floor(x / cx)), int32_t(std::floor(y / cy)), seed)) - 0.5);
}
inline double param(uint32_t seed, uint32_t k) { return unit(hash_u32(seed ^ (0x632BE5ABu * (k + 1)))); }

// Face coordinates: (a, b) span the face; axis 0 -> (z, y), 1 -> (x, z), 2 -> (x, y).
inline void face_coords(const SurfaceSample& s, double& a, double& b) {
  if (s.axis == 0) { a = s.p.z(); b = s.p.y(); }
  else if (s.axis == 1) { a = s.p.x(); b = s.p.z(); }
  else { a = s.p.x(); b = s.p.y(); }
}

// ---------------------------------------------------------------------------------------------
Eigen::Vector3d ground(const Scene& sc, const SurfaceSample& s, double fp) {
  const double x = s.p.x(), z = s.p.z(), ax = std::abs(x);
  const uint32_t seed = sc.look.seed;
  if (ax < sc.parking_half_width || sc.near_junction(z, z, sc.junction_half_width)) {  // street, side streets
    double g = sc.look.asphalt * (1.0 + 0.2 * fbm(x, z, seed, 3.0, 4, fp) + 0.22 * fbm(x, z, seed + 13, 0.35, 4, fp) +
                                  0.15 * fbm(x, z, seed + 11, 0.05, 2, fp));
    // Tar seams and oil stains: sparse dark blobs.
    g *= 1.0 - 0.35 * smoothstep(0.45, 0.75, fbm(x * 0.7, z * 0.25, seed + 17, 1.5, 3, fp));
    if (ax > sc.road_half_width) g *= 0.92;  // parking strip: older asphalt
    // Repair patches: one rectangle per 7 m cell, in a quarter of the cells.
    const double cell = 7.0;
    const int32_t ci = int32_t(std::floor(x / cell)), cj = int32_t(std::floor(z / cell));
    const uint32_t h = hash2(ci, cj, seed + 77);
    if (unit(h) < 0.25) {
      const double x0 = ci * cell + 0.5 + 2.5 * param(h, 1), x1 = x0 + 1.0 + 3.0 * param(h, 2);
      const double z0 = cj * cell + 0.5 + 2.5 * param(h, 3), z1 = z0 + 1.0 + 3.0 * param(h, 4);
      g *= 1.0 + (param(h, 5) - 0.6) * 0.35 * box1(x, x0, x1, fp) * box1(z, z0, z1, fp);
    }
    Eigen::Vector3d c = grey(g).cwiseProduct(Eigen::Vector3d{1.0, 1.0, 1.04});
    // Markings: centre line (solid), lane line (dashed), edge lines, zebra crossings.
    double m = box1(x, -1.81, -1.69, fp);
    m = std::max(m, box1(x, 1.69, 1.81, fp) * lines(z, 9.0, 3.0, fp));
    m = std::max(m, box1(ax, sc.road_half_width - 0.2, sc.road_half_width - 0.05, fp));
    for (double zc : sc.crossings) {
      if (std::abs(z - zc) > 3.0) continue;
      m = std::max(m, box1(z, zc - 2.0, zc + 2.0, fp) * box1(ax, 0, sc.road_half_width - 0.4, fp) * lines(x + 0.25, 1.0, 0.5, fp));
      m = std::max(m, box1(z, zc - 2.9, zc - 2.5, fp) * box1(x, -0.2, sc.road_half_width - 0.4, fp));  // stop line
    }
    if (m > 0) {
      const double wear = 0.72 + 0.28 * (0.5 + 0.5 * fbm(x, z, seed + 5, 0.6, 4, fp));
      c = mix(c, {0.86, 0.86, 0.82}, m * wear);
    }
    return c;
  }
  // Verge: grass with dirt patches.
  const double n = fbm(x, z, seed + 21, 4.0, 8, fp);
  const double dirt = smoothstep(0.15, 0.45, fbm(x, z, seed + 23, 6.0, 3, fp));
  Eigen::Vector3d c = mix(sc.look.verge, {0.42, 0.36, 0.28}, dirt);
  return c * (1.0 + 0.35 * n);
}

Eigen::Vector3d sidewalk(const Scene& sc, const SurfaceSample& s, double fp) {
  const uint32_t seed = s.seed;
  if (s.axis == 1) {  // top: 0.6 m slabs with joints
    const double x = s.p.x(), z = s.p.z();
    double g = 0.62 + 0.08 * fbm(x, z, seed, 1.5, 6, fp) + 0.1 * cell_tone(x, z, 0.6, 0.6, seed, fp);
    const double joint = std::max(lines(x + 0.02, 0.6, 0.04, fp), lines(z + 0.02, 0.6, 0.04, fp));
    g *= 1.0 - 0.35 * joint;
    return grey(g).cwiseProduct(Eigen::Vector3d{1.0, 0.98, 0.95});
  }
  double a, b;
  face_coords(s, a, b);
  (void)sc;
  return grey(0.7 * (1.0 + 0.1 * fbm(a, b, seed + 3, 0.5, 4, fp)));  // kerb stones
}

Eigen::Vector3d facade(const Scene&, const SurfaceSample& s, double fp) {
  const uint32_t seed = s.seed;
  if (s.axis == 1) return grey(0.28 * (1.0 + 0.3 * fbm(s.p.x(), s.p.z(), seed, 2.0, 6, fp)));  // roof
  // u along the face from its left edge, v height above the box bottom.
  const double u = s.axis == 0 ? s.p.z() - s.lo.z() : s.p.x() - s.lo.x();
  const double span = s.axis == 0 ? s.hi.z() - s.lo.z() : s.hi.x() - s.lo.x();
  const double v = s.hi.y() - s.p.y(), height = s.hi.y() - s.lo.y();
  const int style = int(param(seed, 0) * 4);
  static const Eigen::Vector3d plaster[6] = {{0.85, 0.80, 0.70}, {0.78, 0.72, 0.60}, {0.90, 0.88, 0.84},
                                             {0.75, 0.62, 0.50}, {0.70, 0.75, 0.78}, {0.85, 0.70, 0.65}};
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  double t = 0;
  switch (style) {
    case 0: base = plaster[int(param(seed, 1) * 6) % 6]; break;
    case 1: {  // brick, large format (0.5 x 0.25 m) so that it survives at 416 px
      base = Eigen::Vector3d{0.52 + 0.1 * param(seed, 1), 0.26 + 0.06 * param(seed, 2), 0.18 + 0.05 * param(seed, 3)};
      const double row = std::floor(v / 0.25);
      const double shift = std::fmod(row, 2.0) * 0.25;
      t += 0.25 * (aa(0.25, fp) * (unit(hash2(int32_t(std::floor((u + shift) / 0.5)), int32_t(row), seed)) - 0.5));
      const double mortar = std::max(lines(v, 0.25, 0.03, fp), lines(u + shift, 0.5, 0.03, fp));
      base = mix(base, {0.72, 0.70, 0.66}, mortar);
      break;
    }
    case 2: {  // concrete panels
      base = grey(0.55 + 0.15 * param(seed, 1));
      t += 0.12 * cell_tone(u, v, 3.0, 3.0, seed + 9, fp);
      const double joint = std::max(lines(u, 3.0, 0.05, fp), lines(v, 3.0, 0.05, fp));
      base = base * (1.0 - 0.4 * joint);
      break;
    }
    default:
      base = Eigen::Vector3d{0.42 + 0.1 * param(seed, 1), 0.46 + 0.1 * param(seed, 2), 0.5 + 0.1 * param(seed, 3)};
      break;
  }
  // Weathering: stains and vertical streaks.
  t += 0.14 * fbm(u, v, seed + 1, 2.0, 4, fp) + 0.1 * fbm(u, v, seed + 5, 0.25, 3, fp) +
       0.1 * fbm(u * 3.0, v * 0.3, seed + 2, 1.5, 4, fp);
  Eigen::Vector3d c = base * (1.0 + t);
  // Floors, ledges and windows.
  const double floor_h = 2.8 + 0.8 * param(seed, 4);
  const double period = 2.0 + 1.6 * param(seed, 5);
  const double win_w = period * (0.35 + 0.25 * param(seed, 6));
  const double win_h = floor_h * (0.4 + 0.2 * param(seed, 7));
  const double sill = 0.8 + 0.3 * param(seed, 8);
  const int n_win = int(std::floor((span - 0.6) / period));
  if (n_win >= 1 && v < height - 0.6) {
    const double u0 = 0.5 * (span - n_win * period) + 0.5 * (period - win_w);
    const double ug = u - u0;
    const double in_u = box1(u, u0 - 0.1, u0 + n_win * period, fp);
    const bool shop = param(seed, 9) < 0.4;
    double win, frame;
    double wv0, wv1;
    if (v < floor_h && shop) {  // ground floor shop windows
      wv0 = 0.4;
      wv1 = floor_h - 0.5;
      const double sw = period * 0.85;
      const double su0 = 0.5 * (span - n_win * period) + 0.5 * (period - sw);
      win = box1(v, wv0, wv1, fp) * lines(u - su0, period, sw, fp) * box1(u, su0 - 0.1, su0 + n_win * period, fp);
      frame = box1(v, wv0 - 0.1, wv1 + 0.1, fp) * lines(u - su0 + 0.1, period, sw + 0.2, fp) * box1(u, su0 - 0.2, su0 + n_win * period, fp);
    } else {
      const double vf = v - sill;
      win = lines(vf, floor_h, win_h, fp) * lines(ug, period, win_w, fp) * in_u;
      frame = lines(vf + 0.08, floor_h, win_h + 0.16, fp) * lines(ug + 0.08, period, win_w + 0.16, fp) * in_u;
    }
    const double ledge = lines(v + 0.1, floor_h, 0.2, fp) * box1(v, 0.5, height - 0.3, fp);
    c = mix(c, c * 0.8, ledge);
    c = mix(c, {0.85, 0.85, 0.82}, std::max(0.0, frame - win));
    if (win > 0) {
      const double wi = std::floor(ug / period), wj = std::floor((v - sill) / floor_h);
      const uint32_t hw = hash2(int32_t(wi), int32_t(wj), seed + 31);
      const double aw = aa(period * 0.5, fp);
      Eigen::Vector3d glass = Eigen::Vector3d{0.14, 0.17, 0.22} * (1.0 + 0.6 * fbm(u, v * 2.0, seed + 4, 1.0, 5, fp));
      glass = glass + grey(0.18 * aw * (unit(hw) - 0.3));                 // reflections per window
      if (unit(hash_u32(hw)) < 0.3)                                        // curtains
        glass = mix(glass, {0.75, 0.68, 0.55}, aw * 0.8 * box1(std::fmod(v - sill + 10 * floor_h, floor_h), 0.0, win_h * 0.5, fp));
      c = mix(c, glass, win);
    }
  }
  return c;
}

Eigen::Vector3d wall(const Scene&, const SurfaceSample& s, double fp) {
  const uint32_t seed = s.seed;
  double a, b;
  face_coords(s, a, b);
  if (s.axis == 1) return grey(0.75 * (1.0 + 0.1 * fbm(a, b, seed, 0.5, 4, fp)));  // coping
  const double v = s.hi.y() - s.p.y();
  const Eigen::Vector3d base = param(seed, 0) < 0.5 ? Eigen::Vector3d{0.72, 0.66, 0.55}
                                                    : Eigen::Vector3d{0.6, 0.6, 0.58};
  if (param(seed, 1) < 0.6) {  // stone blocks 0.6 x 0.3
    const double row = std::floor(v / 0.3), shift = std::fmod(row, 2.0) * 0.3;
    const double tone = 0.3 * aa(0.3, fp) * (unit(hash2(int32_t(std::floor((a + shift) / 0.6)), int32_t(row), seed)) - 0.5);
    const double mortar = std::max(lines(v, 0.3, 0.035, fp), lines(a + shift, 0.6, 0.035, fp));
    return mix(base * (1.0 + tone + 0.12 * fbm(a, v, seed + 1, 0.8, 5, fp)), grey(0.35), mortar);
  }
  const double joint = lines(a, 2.0, 0.04, fp);
  return base * (1.0 + 0.15 * fbm(a, v, seed + 2, 1.5, 7, fp)) * (1.0 - 0.5 * joint);
}

Eigen::Vector3d foliage(const Scene&, const SurfaceSample& s, double fp) {
  double a, b;
  face_coords(s, a, b);
  const uint32_t seed = s.seed;
  const Eigen::Vector3d base{0.14 + 0.12 * param(seed, 0), 0.28 + 0.16 * param(seed, 1), 0.08 + 0.08 * param(seed, 2)};
  const double n1 = fbm(a, b, seed, 1.2, 7, fp), n2 = fbm(a, b, seed + 5, 0.15, 3, fp);
  Eigen::Vector3d c = base * (0.85 + 0.75 * n1 + 0.45 * n2);
  return mix(c, {0.45, 0.5, 0.15}, 0.3 * smoothstep(0.2, 0.6, fbm(a, b, seed + 9, 2.0, 2, fp)));
}

Eigen::Vector3d trunk(const Scene&, const SurfaceSample& s, double fp) {
  double a, b;
  face_coords(s, a, b);
  return Eigen::Vector3d{0.33, 0.24, 0.16} * (0.9 + 0.35 * fbm(a * 4.0, b * 0.5, s.seed, 0.5, 4, fp));
}

Eigen::Vector3d pole(const Scene&, const SurfaceSample& s, double fp) {
  double a, b;
  face_coords(s, a, b);
  return grey(0.5 * (1.0 + 0.08 * fbm(a, b, 99 + s.seed, 0.5, 3, fp)));
}

Eigen::Vector3d sign(const Scene&, const SurfaceSample& s, double fp) {
  if (!(s.axis == 2 && s.sign < 0)) return grey(0.5);
  const double hw = 0.5 * (s.hi.x() - s.lo.x());
  const double dx = (s.p.x() - 0.5 * (s.lo.x() + s.hi.x())) / hw, dy = (s.p.y() - 0.5 * (s.lo.y() + s.hi.y())) / hw;
  const double r = std::sqrt(dx * dx + dy * dy), e = std::max(fp / hw, 1e-3);
  const int kind = int(s.seed % 3);
  Eigen::Vector3d c = grey(0.55);
  if (kind == 0) {  // speed limit: white disc, red ring, black numerals
    const double disc = smoothstep(0.95 + e, 0.95 - e, r);
    c = mix(c, {0.92, 0.92, 0.9}, disc);
    c = mix(c, {0.75, 0.08, 0.08}, disc * smoothstep(0.68 - e, 0.68 + e, r));
    const double digits = box1(dy, -0.35, 0.35, e) * (box1(dx, -0.38, -0.12, e) + box1(dx, 0.08, 0.36, e)) *
                          (1.0 - box1(dy, -0.18, 0.18, e) * (box1(dx, -0.3, -0.2, e) + box1(dx, 0.16, 0.28, e)));
    c = mix(c, grey(0.08), clamp01(digits));
  } else if (kind == 1) {  // blue disc with a white arrow
    const double disc = smoothstep(0.95 + e, 0.95 - e, r);
    c = mix(c, {0.1, 0.25, 0.65}, disc);
    const double arrow = box1(dx, -0.12, 0.12, e) * box1(dy, -0.2, 0.6, e) +
                         box1(dy, -0.6, -0.2, e) * box1(std::abs(dx), -1.0, (dy + 0.6) * 1.2, e);
    c = mix(c, grey(0.95), clamp01(arrow));
  } else {  // priority road: yellow diamond in white
    const double d = std::abs(dx) + std::abs(dy);
    c = mix(c, grey(0.92), smoothstep(0.98 + e, 0.98 - e, d));
    c = mix(c, grey(0.1), smoothstep(0.78 + e, 0.78 - e, d));
    c = mix(c, {0.95, 0.75, 0.1}, smoothstep(0.68 + e, 0.68 - e, d));
  }
  return c;
}

Eigen::Vector3d car_colour(uint32_t seed) {
  static const Eigen::Vector3d palette[10] = {{0.88, 0.88, 0.88}, {0.68, 0.70, 0.72}, {0.42, 0.43, 0.45},
                                              {0.07, 0.07, 0.08}, {0.10, 0.14, 0.34}, {0.62, 0.08, 0.07},
                                              {0.14, 0.28, 0.19}, {0.74, 0.67, 0.52}, {0.20, 0.34, 0.58},
                                              {0.84, 0.68, 0.14}};
  return palette[hash_u32(seed) % 10];
}

Eigen::Vector3d car_body(const Scene&, const SurfaceSample& s, double fp) {
  const uint32_t seed = s.seed;
  const Eigen::Vector3d body = car_colour(seed);
  const double h = -s.p.y();  // height above the ground
  const double W = s.hi.x() - s.lo.x(), L = s.hi.z() - s.lo.z();
  Eigen::Vector3d c = body * (1.0 + 0.05 * fbm(s.p.x() + s.p.y(), s.p.z(), seed, 0.6, 4, fp));
  if (s.axis == 1) return s.sign < 0 ? c : grey(0.05);  // bonnet / boot; underside
  if (s.axis == 0) {  // sides: door seams, rubbing strip, sill, handles
    const double z = s.p.z();
    double d = std::max(box1(z, -0.06 * L - 0.012, -0.06 * L + 0.012, fp), box1(z, 0.2 * L - 0.012, 0.2 * L + 0.012, fp));
    d = std::max(d, box1(h, 0.47, 0.53, fp));
    d = std::max(d, box1(h, 0.85, 0.89, fp) * (box1(z, -0.02 * L, 0.06 * L, fp) + box1(z, 0.24 * L, 0.32 * L, fp)));
    c = mix(c, grey(0.08), d);
    return mix(c, c * 0.45, box1(h, 0.25, 0.40, fp));
  }
  const double x = s.p.x(), ax = std::abs(x);
  c = mix(c, grey(0.12), box1(h, 0.25, 0.45, fp));  // bumper
  const double plate = box1(ax, -1, 0.26, fp) * box1(h, 0.38, 0.5, fp);
  if (s.sign > 0) {  // front: headlights, grille
    c = mix(c, grey(0.08), box1(ax, -1, 0.42, fp) * box1(h, 0.58, 0.76, fp));
    c = mix(c, {0.92, 0.92, 0.86}, box1(ax, W / 2 - 0.45, W / 2 - 0.07, fp) * box1(h, 0.72, 0.88, fp));
  } else {  // back: tail lights
    c = mix(c, {0.72, 0.06, 0.05}, box1(ax, W / 2 - 0.38, W / 2 - 0.06, fp) * box1(h, 0.74, 0.94, fp));
    c = mix(c, {0.95, 0.6, 0.1}, box1(ax, W / 2 - 0.38, W / 2 - 0.28, fp) * box1(h, 0.74, 0.94, fp));
  }
  c = mix(c, grey(0.92), plate);
  // Plate characters: a few dark blocks.
  const double chars = plate * box1(h, 0.41, 0.47, fp) * lines(x + 0.2, 0.07, 0.04, fp) * box1(ax, -1, 0.2, fp);
  return mix(c, grey(0.1), chars);
}

Eigen::Vector3d car_cabin(const Scene&, const SurfaceSample& s, double fp) {
  const uint32_t seed = s.seed;
  const Eigen::Vector3d body = car_colour(seed);
  if (s.axis == 1) return body * (1.0 + 0.05 * fbm(s.p.x(), s.p.z(), seed, 0.6, 4, fp));  // roof
  const double h0 = -s.hi.y(), h1 = -s.lo.y(), h = -s.p.y();
  const double a = s.axis == 0 ? s.p.z() : s.p.x();
  const double a0 = s.axis == 0 ? s.lo.z() : s.lo.x(), a1 = s.axis == 0 ? s.hi.z() : s.hi.x();
  double glass = box1(a, a0 + 0.1, a1 - 0.1, fp) * box1(h, h0 + 0.05, h1 - 0.06, fp);
  if (s.axis == 0) glass *= 1.0 - box1(a, 0.5 * (a0 + a1) - 0.05, 0.5 * (a0 + a1) + 0.05, fp);  // B pillar
  const double rel = clamp01((h - h0) / std::max(h1 - h0, 1e-3));
  Eigen::Vector3d g =
      Eigen::Vector3d{0.08, 0.10, 0.13} + grey(0.25 * rel) + grey(0.1 * fbm(a, h, seed + 3, 0.4, 4, fp));
  return mix(body, g, glass);
}

Eigen::Vector3d wheel(const Scene&, const SurfaceSample& s, double fp) {
  if (s.axis != 0) return grey(0.06);
  const double zc = 0.5 * (s.lo.z() + s.hi.z()), hc = -0.5 * (s.lo.y() + s.hi.y());
  const double dz = s.p.z() - zc, dh = -s.p.y() - hc, rad = 0.5 * (s.hi.z() - s.lo.z());
  const double r = std::sqrt(dz * dz + dh * dh) / rad, e = std::max(fp / rad, 1e-3);
  Eigen::Vector3d c = grey(0.06);
  const double rim = smoothstep(0.62 + e, 0.62 - e, r);
  const double ang = std::atan2(dh, dz);
  const double spokes = 0.5 + 0.5 * std::cos(5.0 * ang);
  const double sw = aa(rad * 0.5 * std::max(r, 0.2), fp);
  c = mix(c, grey(0.55 - 0.25 * sw * smoothstep(0.3, 0.7, spokes) * smoothstep(0.15, 0.3, r)), rim);
  return c;
}

}  // namespace

Eigen::Vector3d surface_albedo(const Scene& scene, const SurfaceSample& s, double fp) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  switch (s.material) {
    case Material::Ground: c = ground(scene, s, fp); break;
    case Material::Sidewalk: c = sidewalk(scene, s, fp); break;
    case Material::Facade: c = facade(scene, s, fp); break;
    case Material::Wall: c = wall(scene, s, fp); break;
    case Material::Foliage: c = foliage(scene, s, fp); break;
    case Material::Trunk: c = trunk(scene, s, fp); break;
    case Material::Pole: c = pole(scene, s, fp); break;
    case Material::Sign: c = sign(scene, s, fp); break;
    case Material::CarBody: c = car_body(scene, s, fp); break;
    case Material::CarCabin: c = car_cabin(scene, s, fp); break;
    case Material::Wheel: c = wheel(scene, s, fp); break;
  }
  return {clamp01(c.x()), clamp01(c.y()), clamp01(c.z())};
}

Eigen::Vector3d shade(const Scene& scene, const Eigen::Vector3d& albedo, const Eigen::Vector3d& n) {
  const double sun = std::max(0.0, n.dot(scene.look.sun));
  const double sky = 0.5 * (1.0 - n.y());  // 1 facing up (y down), 0 facing down
  const double k = 0.38 + 0.22 * sky + 0.6 * sun;
  return {clamp01(albedo.x() * k), clamp01(albedo.y() * k), clamp01(albedo.z() * k)};
}

Eigen::Vector3d sky_colour(const Scene& scene, const Eigen::Vector3d& d, double angular_fp) {
  const Appearance& a = scene.look;
  const double e = -d.y();  // elevation sine
  Eigen::Vector3d c = mix(a.sky_horizon, a.sky_zenith, std::pow(clamp01(e), 0.6));
  const double sd = std::max(0.0, d.dot(a.sun));
  c = c + Eigen::Vector3d{1.0, 0.95, 0.8} * (0.35 * std::pow(sd, 300.0) + 0.12 * std::pow(sd, 12.0));
  if (e > 0.02) {
    // Clouds on a plane above the camera: coordinates d.xz / e (unit height), footprint ~ angle / e^2.
    const double px = d.x() / e, pz = d.z() / e;
    const double fp = angular_fp / (e * e);
    const double n = fbm(px, pz, a.seed + 101, 1.2, 7, fp);
    const double cover = smoothstep(0.55 - a.cloud_cover, 0.9 - a.cloud_cover, 0.5 + 0.5 * n);
    const double fade = smoothstep(0.02, 0.12, e);
    const Eigen::Vector3d cloud =
        grey(0.92 - 0.25 * smoothstep(0.2, 0.9, 0.5 + 0.5 * fbm(px, pz, a.seed + 103, 0.6, 4, fp)));
    c = mix(c, cloud, cover * fade);
  }
  return {clamp01(c.x()), clamp01(c.y()), clamp01(c.z())};
}

}  // namespace epc::data::synth
