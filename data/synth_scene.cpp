// epc-synth scene model: a straight street (three lanes, parking strips, kerbs, pavements),
// buildings, walls, hedges, trees, lamp posts and signs on both sides, a row of buildings
// across the far end, parked cars, cars moving in the lanes, and optionally side streets with
// cars crossing the street. See docs/synth.md.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "data/synth.hpp"
#include "data/synth_random.hpp"

namespace epc::data::synth {
namespace {

// [rot_y(yaw) | (x, y, z)].
Eigen::Isometry3d yaw_pose(double yaw, double x, double y, double z) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = rot_y(yaw);
  pose.translation() = Eigen::Vector3d(x, y, z);
  return pose;
}

}  // namespace

Eigen::Matrix3d rot_y(double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Eigen::Matrix3d r;
  r << c, 0, s, 0, 1, 0, -s, 0, c;
  return r;
}

Intrinsics kitti_intrinsics(int width, int height) {
  Intrinsics k;
  k.width = width;
  k.height = height;
  k.fx = kKittiFx * width / kKittiWidth;
  k.fy = kKittiFy * height / kKittiHeight;
  k.cx = kKittiCx * width / kKittiWidth;
  k.cy = kKittiCy * height / kKittiHeight;
  return k;
}

// ---------------------------------------------------------------------------------------------
// Poses
// ---------------------------------------------------------------------------------------------
Eigen::Isometry3d Scene::camera_to_world(double frame, int camera) const {
  const double tau = frame / options.fps;
  const double z = ego_speed * tau +
                   ego_speed * speed_amp / speed_omega * (std::sin(speed_omega * tau + speed_phase) - std::sin(speed_phase));
  const double x = lateral_amp * std::sin(lateral_omega * tau + lateral_phase);
  const double yaw = yaw_amp * std::sin(yaw_omega * tau + yaw_phase);
  const Eigen::Isometry3d c2 = yaw_pose(yaw, x, 0.0, z);
  if (camera == 3) return c2 * Eigen::Translation3d(kBaseline, 0, 0);
  return c2;
}

Eigen::Isometry3d Scene::object_to_world(int index, double frame) const {
  const Object& o = objects[index];
  switch (o.motion) {
    case Motion::Static: return o.pose;
    case Motion::EgoLocked: return camera_to_world(frame, 2) * o.relative;
    case Motion::Lane: {
      const double tau = frame / options.fps;
      const double dir = std::cos(o.heading) >= 0 ? 1.0 : -1.0;  // +1 along +z, -1 oncoming
      const double z = o.z0 + dir * o.speed * tau;
      const double phase = o.weave_omega * tau + o.weave_phase;
      const double x = o.x0 + o.weave_amp * std::sin(phase);
      // Heading follows the path: dx/dz = weave_amp * omega * cos(phase) / (dir * speed).
      const double dxdt = o.weave_amp * o.weave_omega * std::cos(phase);
      const double yaw = std::atan2(dxdt, dir * o.speed);  // 0 or pi plus the weave
      return yaw_pose(yaw, x, kCameraHeight, z);
    }
    case Motion::Crossing: {
      const double tau = frame / options.fps;
      return yaw_pose(o.heading, o.x0 + std::sin(o.heading) * o.speed * tau, kCameraHeight, o.z0);
    }
  }
  return o.pose;
}

Eigen::Isometry3d Scene::camera_pose_file(int frame, int camera) const {
  if (frame == 0) return Eigen::Isometry3d::Identity();  // exactly
  return camera_to_world(0.0, camera).inverse() * camera_to_world(double(frame), camera);
}

int Scene::moving_count() const {
  int n = 0;
  for (const Object& o : objects) n += o.moving() ? 1 : 0;
  return n;
}

bool Scene::near_junction(double z0, double z1, double half) const {
  for (double zj : junctions)
    if (z1 > zj - half && z0 < zj + half) return true;
  return false;
}

