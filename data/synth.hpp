#pragma once
// epc-synth: procedural KITTI-like street scenes with exact ground truth (docs/synth.md).
//
// Conventions (all of them KITTI's):
//  - camera frames: x right, y down, z forward; pixel (i, j) has its centre at image
//    coordinates (i, j), so u = fx * X / Z + cx with the KITTI values scaled by W / 1242 and
//    H / 375;
//  - the "street" (world) frame is a camera-like frame: x right, y down, z along the street;
//    the ground is the plane y = +1.65 m (KITTI's camera height), camera 2 (left colour) rides
//    at y = 0, camera 3 (right colour) 0.54 m to its right (+x of camera 2);
//  - poses are camera-to-world 3x4 matrices; the files use the world frame "camera 2 at
//    frame 0" (image_02/poses.txt; image_03/poses.txt uses camera 3 at frame 0), like KITTI
//    odometry;
//  - sky is at infinity: depth +inf in memory, 0 (= invalid) in depth and disparity files; its
//    optical flow is exact (the sky colour is a function of the world direction only) and valid
//    (GeneratorOptions::sky_flow = false marks it invalid in the flow files, as in real KITTI).
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace epc::data::synth {

constexpr double kKittiFx = 721.5377, kKittiFy = 721.5377;
constexpr double kKittiCx = 609.5593, kKittiCy = 172.854;
constexpr double kKittiWidth = 1242.0, kKittiHeight = 375.0;
constexpr double kBaseline = 0.54;       // metres, camera 2 -> camera 3 along +x
constexpr double kCameraHeight = 1.65;   // metres above the ground
constexpr double kMaxDepthPng = 65535.0 / 256.0;  // largest depth a KITTI depth PNG holds

// Rotation about the y axis (pointing down) by `yaw` radians: a positive yaw turns the forward
// axis z towards +x (to the right).
Eigen::Matrix3d rot_y(double yaw);

struct Intrinsics {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
};
// KITTI's rectified camera-2 intrinsics scaled to width x height:
// fx = 721.5377 * W / 1242, fy = 721.5377 * H / 375, cx = 609.5593 * W / 1242, cy = 172.854 * H / 375.
Intrinsics kitti_intrinsics(int width, int height);

// ---------------------------------------------------------------------------------------------
// Scene model
// ---------------------------------------------------------------------------------------------
struct SceneOptions {
  int frames = 100;                 // camera positions in the sequence (10 per second)
  int moving_objects = 4;           // cars with their own rigid motion (lanes, oncoming)
  int crossing_objects = 0;         // cars crossing the street at junctions with side streets
  double parked_per_100m = 6.0;     // parked cars per 100 m of kerb, each side
  double static_ahead_prob = 0.25;  // chance of the Fig.-4 car: ahead in the ego lane at the ego speed
  double ego_speed_min = 4.0;       // m/s
  double ego_speed_max = 11.0;      // m/s
  double fps = 10.0;
};

enum class Material : uint8_t {
  Ground,    // road (asphalt, lane markings, crossings), parking strip, verge: by position
  Sidewalk,  // paving slabs on top, concrete kerb on the sides
  Facade,    // building: windows, floors, plaster / brick / panels; roofs on top
  Wall,      // garden walls: stone blocks or concrete panels
  Foliage,   // hedges and tree crowns
  Trunk,
  Pole,      // lamp posts, sign posts
  Sign,      // traffic sign plate (pattern on the face towards -z)
  CarBody,
  CarCabin,  // windows on the sides, roof in body colour on top
  Wheel,
};

// Axis-aligned box in its owner's frame (world for static geometry, object frame for a car).
struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  Material material = Material::Ground;
  uint32_t seed = 0;  // appearance (shared by the parts of one car or building)
};

enum class Motion : uint8_t {
  Static,     // fixed pose (parked cars)
  Lane,       // drives along the street: z = z0 + speed * t, x = x0 + weave(t), heading follows
  Crossing,   // drives across the street on a side street: x = x0 + speed * t, z = z0, heading +-pi/2
  EgoLocked,  // fixed pose relative to camera 2 (the paper's Fig. 4: ahead at the ego speed)
};

