#pragma once
// Where epc-infer's frames come from: one image, an image folder, a video file, a KITTI raw
// recording or a KITTI 2015 folder, each turned into sequences of consecutive frames with the
// output key of every frame (docs/infer.md) and its camera (calibration, user values or the
// default camera).
#include <array>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "data/calibration.hpp"
#include "data/kitti_io.hpp"

namespace epc::infer {

enum class InputKind { Auto, Image, Folder, Video, KittiRaw, Kitti2015 };

// "auto", "image", "folder", "video", "kitti-raw", "kitti2015"; Error on anything else.
InputKind parse_input_kind(const std::string& name);
std::string input_kind_name(InputKind kind);

// User camera values in pixels of the original images; each one given replaces the
// calibration's (or the default camera's) value.
struct CameraOverride {
  std::optional<double> fx, fy, cx, cy;
  std::optional<double> baseline;  // metres
};

struct InputOptions {
  std::filesystem::path path;
  InputKind kind = InputKind::Auto;
  // A calib_cam_to_cam.txt whose camera 2 serves every frame without a calibration of its own
  // (KITTI 2015 without calib_cam_to_cam/, image folders, videos, single images).
  std::filesystem::path calib_file;
  std::filesystem::path split_file;  // KITTI raw: only the frames of this split
  int frame_step = 1;                // video: every k-th frame
  int max_frames = 0;                // at most this many output frames (0 = all)
};

// One frame of a sequence. Frames without a key are neighbours only (KITTI 2015's _11, the
// t-1 / t+1 frames around split frames): they feed the networks but get no outputs.
struct Frame {
  std::string key;     // output file stem (docs/infer.md)
  std::string source;  // the file it came from ("video.mp4#42" for a video frame)
  std::function<data::ImageRGB()> load;          // decodes it; safe to call from another thread
  std::optional<data::Intrinsics> intrinsics;    // from a calibration
  std::array<int, 2> calibrated_size{0, 0};      // the image size they are for; 0 = this image's
  double baseline = 0;                           // stereo baseline (metres) from a calibration; 0 = unknown
  bool emit() const { return !key.empty(); }
};

// Consecutive frames in time: frame i + 1 follows frame i.
struct Sequence {
  std::string name;
  std::vector<Frame> frames;
};

struct Inputs {
  InputKind kind = InputKind::Auto;  // the resolved kind
  std::vector<Sequence> sequences;
  std::string camera_note;           // where the intrinsics come from, for summary.json
  size_t emitted() const;
};

// Indexes the input (lists files, reads calibrations; decodes nothing but a video). Error
// naming the path on a missing file, a folder without images, an unreadable video, ...
Inputs open_inputs(const InputOptions& options);

// The kind the path looks like: a video or image file by extension; a folder with image_2/
// (or training/image_2/) is KITTI 2015; one with <date>/calib_cam_to_cam.txt, a date folder
// or a *_sync drive folder is KITTI raw; any other folder an image folder.
InputKind detect_input_kind(const std::filesystem::path& path);

// The default camera: KITTI's camera 2 in normalised units as monodepth2's default K
// (fx = 0.58 W, fy = 1.92 H, principal point at the image centre), here with the principal
// point at ((W - 1) / 2, (H - 1) / 2) in the pixel-centre convention of docs/data.md.
data::Intrinsics default_intrinsics(int width, int height);
constexpr double kDefaultBaseline = 0.54;  // KITTI's stereo rig (metres)

// The camera of one frame of size width x height: calibration values where present, else
// the default camera's, then every user value on top.
struct Camera {
  data::Intrinsics k;
  double baseline = kDefaultBaseline;
};
Camera resolve_camera(const Frame& frame, const CameraOverride& user, int width, int height);

}  // namespace epc::infer