int Scene::ego_locked_object() const {
  for (size_t i = 0; i < objects.size(); ++i)
    if (objects[i].motion == Motion::EgoLocked) return int(i);
  return -1;
}

// ---------------------------------------------------------------------------------------------
// Generation
// ---------------------------------------------------------------------------------------------
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double H = kCameraHeight;  // ground plane y

// A box standing on the ground (y down): x in [x0, x1], z in [z0, z1], height h above the ground.
Box ground_box(double x0, double x1, double z0, double z1, double h, Material m, uint32_t seed, double lift = 0) {
  Box b;
  b.lo = {std::min(x0, x1), H - lift - h, std::min(z0, z1)};
  b.hi = {std::max(x0, x1), H - lift, std::max(z0, z1)};
  b.material = m;
  b.seed = seed;
  return b;
}

// A car in its local frame (origin on the ground under its centre, y down, z forward).
std::vector<Box> make_car(Rng& rng, double& length, double& width) {
  length = rng.uniform(3.8, 4.8);
  width = rng.uniform(1.68, 1.9);
  const bool tall = rng.chance(0.2);  // estate / small van
  const double body_top = rng.uniform(1.0, 1.1) + (tall ? 0.1 : 0.0);
  const double roof = body_top + (tall ? rng.uniform(0.7, 0.85) : rng.uniform(0.42, 0.52));
  const uint32_t seed = rng.u32();
  const double L = length, W = width;
  std::vector<Box> parts;
  auto part = [&](double x0, double x1, double h0, double h1, double z0, double z1, Material m) {
    Box b;
    b.lo = {x0, -h1, z0};
    b.hi = {x1, -h0, z1};
    b.material = m;
    b.seed = seed;
    parts.push_back(b);
  };
  part(-W / 2, W / 2, 0.30, body_top, -L / 2, L / 2, Material::CarBody);
  const double cab_back = tall ? -L / 2 + 0.1 : -L / 2 + rng.uniform(0.55, 0.8);
  const double cab_front = tall ? L / 2 - rng.uniform(0.9, 1.1) : L / 2 - rng.uniform(1.15, 1.45);
  part(-W / 2 + 0.08, W / 2 - 0.08, body_top, roof, cab_back, cab_front, Material::CarCabin);
  const double wheel_r = 0.31, axle = L / 2 - rng.uniform(0.75, 0.9);
  for (double zs : {-axle, axle})
    for (double xs : {-1.0, 1.0}) {
      const double xo = xs * (W / 2 - 0.02), xi = xs * (W / 2 - 0.26);
      part(std::min(xo, xi), std::max(xo, xi), 0.0, 2 * wheel_r, zs - wheel_r, zs + wheel_r, Material::Wheel);
    }
  return parts;
}

// The ground rectangle (x0, x1, z0, z1) under an object at a frame.
std::array<double, 4> footprint(const Scene& s, int k, double frame) {
  const Eigen::Isometry3d T = s.object_to_world(k, frame);
  std::array<double, 4> f{1e300, -1e300, 1e300, -1e300};
  for (const Box& b : s.objects[size_t(k)].parts)
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector3d p = T * Eigen::Vector3d{c & 1 ? b.hi.x() : b.lo.x(), 0.0, c & 2 ? b.hi.z() : b.lo.z()};
      f = {std::min(f[0], p.x()), std::max(f[1], p.x()), std::min(f[2], p.z()), std::max(f[3], p.z())};
    }
  return f;
}