// A rigid body (a car). Local frame: x right, y down, z forward, origin on the ground below
// the car's centre.
struct Object {
  std::vector<Box> parts;
  Motion motion = Motion::Static;
  uint16_t label = 0;      // obj_map id: > 0 exactly for moving objects
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();      // Static: object-to-world
  Eigen::Isometry3d relative = Eigen::Isometry3d::Identity();  // EgoLocked: object-to-camera-2
  double x0 = 0, z0 = 0, speed = 0, heading = 0;  // Lane (heading 0 = along +z, pi = oncoming), Crossing
  double weave_amp = 0, weave_omega = 0, weave_phase = 0;
  bool moving() const { return motion != Motion::Static; }
};

struct Appearance {
  Eigen::Vector3d sun{0.3, -0.8, 0.5};  // unit vector towards the sun (world; y down, so y < 0)
  Eigen::Vector3d sky_zenith{0.30, 0.50, 0.85}, sky_horizon{0.82, 0.86, 0.92};
  double cloud_cover = 0.4;
  double asphalt = 0.38;        // road grey level
  Eigen::Vector3d verge{0.35, 0.45, 0.20};  // grass / dirt colour
  uint32_t seed = 0;
};

struct Scene {
  uint64_t seed = 0;
  SceneOptions options;
  Appearance look;
  // Ego motion of camera 2 (seconds tau = frame / fps):
  //   z = v tau + v a_v / w_v (sin(w_v tau + p_v) - sin p_v), x = a_x sin(w_x tau + p_x),
  //   yaw = a_y sin(w_y tau + p_y).
  double ego_speed = 8.0, speed_amp = 0, speed_omega = 1, speed_phase = 0;
  double lateral_amp = 0, lateral_omega = 1, lateral_phase = 0;
  double yaw_amp = 0, yaw_omega = 1, yaw_phase = 0;
  // Static world: the finite ground plane y = kCameraHeight (x in [-ground_half_width,
  // ground_half_width], z in [z_min, z_max]) and boxes.
  double ground_half_width = 300, z_min = -100, z_max = 300;
  double road_half_width = 5.25;     // three lanes of 3.5 m: x = -3.5 (oncoming), 0 (ego), +3.5
  double parking_half_width = 7.0;   // parking strips 5.25 < |x| < 7
  double sidewalk_half_width = 10.0; // kerb at |x| = 7, pavement to |x| = 10
  std::vector<double> crossings;     // z of zebra crossings
  // Junctions: side streets across the whole ground at these z (each also a zebra crossing),
  // asphalt for |z - junction| < junction_half_width; nothing is built beside the street for
  // |z - junction| < junction_clear (the side street and its pavement corners).
  std::vector<double> junctions;
  double junction_half_width = 5.0;
  double junction_clear = 7.0;
  std::vector<Box> boxes;
  std::vector<Object> objects;

  // Camera-to-street (world) pose of camera 2 or 3 at a (possibly fractional) frame.
  Eigen::Isometry3d camera_to_world(double frame, int camera = 2) const;
  // Object-to-world pose at a frame.
  Eigen::Isometry3d object_to_world(int object, double frame) const;
  // Camera-to-world in the file convention: the world is the same camera at frame 0.
  Eigen::Isometry3d camera_pose_file(int frame, int camera = 2) const;
  int moving_count() const;
  // Whether [z0, z1] reaches within `half` of a junction's centre line.
  bool near_junction(double z0, double z1, double half) const;
  // Index of the Fig.-4 (EgoLocked) object, -1 if there is none.
  int ego_locked_object() const;
};

Scene make_scene(const SceneOptions& options, uint64_t seed);

// ---------------------------------------------------------------------------------------------
// Rendering and ground truth
// ---------------------------------------------------------------------------------------------
struct RenderOptions {
  int supersample = 3;  // ss x ss colour samples (regular grid, box filter) per anti-aliased pixel
  // true: only pixels with a geometric edge (their 4 corner rays and the centre ray do not all
  // hit one face of one box) get ss x ss samples; the others one sample whose textures are
  // band-limited to the pixel. false: ss x ss samples everywhere (reference; ss^2 times slower).
  bool adaptive = true;
  int threads = 1;      // rows are split over this many std::threads; results do not depend on it
};

