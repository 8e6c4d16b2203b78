#pragma once
// Datasets: KITTI raw sequences, KITTI 2015 scene flow, Cityscapes sequences and a plain image
// folder (and, in data/video/, a video file) behind one interface that the Loader (loader.hpp)
// batches.
//
// Bad input: constructing a dataset indexes it (lists files, checks that every file a sample
// needs exists, reads calibrations) and throws epc::Error naming the missing file, the
// malformed line or the too-short sequence; with `skip_bad` it leaves such samples out and
// counts them in skipped(). Decoding happens in load(), which throws an Error naming the file
// (truncated PNG, wrong bit depth, size that does not match the calibration); the Loader's own
// skip_bad option turns those into skips. Nothing is silently replaced.
#include <array>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "data/calibration.hpp"
#include "data/kitti_io.hpp"

namespace epc::data {

// What a dataset (or loader) left out, with one reason per item (file and why).
struct SkipLog {
  size_t count = 0;
  std::vector<std::string> reasons;
  void add(std::string reason) {
    ++count;
    reasons.push_back(std::move(reason));
  }
};

struct GroundTruth {
  // KITTI 2015, of frame t (_10): disparities of t, and of t+1 warped into t; flow t -> t+1.
  std::optional<ScalarMap> disp_occ_0, disp_noc_0, disp_occ_1, disp_noc_1;
  std::optional<FlowMap> flow_occ, flow_noc;
  std::optional<LabelMap> obj_map;
  // KITTI raw: sparse LiDAR depth (metres) of the target image, when asked for and present.
  std::optional<ScalarMap> depth;
};

struct Sample {
  std::string id;                  // e.g. "2011_09_26/2011_09_26_drive_0023_sync 3 l" (a split line)
  ImageRGB target;                 // frame t
  std::vector<ImageRGB> sources;   // temporal neighbours, in the order of source_offsets
  std::vector<int> source_offsets; // frame offsets of the sources relative to t (e.g. -1, +1)
  std::optional<ImageRGB> stereo;  // the other camera of the rig at time t
  std::optional<Intrinsics> intrinsics;  // of target (and stereo, rectified alike), in its pixels
  double baseline = 0;             // stereo baseline in metres; 0 = unknown
  // +1: the stereo image is from the camera to the right of the target's camera (target is a
  // left image), -1: to the left. The stereo camera's centre is at x = side * baseline in the
  // target camera's frame.
  int stereo_side = +1;
  bool swapped = false;            // load(i, swap_stereo = true) exchanged the two cameras
  GroundTruth gt;
};

class Dataset {
 public:
  virtual ~Dataset() = default;
  virtual std::string name() const = 0;
  virtual size_t size() const = 0;
  virtual std::string sample_id(size_t index) const = 0;
  // Temporal sources every sample has; and whether every sample has a stereo image (then
  // load(i, true) gives the other camera's view: target, sources and intrinsics of the other
  // camera, the original target as `stereo`, stereo_side negated).
  virtual int num_sources() const = 0;
  virtual bool has_stereo() const = 0;
  // Thread-safe (the Loader calls it from several threads).
  virtual Sample load(size_t index, bool swap_stereo = false) const = 0;
  const SkipLog& skipped() const { return skipped_; }