// Whether moving object k comes within 0.5 m of another moving car or of the ego car (camera 2
// 2 m behind its front, 1.8 m wide) at any quarter frame of the sequence (at most 0.6 m of
// relative motion between two samples).
bool meets_a_car(const Scene& s, int k) {
  constexpr double margin = 0.5;
  auto overlap = [](const std::array<double, 4>& a, const std::array<double, 4>& b) {
    return a[0] < b[1] + margin && b[0] < a[1] + margin && a[2] < b[3] + margin && b[2] < a[3] + margin;
  };
  for (int quarter = 0; quarter <= 4 * std::max(0, s.options.frames - 1); ++quarter) {
    const double frame = 0.25 * quarter;
    const std::array<double, 4> f = footprint(s, k, frame);
    const Eigen::Vector3d cam = s.camera_to_world(frame, 2).translation();
    if (overlap(f, {cam.x() - 0.9, cam.x() + 0.9, cam.z() - 2.5, cam.z() + 2.0})) return true;
    for (int j = 0; j < int(s.objects.size()); ++j)
      if (j != k && s.objects[size_t(j)].moving() && overlap(f, footprint(s, j, frame))) return true;
  }
  return false;
}

struct Builder {
  Scene& s;
  Rng& rng;

  // Static geometry beside the street is cut out of the junctions' side streets (pieces under
  // 0.5 m dropped); the rest goes in as it is.
  void add(const Box& b) {
    const bool beside = b.lo.x() >= s.road_half_width || b.hi.x() <= -s.road_half_width;
    if (!beside || !s.near_junction(b.lo.z(), b.hi.z(), s.junction_clear)) {
      s.boxes.push_back(b);
      return;
    }
    std::vector<Box> pieces{b};
    for (double zj : s.junctions) {
      const double a = zj - s.junction_clear, c = zj + s.junction_clear;
      std::vector<Box> kept;
      for (const Box& p : pieces) {
        if (p.hi.z() <= a || p.lo.z() >= c) {
          kept.push_back(p);
          continue;
        }
        if (p.lo.z() < a - 0.5) kept.push_back(p), kept.back().hi.z() = a;
        if (p.hi.z() > c + 0.5) kept.push_back(p), kept.back().lo.z() = c;
      }
      pieces = std::move(kept);
    }
    s.boxes.insert(s.boxes.end(), pieces.begin(), pieces.end());
  }

  // Buildings, walls, hedges and gaps along one side (side = -1 left, +1 right).
  void street_side(double side) {
    const double kerb = s.parking_half_width, pave = s.sidewalk_half_width;
    // Kerb + pavement: a slab 0.15 m high, in 20 m pieces (long boxes make a poor hierarchy;
    // the pavement texture is in world coordinates, so the joins are invisible).
    const uint32_t pave_seed = rng.u32();
    for (double z = s.z_min; z < s.z_max; z += 20.0)
      add(ground_box(side * kerb, side * pave, z, std::min(z + 20.0, s.z_max), 0.15, Material::Sidewalk, pave_seed));
    // Back row: continuous, tall, closes every view between the front buildings.
    for (double z = s.z_min; z < s.z_max;) {
      const double w = rng.uniform(15, 40), x0 = rng.uniform(28, 34);
      add(ground_box(side * x0, side * (x0 + rng.uniform(10, 20)), z, std::min(z + w, s.z_max),
                     rng.uniform(12, 30), Material::Facade, rng.u32()));
      z += w;
    }
    // Front row.
    for (double z = s.z_min; z < s.z_max;) {
      const double w = rng.uniform(7, 24), z1 = std::min(z + w, s.z_max);
      const double r = rng.uniform();
      if (r < 0.68) {  // building
        const double x0 = pave + (rng.chance(0.5) ? 0.0 : rng.uniform(0.5, 4.0));
        add(ground_box(side * x0, side * (x0 + rng.uniform(8, 16)), z, z1, rng.uniform(5, 22), Material::Facade,
                       rng.u32()));
      } else if (r < 0.84) {  // garden wall or hedge in front of a house set back
        const bool hedge = rng.chance(0.4);
        const double x0 = pave + 0.2;
        add(ground_box(side * x0, side * (x0 + (hedge ? 0.8 : 0.35)), z, z1, hedge ? rng.uniform(1.0, 2.0) : rng.uniform(0.8, 2.6),
                       hedge ? Material::Foliage : Material::Wall, rng.u32()));
        const double xb = pave + rng.uniform(5, 9);
        add(ground_box(side * xb, side * (xb + rng.uniform(8, 12)), z + 0.5, z1 - 0.5, rng.uniform(5, 12),
                       Material::Facade, rng.u32()));
      } else {  // open lot: trees on grass
        for (double zt = z + rng.uniform(1, 4); zt < z1 - 2; zt += rng.uniform(4, 8)) tree(side * rng.uniform(pave + 2, pave + 12), zt);
      }
      z = z1;
    }
    // Street furniture on the pavement.
    for (double z = s.z_min + rng.uniform(0, 20); z < s.z_max; z += rng.uniform(18, 40)) {  // lamp posts
      const double x = side * (kerb + 0.5);
      add(ground_box(x - 0.08, x + 0.08, z - 0.08, z + 0.08, 6.5, Material::Pole, 0, 0.15));
      add(ground_box(x - side * 0.9, x + side * 0.1, z - 0.15, z + 0.15, 0.18, Material::Pole, 1, 6.3));
    }
    if (rng.chance(0.7))
      for (double z = s.z_min + rng.uniform(0, 15); z < s.z_max; z += rng.uniform(12, 30)) tree(side * (pave - 1.0), z);
    for (double z = s.z_min + rng.uniform(10, 60); z < s.z_max; z += rng.uniform(40, 120)) {  // signs
      const double x = side * (kerb + 0.9);
      add(ground_box(x - 0.04, x + 0.04, z - 0.04, z + 0.04, 2.6, Material::Pole, 2, 0.15));
      add(ground_box(x - 0.35, x + 0.35, z - 0.10, z - 0.04, 0.7, Material::Sign, rng.u32(), 2.1));
    }
  }

