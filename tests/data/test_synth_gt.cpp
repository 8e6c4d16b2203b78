// epc-synth ground truth is self-consistent: disparity = f B / depth; static pixels move by the
// camera motion alone; warping t+1 (and the right image) by the ground truth reproduces frame t;
// obj_map marks exactly the points that move in the world; the Fig.-4 car has zero flow yet is
// marked moving; crossing cars move across the street and meet no other car; occlusion masks
// are nested and non-trivial; rendering does not depend on the
// thread count and the adaptive anti-aliasing matches full supersampling.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <set>

#include "tests/data/test_synth_util.hpp"

namespace epc::data::synth::test {
namespace {

TEST(SynthGT, IntrinsicsAreKittiScaled) {
  const Intrinsics K = kitti_intrinsics(416, 128);
  EXPECT_DOUBLE_EQ(K.fx, 721.5377 * 416 / 1242);
  EXPECT_DOUBLE_EQ(K.fy, 721.5377 * 128 / 375);
  EXPECT_DOUBLE_EQ(K.cx, 609.5593 * 416 / 1242);
  EXPECT_DOUBLE_EQ(K.cy, 172.854 * 128 / 375);
}

TEST(SynthGT, DisparityIsFocalTimesBaselineOverDepth) {
  for (const PairCase* cp : cases()) {
    const PairCase& c = *cp;
    const double fB = c.K.fx * kBaseline;
    long sky = 0, finite = 0;
    for (size_t i = 0; i < c.left0.depth.size(); ++i) {
      const float z = c.left0.depth[i];
      if (!std::isfinite(z)) {
        ++sky;
        EXPECT_EQ(c.gt.disp0_occ[i], 0.0f) << c.name << " pixel " << i;  // sky: invalid
        continue;
      }
      ++finite;
      ASSERT_GT(z, 0.5f) << c.name;
      EXPECT_NEAR(c.gt.disp0_occ[i], fB / z, 1e-6 * fB / z) << c.name << " pixel " << i;
      if (c.gt.disp0_noc[i] > 0) {
        EXPECT_EQ(c.gt.disp0_noc[i], c.gt.disp0_occ[i]);
      }
    }
    EXPECT_GT(sky, 100) << c.name << ": the sky should be visible";
    EXPECT_GT(finite, long(c.left0.depth.size()) / 2) << c.name;
  }
}

// For every pixel that is not on a moving object, the flow is the rigid flow of the depth under
// the camera motion (poses as written to poses.txt), computed here from scratch.
TEST(SynthGT, StaticFlowIsTheProjectionOfDepthAndCameraMotion) {
  for (const PairCase* cp : cases()) {
    const PairCase& c = *cp;
    const Eigen::Isometry3d P0 = c.scene.camera_pose_file(c.frame), P1 = c.scene.camera_pose_file(c.frame + 1);
    const Eigen::Isometry3d rel = P1.inverse() * P0;  // camera t -> camera t+1
    const int W = c.K.width;
    long checked = 0, sky = 0;
    double worst = 0;
    for (size_t i = 0; i < c.left0.depth.size(); ++i) {
      if (c.gt.obj_map[i] != 0 || !c.gt.flow_occ[i]) continue;
      const double x = double(i % W), y = double(i / W);
      const float z = c.left0.depth[i];
      Eigen::Vector3d q;
      if (std::isfinite(z)) {
        q = rel * backproject(c.K, x, y, z);
      } else {  // sky, at infinity: rotation only
        q = rel.linear() * backproject(c.K, x, y, 1.0);
        ++sky;
      }
      double u, v;
      project(c.K, q, u, v);
      worst = std::max({worst, std::abs(u - x - c.gt.flow_u[i]), std::abs(v - y - c.gt.flow_v[i])});
      ++checked;
    }
    EXPECT_GT(checked, long(c.left0.depth.size()) / 2) << c.name;
    EXPECT_GT(sky, 100) << c.name;
    EXPECT_LT(worst, 1e-3) << c.name << ": largest static-flow deviation (px)";
  }
}

// Photometric consistency: frame t+1 bilinearly sampled at p + flow(p) reproduces frame t on
// non-occluded pixels; the right image sampled at p - disparity(p) reproduces the left one.
// Error per pixel = mean over RGB of |difference| in 8-bit levels. Tolerances: mean <= 3
// levels, 90 % of pixels <= 8 levels (measured at 416x128: mean 1.3-2.2, p90 3.0-6.1, p99
// about 20). What remains is bilinear interpolation across sharp texture edges (window frames,
// lane markings), texture band-limiting that depends on distance, and anti-aliased depth edges,
// whose mixed colours change as the edge moves; surfaces themselves keep their colour exactly.
TEST(SynthGT, WarpingByTheGroundTruthReproducesFrameT) {
  for (const PairCase* cp : cases()) {
    const PairCase& c = *cp;
    const int W = c.K.width;
    std::vector<double> err_flow, err_stereo;
    for (size_t i = 0; i < c.left0.depth.size(); ++i) {
      const double x = double(i % W), y = double(i / W);
      double s[3];
      if (c.gt.flow_noc[i]) {
        bilinear(c.left1, x + c.gt.flow_u[i], y + c.gt.flow_v[i], s);
        double e = 0;
        for (int k = 0; k < 3; ++k) e += std::abs(s[k] - c.left0.rgb[i * 3 + k]) / 3;
        err_flow.push_back(e);
      }
      if (c.gt.disp0_noc[i] > 0) {
        bilinear(c.right0, x - c.gt.disp0_noc[i], y, s);
        double e = 0;
        for (int k = 0; k < 3; ++k) e += std::abs(s[k] - c.left0.rgb[i * 3 + k]) / 3;
        err_stereo.push_back(e);
      }
    }
    ASSERT_GT(err_flow.size(), c.left0.depth.size() / 2) << c.name;
    ASSERT_GT(err_stereo.size(), c.left0.depth.size() / 2) << c.name;
    for (auto* e : {&err_flow, &err_stereo}) {
      double mean = 0;
      for (double v : *e) mean += v / double(e->size());
      const double p90 = percentile(*e, 0.9);
      std::printf("[ synth    ] %-5s %-6s warp error: mean %.2f, p90 %.2f, p99 %.2f levels over %zu px\n", c.name.c_str(),
                  e == &err_flow ? "flow" : "stereo", mean, p90, percentile(*e, 0.99), e->size());
      EXPECT_LE(mean, 3.0) << c.name;
      EXPECT_LE(p90, 8.0) << c.name;
    }
  }
}

// obj_map > 0 exactly where the surface point moves in the world between t and t+1, measured
// from the ground truth alone: back-project at t (depth, pose t) and at t+1 (flow, disp_occ_1,
// pose t+1) and compare the world points.
TEST(SynthGT, ObjMapMarksExactlyTheMovingPoints) {
  for (const PairCase* cp : cases()) {
    const PairCase& c = *cp;
    const Eigen::Isometry3d P0 = c.scene.camera_pose_file(c.frame), P1 = c.scene.camera_pose_file(c.frame + 1);
    const int W = c.K.width;
    const double fB = c.K.fx * kBaseline;
    long fg = 0, bg = 0;
    double worst_static = 0, slowest_moving = 1e9;
    std::set<int> labels;
    for (size_t i = 0; i < c.left0.depth.size(); ++i) {
      const float z = c.left0.depth[i];
      if (!std::isfinite(z) || !c.gt.flow_occ[i] || c.gt.disp1_occ[i] <= 0) {
        EXPECT_TRUE(c.gt.obj_map[i] == 0 || std::isfinite(z)) << "sky marked as an object";
        continue;
      }
      const double x = double(i % W), y = double(i / W);
      const Eigen::Vector3d X0 = P0 * backproject(c.K, x, y, z);
      const Eigen::Vector3d X1 = P1 * backproject(c.K, x + c.gt.flow_u[i], y + c.gt.flow_v[i], fB / c.gt.disp1_occ[i]);
      const double moved = (X1 - X0).norm();
      if (c.gt.obj_map[i] == 0) {
        worst_static = std::max(worst_static, moved);
        ++bg;
      } else {
        slowest_moving = std::min(slowest_moving, moved);
        labels.insert(c.gt.obj_map[i]);
        ++fg;
      }
    }
    EXPECT_LT(worst_static, 1e-3) << c.name << ": a point with obj_map 0 moved (m)";
    EXPECT_GT(slowest_moving, 0.1) << c.name << ": a point with obj_map > 0 did not move (m)";
    EXPECT_GT(fg, 200) << c.name << ": moving objects should be visible";
    EXPECT_GT(bg, fg) << c.name;
    // Labels are the ids of the scene's moving objects; parked cars are background.
    std::set<int> moving_ids;
    for (const Object& o : c.scene.objects)
      if (o.moving()) {
        moving_ids.insert(o.label);
      } else {
        EXPECT_EQ(o.label, 0);
      }
    for (int l : labels) EXPECT_TRUE(moving_ids.count(l)) << c.name << ": label " << l;
    EXPECT_GT(c.scene.objects.size(), moving_ids.size()) << c.name << ": parked cars expected";
  }
}

// The paper's Fig. 4: a car ahead at the ego speed looks static in the image (zero flow, same
// depth, same colour) yet moves in the world and is marked in obj_map.
TEST(SynthGT, Fig4CarHasZeroFlowYetIsMarkedMoving) {
  const PairCase& c = get_case(2);
  const int k = c.scene.ego_locked_object();
  ASSERT_GE(k, 0);
  const uint16_t label = c.scene.objects[k].label;
  ASSERT_GT(label, 0);
  const Eigen::Isometry3d P0 = c.scene.camera_pose_file(c.frame), P1 = c.scene.camera_pose_file(c.frame + 1);
  const double ego_step = (P1.translation() - P0.translation()).norm();
  EXPECT_GT(ego_step, 0.3);
  const int W = c.K.width;
  const double fB = c.K.fx * kBaseline;
  long n = 0, n_interior = 0, same_colour = 0;
  double max_flow = 0;
  for (size_t i = 0; i < c.left0.depth.size(); ++i) {
    if (c.gt.obj_map[i] != label) continue;
    ++n;
    ASSERT_TRUE(c.gt.flow_occ[i]);
    max_flow = std::max({max_flow, std::abs(double(c.gt.flow_u[i])), std::abs(double(c.gt.flow_v[i]))});
    EXPECT_FLOAT_EQ(c.left1.depth[i], c.left0.depth[i]);
    EXPECT_NEAR(c.gt.disp1_occ[i], c.gt.disp0_occ[i], 1e-4);
    const double x = double(i % W), y = double(i / W);
    const Eigen::Vector3d X0 = P0 * backproject(c.K, x, y, c.left0.depth[i]);
    const Eigen::Vector3d X1 = P1 * backproject(c.K, x + c.gt.flow_u[i], y + c.gt.flow_v[i], fB / c.gt.disp1_occ[i]);
    EXPECT_NEAR((X1 - X0).norm(), ego_step, 1e-3);  // it moves with the camera
    // Away from its outline (where the anti-aliased edge mixes in the moving background) the
    // car looks exactly the same in both frames.
    const int xi = int(i % W), yi = int(i / W);
    bool interior = xi > 0 && yi > 0 && xi + 1 < W && yi + 1 < c.K.height;
    for (int dy = -1; interior && dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) interior = interior && c.gt.obj_map[size_t(yi + dy) * W + xi + dx] == label;
    if (!interior) continue;
    ++n_interior;
    bool same = true;
    for (int ch = 0; ch < 3; ++ch) same = same && c.left1.rgb[i * 3 + ch] == c.left0.rgb[i * 3 + ch];
    same_colour += same;
  }
  EXPECT_GT(n, 300) << "the Fig.-4 car should cover a good part of the image centre";
  EXPECT_GT(n_interior, n / 2);
  EXPECT_LT(max_flow, 1e-4);
  EXPECT_EQ(same_colour, n_interior) << "the Fig.-4 car should look the same in both frames";
}

// A crossing car moves along the street's x axis at its own speed: every one of its points
// moves by the same step, from the written depth, flow and disparity alone.
TEST(SynthGT, CrossingCarsMoveAcrossTheStreet) {
  const PairCase& c = get_case(3);
  const Eigen::Isometry3d P0 = c.scene.camera_pose_file(c.frame), P1 = c.scene.camera_pose_file(c.frame + 1);
  const Eigen::Matrix3d street_to_file = c.scene.camera_to_world(0.0, 2).linear().transpose();
  const int W = c.K.width;
  const double fB = c.K.fx * kBaseline;
  int crossing = 0;
  for (const Object& o : c.scene.objects) {
    if (o.motion != Motion::Crossing) continue;
    ++crossing;
    ASSERT_GT(o.label, 0);
    EXPECT_NEAR(std::abs(std::sin(o.heading)), 1.0, 1e-12) << "crossing cars head along +-x";
    const Eigen::Vector3d step = street_to_file * Eigen::Vector3d{std::sin(o.heading) * o.speed / c.scene.options.fps, 0, 0};
    long n = 0;
    double worst = 0;
    for (size_t i = 0; i < c.left0.depth.size(); ++i) {
      if (c.gt.obj_map[i] != o.label || !c.gt.flow_occ[i] || c.gt.disp1_occ[i] <= 0) continue;
      const double x = double(i % W), y = double(i / W);
      const Eigen::Vector3d X0 = P0 * backproject(c.K, x, y, c.left0.depth[i]);
      const Eigen::Vector3d X1 = P1 * backproject(c.K, x + c.gt.flow_u[i], y + c.gt.flow_v[i], fB / c.gt.disp1_occ[i]);
      worst = std::max(worst, (X1 - X0 - step).norm());
      ++n;
    }
    EXPECT_GT(n, 100) << "crossing car " << o.label << " should be in view";
    EXPECT_LT(worst, 1e-3) << "crossing car " << o.label << " (m)";
  }
  EXPECT_EQ(crossing, 2);
}

// Scenes with crossing cars: the same street, lane traffic and ego motion as without them, the
// side streets clear of buildings and parked cars, and no car ever meets another or the ego car.
// Footprints are computed here from the cars' boxes and poses.
TEST(SynthScene, CrossingCarsMeetNoCarAndLeaveTheRestOfTheSceneAlone) {
  auto footprint = [](const Scene& s, int k, double frame) {
    const Eigen::Isometry3d T = s.object_to_world(k, frame);
    double f[4] = {1e300, -1e300, 1e300, -1e300};
    for (const Box& b : s.objects[size_t(k)].parts)
      for (double bx : {b.lo.x(), b.hi.x()})
        for (double bz : {b.lo.z(), b.hi.z()}) {
          const Eigen::Vector3d p = T * Eigen::Vector3d{bx, 0, bz};
          f[0] = std::min(f[0], p.x()), f[1] = std::max(f[1], p.x()), f[2] = std::min(f[2], p.z()), f[3] = std::max(f[3], p.z());
        }
    return std::array<double, 4>{f[0], f[1], f[2], f[3]};
  };
  auto overlap = [](const std::array<double, 4>& a, const std::array<double, 4>& b) {
    return a[0] < b[1] && b[0] < a[1] && a[2] < b[3] && b[2] < a[3];
  };
  int asked = 0, placed = 0;
  for (int seed = 0; seed < 30; ++seed)
    for (int frames : {2, 60}) {
      SceneOptions so;
      so.frames = frames;
      so.moving_objects = frames == 2 ? 5 : 6;
      so.crossing_objects = frames == 2 ? 2 : 3;
      const Scene with = make_scene(so, pair_seed(21, seed));
      so.crossing_objects = 0;
      const Scene without = make_scene(so, pair_seed(21, seed));
      SCOPED_TRACE("seed " + std::to_string(seed) + ", frames " + std::to_string(frames));
      asked += with.options.crossing_objects;
      EXPECT_TRUE(without.junctions.empty());
      EXPECT_EQ(with.ego_speed, without.ego_speed);
      EXPECT_EQ(with.camera_to_world(frames - 1).matrix(), without.camera_to_world(frames - 1).matrix());
      // The other moving cars are the same; crossing ones come last.
      std::vector<int> lane_with, lane_without, crossing;
      for (int k = 0; k < int(with.objects.size()); ++k)
        if (with.objects[size_t(k)].motion == Motion::Crossing) {
          crossing.push_back(k);
        } else if (with.objects[size_t(k)].moving()) {
          lane_with.push_back(k);
        }
      for (int k = 0; k < int(without.objects.size()); ++k)
        if (without.objects[size_t(k)].moving()) lane_without.push_back(k);
      ASSERT_EQ(lane_with.size(), lane_without.size());
      for (size_t i = 0; i < lane_with.size(); ++i)
        EXPECT_EQ(with.object_to_world(lane_with[i], 1).matrix(), without.object_to_world(lane_without[i], 1).matrix());
      placed += int(crossing.size());
      for (int k : crossing) {
        const Object& o = with.objects[size_t(k)];
        EXPECT_TRUE(std::any_of(with.junctions.begin(), with.junctions.end(),
                                [&](double zj) { return std::abs(std::abs(o.z0 - zj) - 1.75) < 1e-9; }))
            << "a crossing car keeps to the right-hand half of a side street";
        bool on_street = false;
        for (int q = 0; q <= 4 * (frames - 1); ++q)
          on_street |= std::abs(with.object_to_world(k, 0.25 * q).translation().x()) < with.sidewalk_half_width + 0.5;
        EXPECT_TRUE(on_street) << "a crossing car is at its junction (between the pavements' far edges) during the sequence";
      }
      // Side streets: nothing static beside the street within junction_clear, no parked car.
      for (double zj : with.junctions) {
        for (const Box& b : with.boxes) {
          const bool beside = b.lo.x() >= with.road_half_width || b.hi.x() <= -with.road_half_width;
          EXPECT_FALSE(beside && b.hi.z() > zj - with.junction_clear && b.lo.z() < zj + with.junction_clear);
        }
        for (int k = 0; k < int(with.objects.size()); ++k)
          if (!with.objects[size_t(k)].moving()) {
            const auto f = footprint(with, k, 0);
            EXPECT_FALSE(f[3] > zj - with.junction_clear && f[2] < zj + with.junction_clear) << "parked car in a side street";
          }
      }
      // No car meets another or the ego car, at tenths of a frame.
      for (int t = 0; t <= 10 * (frames - 1); ++t) {
        const double frame = 0.1 * t;
        const Eigen::Vector3d cam = with.camera_to_world(frame, 2).translation();
        const std::array<double, 4> ego{cam.x() - 0.9, cam.x() + 0.9, cam.z() - 2.5, cam.z() + 2.0};
        for (int k : crossing) {
          const auto f = footprint(with, k, frame);
          EXPECT_FALSE(overlap(f, ego)) << "crossing car " << k << " meets the ego car at frame " << frame;
          for (int j = 0; j < int(with.objects.size()); ++j) {
            if (j == k || !with.objects[size_t(j)].moving()) continue;
            EXPECT_FALSE(overlap(f, footprint(with, j, frame))) << "cars " << k << " and " << j << " at frame " << frame;
          }
        }
      }
    }
  std::printf("[ synth    ] crossing cars placed: %d of %d\n", placed, asked);
  EXPECT_GE(placed, asked * 7 / 10);
}

TEST(SynthGT, OcclusionMasksAreNestedAndNonTrivial) {
  for (const PairCase* cp : cases()) {
    const PairCase& c = *cp;
    const int W = c.K.width, H = c.K.height;
    long occ = 0, noc = 0, leaving = 0, hidden = 0, d0n = 0, d0 = 0, d1n = 0;
    for (size_t i = 0; i < c.left0.depth.size(); ++i) {
      if (c.gt.flow_noc[i]) {
        EXPECT_TRUE(c.gt.flow_occ[i]);
      }
      if (c.gt.disp0_noc[i] > 0) {
        EXPECT_GT(c.gt.disp0_occ[i], 0);
      }
      if (c.gt.disp1_noc[i] > 0) {
        EXPECT_TRUE(c.gt.flow_noc[i] && c.gt.disp1_occ[i] > 0);
      }
      occ += c.gt.flow_occ[i];
      noc += c.gt.flow_noc[i];
      d0 += c.gt.disp0_occ[i] > 0;
      d0n += c.gt.disp0_noc[i] > 0;
      d1n += c.gt.disp1_noc[i] > 0;
      if (c.gt.flow_occ[i] && !c.gt.flow_noc[i]) {
        const double u = double(i % W) + c.gt.flow_u[i], v = double(i / W) + c.gt.flow_v[i];
        if (u < -0.5 || u >= W - 0.5 || v < -0.5 || v >= H - 0.5) ++leaving;
        else ++hidden;
      }
    }
    std::printf("[ synth    ] %-5s flow_occ %ld, flow_noc %ld (%ld leave the image, %ld hidden), disp0 %ld/%ld noc, disp1 noc %ld\n",
                c.name.c_str(), occ, noc, leaving, hidden, d0n, d0, d1n);
    EXPECT_GT(leaving, 0) << c.name << ": the forward motion pushes border pixels out of view";
    EXPECT_LT(noc, occ);
    EXPECT_LT(d0n, d0) << c.name << ": some pixels must be occluded in the right view";
  }
  // Moving cars occlude and disclose: somewhere a pixel is hidden at t+1 while inside the image.
  long hidden_total = 0;
  for (const PairCase* cp : cases()) {
    const PairCase& c = *cp;
    for (size_t i = 0; i < c.left0.depth.size(); ++i) {
      const int W = c.K.width, H = c.K.height;
      const double u = double(i % W) + c.gt.flow_u[i], v = double(i / W) + c.gt.flow_v[i];
      if (c.gt.flow_occ[i] && !c.gt.flow_noc[i] && u >= 0 && u < W - 1 && v >= 0 && v < H - 1) ++hidden_total;
    }
  }
  EXPECT_GT(hidden_total, 20);
}

TEST(SynthRender, ThreadCountDoesNotChangeTheImage) {
  const PairCase& c = get_case(1);
  RenderOptions one, three;
  one.threads = 1;
  three.threads = 3;
  const View a = render_view(c.scene, c.K, 1, 3, one), b = render_view(c.scene, c.K, 1, 3, three);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_EQ(a.label, b.label);
  const MotionGT ga = motion_ground_truth(c.scene, c.K, c.left0, 0, 1), gb = motion_ground_truth(c.scene, c.K, c.left0, 0, 3);
  EXPECT_EQ(ga.flow_u, gb.flow_u);
  EXPECT_EQ(ga.flow_noc, gb.flow_noc);
  EXPECT_EQ(ga.disp1_noc, gb.disp1_noc);
}

// Adaptive anti-aliasing (ss x ss samples only at geometric edges, band-limited textures
// elsewhere) against ss x ss samples everywhere: mean difference <= 1.5 levels, 99 % of
// pixels within 12 levels (measured: mean 0.7, p99 9).
TEST(SynthRender, AdaptiveAntiAliasingMatchesFullSupersampling) {
  const PairCase& c = get_case(0);
  RenderOptions full;
  full.adaptive = false;
  full.threads = 2;
  const View ref = render_view(c.scene, c.K, c.frame, 2, full);
  EXPECT_EQ(ref.depth, c.left0.depth);  // ground truth is the centre sample either way
  std::vector<double> d;
  double mean = 0;
  for (size_t i = 0; i < ref.depth.size(); ++i) {
    double e = 0;
    for (int k = 0; k < 3; ++k) e += std::abs(int(ref.rgb[i * 3 + k]) - int(c.left0.rgb[i * 3 + k])) / 3.0;
    d.push_back(e);
    mean += e / double(ref.depth.size());
  }
  std::printf("[ synth    ] adaptive vs full 3x3: mean %.2f, p99 %.2f levels\n", mean, percentile(d, 0.99));
  EXPECT_LE(mean, 1.5);
  EXPECT_LE(percentile(d, 0.99), 12.0);
}

}  // namespace
}  // namespace epc::data::synth::test