 protected:
  void check_index(size_t index) const;
  SkipLog skipped_;
};

// ---- KITTI raw: <root>/<date>/<date>_drive_<nnnn>_sync/image_02|03/data/<10 digits>.png ----
struct KittiRawOptions {
  std::filesystem::path root;        // the folder holding the <date>/ folders
  // Optional split file. Lines either "<date>/<drive>_sync <frame> [l|r]" (monodepth2; side
  // defaults to l) or "<left image path> <right image path>" relative to root (the side is the
  // first path's camera). Without a split: every frame of every drive that has all sources.
  std::filesystem::path split_file;
  std::vector<std::string> drives;   // without a split: only these "<date>/<drive>_sync"; empty = all
  std::vector<int> source_offsets = {-1, 1};
  bool stereo = true;                // load the other camera's image of t
  bool both_sides = false;           // without a split: each frame as "l" and as "r"
  bool load_depth_gt = false;        // proj_depth/velodyne_raw/image_0X/<frame>.png, where present
  std::string image_ext = ".png";    // ".jpg" for monodepth's converted copies
  bool skip_bad = false;
};

class KittiRawDataset : public Dataset {
 public:
  explicit KittiRawDataset(KittiRawOptions options);
  std::string name() const override { return "kitti_raw"; }
  size_t size() const override { return items_.size(); }
  std::string sample_id(size_t index) const override;
  int num_sources() const override { return int(options_.source_offsets.size()); }
  bool has_stereo() const override { return options_.stereo; }
  Sample load(size_t index, bool swap_stereo = false) const override;

  struct Item {
    std::string drive;  // "<date>/<drive>_sync"
    long long frame = 0;
    bool right = false;  // target is image_03
    size_t calib = 0;    // index into calibs_
    int line = 0;        // 1-based line in the split file (0 without a split)
  };
  const Item& item(size_t index) const { return items_.at(index); }
  const CamToCamCalib& calibration_of(size_t index) const { return calibs_.at(items_.at(index).calib); }
  std::filesystem::path image_path(const std::string& drive, long long frame, bool right) const;

 private:
  KittiRawOptions options_;
  std::vector<Item> items_;
  std::vector<CamToCamCalib> calibs_;
};

// The KITTI raw layout, written once. Drives: the <date>/<drive> folders under root that hold
// image_02/data, in natural order of date, then drive.
std::vector<std::string> list_kitti_raw_drives(const std::filesystem::path& root);
// Projected depth of one frame: <root>/<drive>/proj_depth/<kind>/image_02|03/<frame:010>.png.
enum class KittiRawDepth { groundtruth, velodyne_raw };  // the dense annotated depth; the raw scan
std::filesystem::path kitti_raw_depth_path(const std::filesystem::path& root, const std::string& drive,
                                           long long frame, bool right, KittiRawDepth kind);

// Reads a split file of either format above into (drive, frame, right) triples. Error naming
// the file and line on a malformed line; with skip, such lines are counted in `log`.
std::vector<KittiRawDataset::Item> read_kitti_split(const std::filesystem::path& file, bool skip = false,
                                                    SkipLog* log = nullptr);

// ---- KITTI 2015 scene flow: <root> = training/ (or testing/) ----
struct Kitti2015Options {
  std::filesystem::path root;
  // Calibration for every frame when the per-frame <root>/calib_cam_to_cam/NNNNNN.txt is
  // absent (e.g. the recording day's calib_cam_to_cam.txt). Without either, samples carry no
  // intrinsics.
  std::filesystem::path calib_file;
  bool need_next = true;        // NNNNNN_11 of image_2 required (the one temporal source)
  bool need_stereo = true;      // image_3/NNNNNN_10 required
  bool load_gt = true;          // load whatever ground truth exists for the frame
  // Ground truth folders every frame must have ("disp_occ_0", "flow_occ", ...).
  std::vector<std::string> need_gt;
  bool skip_bad = false;
};

class Kitti2015Dataset : public Dataset {
 public:
  explicit Kitti2015Dataset(Kitti2015Options options);
  std::string name() const override { return "kitti2015"; }
  size_t size() const override { return frames_.size(); }
  std::string sample_id(size_t index) const override;
  int num_sources() const override { return options_.need_next ? 1 : 0; }
  bool has_stereo() const override { return options_.need_stereo; }
  Sample load(size_t index, bool swap_stereo = false) const override;