  void tree(double x, double z) {
    const double h = rng.uniform(2.0, 3.5), c = rng.uniform(1.2, 2.2);
    add(ground_box(x - 0.15, x + 0.15, z - 0.15, z + 0.15, h + 0.5, Material::Trunk, rng.u32()));
    add(ground_box(x - c, x + c, z - c, z + c, rng.uniform(2.0, 3.5), Material::Foliage, rng.u32(), h));
  }

  // The far end: a row of buildings across the street, beyond which nothing exists but sky.
  void far_end() {
    for (double x = -s.ground_half_width; x < s.ground_half_width;) {
      const double w = rng.uniform(12, 35);
      const double z0 = s.z_max - 25 + rng.uniform(0, 10);
      add(ground_box(x, std::min(x + w, s.ground_half_width), z0, s.z_max, rng.uniform(12, 35), Material::Facade, rng.u32()));
      x += w;
    }
  }

  void parked_cars(double side) {
    const double density = s.options.parked_per_100m;
    if (density <= 0) return;
    const double mean_gap = std::max(0.5, 100.0 / density - 4.3);
    for (double z = s.z_min + rng.uniform(0, mean_gap); z < s.z_max - 30;) {
      Object o;
      double L = 0, W = 0;
      o.parts = make_car(rng, L, W);
      o.motion = Motion::Static;
      const double x = side * (s.road_half_width + 0.15 + W / 2 + rng.uniform(0.0, 0.25));
      const double yaw = (side < 0 ? kPi : 0.0) * (rng.chance(0.8) ? 1 : 0) + rng.uniform(-0.03, 0.03);
      o.pose = yaw_pose(yaw, x, H, z + L / 2);
      if (!s.near_junction(z, z + L, s.junction_clear)) s.objects.push_back(o);  // the side street stays clear
      z += L + 0.8 + mean_gap * 2 * rng.uniform();
    }
  }
};

}  // namespace