// What the pixel centre's ray hits, in the frame of the thing it hit.
struct SurfacePoint {
  static constexpr int32_t kSky = -2, kStatic = -1;
  int32_t owner = kSky;  // kSky, kStatic (world geometry) or the object index
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // in the owner's frame; for the sky: the world direction
};

struct View {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;            // interleaved 8-bit colour (supersampled)
  std::vector<float> depth;            // camera z of the centre sample, metres; +inf = sky
  std::vector<uint16_t> label;         // obj_map: label of the moving object at the centre, 0 otherwise
  std::vector<SurfacePoint> points;    // centre-sample surface points (ground truth source)
};
View render_view(const Scene& scene, const Intrinsics& K, int frame, int camera, const RenderOptions& options);

// Ground truth of camera 2 between frame t and t + 1, per pixel of frame t.
struct MotionGT {
  int width = 0, height = 0;
  std::vector<float> flow_u, flow_v;    // forward optical flow t -> t+1, pixels (0 where invalid)
  std::vector<uint8_t> flow_occ;        // 1: the point projects in front of camera 2 at t+1 (any position)
  std::vector<uint8_t> flow_noc;        // 1: ... inside the t+1 image and not occluded there
  std::vector<float> disp0_occ;         // disparity of frame t, f B / depth, 0 = invalid (sky)
  std::vector<float> disp0_noc;         // ... where the point is also visible in camera 3 at t
  std::vector<float> disp1_occ;         // disparity at t+1 of the point seen at the pixel (KITTI disp_*_1)
  std::vector<float> disp1_noc;         // ... where the point is visible in cameras 2 and 3 at t+1
  std::vector<uint16_t> obj_map;        // label of the moving object, 0 = background
};
MotionGT motion_ground_truth(const Scene& scene, const Intrinsics& K, const View& left_t, int frame,
                             int threads = 1);

// ---------------------------------------------------------------------------------------------
// Writers (KITTI layouts)
// ---------------------------------------------------------------------------------------------
struct GeneratorOptions {
  std::filesystem::path out;
  int width = 416, height = 128;
  int sequences = 4;        // KITTI raw drives
  int frames = 100;         // frames per drive
  int kitti2015_pairs = 20; // KITTI 2015 training pairs (each its own short scene)
  int objects = 4;          // moving cars per drive / pair
  int crossing = 0;         // cars crossing the street at junctions, per drive / pair
  double parked_per_100m = 6.0;
  double static_ahead_prob = 0.25;  // 1 = the Fig.-4 car in every drive and pair
  double ego_speed_min = 4.0, ego_speed_max = 11.0;
  int supersample = 3;
  bool adaptive = true;     // RenderOptions::adaptive
  int threads = 2;
  uint64_t seed = 1;
  std::string date = "2000_01_01";
  bool raw_motion_gt = false;  // also flow / obj_map per raw frame under <drive>/synth_gt/
  bool sky_flow = true;        // false: sky pixels invalid in the flow files too (as in real KITTI)
  bool verbose = false;        // progress on stderr
};

struct GeneratorReport {
  long raw_frames = 0, kitti2015_pairs = 0;
  double seconds = 0;
};

// Seeds of the scenes, derived from the generator seed (one stream per drive, one per pair).
uint64_t sequence_seed(uint64_t seed, int sequence);
uint64_t pair_seed(uint64_t seed, int pair);

// The text of calib_cam_to_cam.txt for these intrinsics (the key layout of KITTI raw): cameras
// 0..3 rectified, camera 0 the reference, camera 2 0.06 m left of it, cameras 1 and 3 0.54 m
// right of cameras 0 and 2; so that b_k = -P_rect_0k[0,3] / fx gives b3 - b2 = 0.54 m.
std::string calib_cam_to_cam_text(const Intrinsics& K);

// Writes everything GeneratorOptions asks for; throws epc::Error on I/O failures.
GeneratorReport generate(const GeneratorOptions& options);

}  // namespace epc::data::synth