  // "disp_occ_0", "disp_noc_0", "disp_occ_1", "disp_noc_1", "flow_occ", "flow_noc", "obj_map".
  static const std::vector<std::string>& gt_kinds();
  bool has_gt(size_t index, const std::string& kind) const;  // the file exists
  // How many frames have each kind: absent kinds (e.g. flow_occ in the shared sample) are 0.
  size_t count_gt(const std::string& kind) const;

 private:
  struct Frame {
    std::string id;  // "000001"
    bool next = false, stereo = false, stereo_next = false;
    std::vector<bool> gt;  // per gt_kinds()
    int calib = -1;        // index into calibs_, -1 = none
  };
  Kitti2015Options options_;
  std::vector<Frame> frames_;
  std::vector<CamToCamCalib> calibs_;
};

// ---- Cityscapes: <root>/leftImg8bit_sequence/<split>/<city>/<city>_<seq>_<frame>_leftImg8bit.png,
//      rightImg8bit_sequence/... _rightImg8bit.png, camera/<split>/<city>/<city>_<seq>_<frame>_camera.json ----
struct CityscapesOptions {
  std::filesystem::path root;
  std::string split = "train";
  std::vector<int> source_offsets = {-1, 1};
  bool stereo = true;
  // Fraction of rows cut off at the bottom (the ego car's bonnet; struct2depth and monodepth2
  // cut about 0.25). Cropping the bottom keeps fx, fy, cx, cy.
  double crop_bottom = 0.0;
  bool skip_bad = false;
};

// The camera file: intrinsic fx, fy, u0, v0 and extrinsic baseline (metres).
struct CityscapesCamera {
  Intrinsics intrinsics;
  double baseline = 0;
};
CityscapesCamera read_cityscapes_camera(const std::filesystem::path& file);

class CityscapesDataset : public Dataset {
 public:
  explicit CityscapesDataset(CityscapesOptions options);
  std::string name() const override { return "cityscapes"; }
  size_t size() const override { return items_.size(); }
  std::string sample_id(size_t index) const override;
  int num_sources() const override { return int(options_.source_offsets.size()); }
  bool has_stereo() const override { return options_.stereo; }
  Sample load(size_t index, bool swap_stereo = false) const override;

 private:
  struct Item {
    std::string city, seq;
    long long frame = 0;
    int width = 6;  // digits of the frame number in the file names
    size_t camera = 0;
  };
  std::filesystem::path frame_path(const Item& it, long long frame, bool right) const;
  CityscapesOptions options_;
  std::vector<Item> items_;
  std::vector<CityscapesCamera> cameras_;
};

// ---- A folder of images (sorted by name, digits compared as numbers) ----
struct ImageFolderOptions {
  std::filesystem::path dir;
  std::optional<Intrinsics> intrinsics;       // in pixels of the images; none: samples carry none
  std::vector<int> source_offsets = {-1, 1};  // empty: every image is a sample on its own
  std::vector<std::string> extensions = {".png", ".jpg", ".jpeg"};
  bool skip_bad = false;
};

class ImageFolderDataset : public Dataset {
 public:
  explicit ImageFolderDataset(ImageFolderOptions options);
  std::string name() const override { return "image_folder"; }
  size_t size() const override { return targets_.size(); }
  std::string sample_id(size_t index) const override;
  int num_sources() const override { return int(options_.source_offsets.size()); }
  bool has_stereo() const override { return false; }
  Sample load(size_t index, bool swap_stereo = false) const override;
  const std::vector<std::filesystem::path>& files() const { return files_; }

 private:
  ImageFolderOptions options_;
  std::vector<std::filesystem::path> files_;
  std::vector<size_t> targets_;  // indices into files_
  std::array<int, 2> size_{0, 0};  // every image must have the first one's size
};

// A video file: VideoDataset in data/video/video_dataset.hpp (library epc_data_video, OpenCV).

// "img2" < "img10": runs of digits compare as numbers.
bool natural_less(const std::string& a, const std::string& b);

}  // namespace epc::data