Scene make_scene(const SceneOptions& options, uint64_t seed) {
  Scene s;
  s.seed = seed;
  s.options = options;
  Rng rng(seed);

  // Ego motion.
  s.ego_speed = rng.uniform(options.ego_speed_min, std::max(options.ego_speed_min, options.ego_speed_max));
  s.speed_amp = rng.uniform(0.0, 0.08);
  s.speed_omega = 2 * kPi / rng.uniform(4, 12);
  s.speed_phase = rng.uniform(0, 2 * kPi);
  s.lateral_amp = rng.uniform(0.0, 0.3);
  s.lateral_omega = 2 * kPi / rng.uniform(4, 10);
  s.lateral_phase = rng.uniform(0, 2 * kPi);
  s.yaw_amp = rng.uniform(0.5, 2.0) * kPi / 180;
  s.yaw_omega = 2 * kPi / rng.uniform(2.5, 7);
  s.yaw_phase = rng.uniform(0, 2 * kPi);

  // Appearance.
  Appearance& a = s.look;
  const double sun_el = rng.uniform(25, 65) * kPi / 180, sun_az = rng.uniform(-kPi, kPi);
  a.sun = Eigen::Vector3d{std::cos(sun_el) * std::sin(sun_az), -std::sin(sun_el), std::cos(sun_el) * std::cos(sun_az)};
  const double haze = rng.uniform(0, 1);
  a.sky_zenith = Eigen::Vector3d{0.25 + 0.25 * haze, 0.45 + 0.2 * haze, 0.80 + 0.1 * haze};
  a.sky_horizon = Eigen::Vector3d{0.78 + 0.1 * haze, 0.83 + 0.08 * haze, 0.90 + 0.05 * haze};
  a.cloud_cover = rng.uniform(0.1, 0.8);
  a.asphalt = rng.uniform(0.30, 0.45);
  a.verge = rng.chance(0.7) ? Eigen::Vector3d{rng.uniform(0.25, 0.4), rng.uniform(0.38, 0.5), rng.uniform(0.12, 0.22)}
                            : Eigen::Vector3d{rng.uniform(0.4, 0.5), rng.uniform(0.36, 0.44), rng.uniform(0.28, 0.34)};
  a.seed = rng.u32();

  // Extent: from behind the start to well beyond the last camera position.
  const double last = s.camera_to_world(std::max(0, options.frames - 1)).translation().z();
  s.z_min = -60;
  s.z_max = last + rng.uniform(140, 220);
  for (double z = rng.uniform(15, 120); z < s.z_max - 40; z += rng.uniform(60, 200)) s.crossings.push_back(z);

  const double tau_end = std::max(0, options.frames - 1) / options.fps;
  // Junctions for the crossing cars, from a stream of their own, so that the rest of the scene
  // is the same with and without them: each car is due on the street 12-40 m ahead of camera 2
  // at a random time of the drive; a junction already in that range is shared.
  Rng xr(seed ^ 0xC0551E6ull);
  std::vector<std::pair<double, double>> crossing_plans;  // (time on the street, junction z)
  for (int i = 0; i < options.crossing_objects; ++i) {
    const double tv = xr.uniform(0, tau_end);
    const double zc = s.camera_to_world(tv * options.fps).translation().z();
    double zj = zc + xr.uniform(12, 40);
    const auto shared = std::find_if(s.junctions.begin(), s.junctions.end(),
                                     [&](double j) { return j > zc + 8 && j < zc + 45; });
    const auto near = std::find_if(s.junctions.begin(), s.junctions.end(),
                                   [&](double j) { return std::abs(j - zj) < 3 * s.junction_clear; });
    if (shared != s.junctions.end()) {
      zj = *shared;
    } else if (near != s.junctions.end()) {
      if (*near < zc + 5) continue;  // behind the camera by then
      zj = *near;
    } else {
      if (zj > s.z_max - 40) continue;
      s.junctions.push_back(zj);
      s.crossings.push_back(zj);  // a zebra crossing at the side street's mouth
    }
    crossing_plans.push_back({tv, zj});
  }

  Builder b{s, rng};
  b.street_side(-1);
  b.street_side(+1);
  b.far_end();
  b.parked_cars(-1);
  b.parked_cars(+1);

  // Moving cars. Cars in one lane share a speed (so they never collide) and keep 6 m apart.
  const double v = s.ego_speed;
  const double lane_speed[3] = {rng.uniform(6, 14),                                      // oncoming, x = -3.5
                                v * rng.uniform(1.15, 1.5),                              // ego lane, pulling away
                                v * (rng.chance(0.5) ? rng.uniform(0.5, 0.85) : rng.uniform(1.15, 1.6))};  // right lane
  const double lane_x[3] = {-3.5, 0.0, 3.5};
  std::vector<std::pair<int, std::pair<double, double>>> occupied;  // lane, [z0 - L/2, z0 + L/2] at tau = 0
  uint16_t label = 0;
  double ahead_min = 10.0;  // ego-lane cars start at least this far ahead of camera 2

  if (rng.chance(options.static_ahead_prob)) {
    Object o;
    double L = 0, W = 0;
    o.parts = make_car(rng, L, W);
    o.motion = Motion::EgoLocked;
    const double d = rng.uniform(9, 18);
    o.relative = Eigen::Translation3d(rng.uniform(-0.2, 0.2), kCameraHeight, d + L / 2);
    o.label = ++label;
    s.objects.push_back(o);
    ahead_min = d + L + 8;
  }

  for (int i = 0, tries = 0; i < options.moving_objects && tries < 50 * (options.moving_objects + 1); ++tries) {
    const double r = rng.uniform();
    const int lane = r < 0.45 ? 0 : r < 0.6 ? 1 : 2;
    Object o;
    double L = 0, W = 0;
    o.parts = make_car(rng, L, W);
    o.motion = Motion::Lane;
    o.speed = lane_speed[lane];
    o.heading = lane == 0 ? kPi : 0.0;
    o.x0 = lane_x[lane] + rng.uniform(-0.15, 0.15);
    o.weave_amp = rng.uniform(0.0, 0.25);
    o.weave_omega = 2 * kPi / rng.uniform(3, 8);
    o.weave_phase = rng.uniform(0, 2 * kPi);
    const double dir = lane == 0 ? -1.0 : 1.0;
    double z0;
    if (lane == 1) {
      z0 = ahead_min + L / 2 + rng.uniform(0, 30);  // faster than the ego car: only recedes
    } else {
      // In view around a random time: 8..45 m ahead of the camera then.
      const double tv = rng.uniform(0, tau_end);
      const double zc = s.camera_to_world(tv * options.fps).translation().z();
      z0 = zc + rng.uniform(8, 45) - dir * o.speed * tv;
    }
    bool clash = false;
    for (const auto& [l, span] : occupied)
      if (l == lane && z0 + L / 2 + 6 > span.first && z0 - L / 2 - 6 < span.second) clash = true;
    if (clash) continue;
    occupied.push_back({lane, {z0 - L / 2, z0 + L / 2}});
    o.z0 = z0;
    o.label = ++label;
    s.objects.push_back(o);
    ++i;
  }

  // Crossing cars: across the street on the right-hand half of their side street, each tried
  // at up to 40 speeds, directions and positions (on the street at tv, from the 11th try on
  // also in the side street's mouth) until it meets no other car and not the ego car.
  for (const auto& [tv, zj] : crossing_plans) {
    Object o;
    double L = 0, W = 0;
    o.parts = make_car(xr, L, W);
    o.motion = Motion::Crossing;
    for (int tries = 0; tries < 40; ++tries) {
      const double dir = xr.chance(0.5) ? 1.0 : -1.0;
      const double reach = tries < 10 ? 5.0 : 10.0;
      o.speed = xr.uniform(4, 10);
      o.heading = dir * kPi / 2;
      o.z0 = zj - dir * 1.75;  // heading +x, its right is -z
      o.x0 = xr.uniform(-reach, reach) - dir * o.speed * tv;
      s.objects.push_back(o);
      if (!meets_a_car(s, int(s.objects.size()) - 1)) {
        s.objects.back().label = ++label;
        break;
      }
      s.objects.pop_back();
    }
  }
  return s;
}

}  // namespace epc::data::synth
