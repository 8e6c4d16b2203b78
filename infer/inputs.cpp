#include "infer/inputs.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <system_error>

#include "data/datasets.hpp"
#include "data/file_util.hpp"
#include "data/image_ops.hpp"
#include "data/video/video_dataset.hpp"
#include "engine/error.hpp"

namespace fs = std::filesystem;

namespace epc::infer {
namespace {

using data::is_dir;
using data::is_file;

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}



std::vector<fs::path> subdirs(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_directory(ec)) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

bool has_extension(const fs::path& p, std::initializer_list<const char*> exts) {
  const std::string e = lower(p.extension().string());
  return std::any_of(exts.begin(), exts.end(), [&](const char* x) { return e == x; });
}

bool is_image_file(const fs::path& p) { return has_extension(p, {".png", ".jpg", ".jpeg"}); }
bool is_video_file(const fs::path& p) {
  return has_extension(p, {".mp4", ".avi", ".mkv", ".mov", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv", ".flv"});
}

std::string pad10(long long frame) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%010lld", frame);
  return buf;
}

// A frame whose pixels come from one file.
Frame file_frame(std::string key, const fs::path& file) {
  Frame f;
  f.key = std::move(key);
  f.source = file.string();
  f.load = [file] { return data::read_image_rgb(file); };
  return f;
}

// The calibration that serves frames without one of their own (--calib).
struct SharedCamera {
  std::optional<data::Intrinsics> k;
  std::array<int, 2> size{0, 0};
  double baseline = 0;
};

SharedCamera shared_camera(const fs::path& calib_file) {
  SharedCamera c;
  if (calib_file.empty()) return c;
  const data::CamToCamCalib calib = data::read_calib_cam_to_cam(calib_file);
  c.k = calib.intrinsics(2);
  c.size = calib.S_rect(2);
  c.baseline = calib.stereo_baseline();
  return c;
}

void apply(const SharedCamera& c, Frame& f) {
  f.intrinsics = c.k;
  f.calibrated_size = c.size;
  f.baseline = c.baseline;
}

std::string shared_note(const fs::path& calib_file) {
  return calib_file.empty() ? "default camera (KITTI camera 2, normalised)" : "camera 2 of " + calib_file.string();
}

// ---- single image, image folder, video ----

Inputs open_image(const InputOptions& o) {
  if (!is_file(o.path)) throw Error(o.path.string() + ": file not found");
  if (!is_image_file(o.path))
    throw Error(o.path.string() + ": unsupported image format '" + o.path.extension().string() +
                "' (epc-infer reads .png, .jpg, .jpeg)");
  Inputs in;
  Sequence s;
  s.name = o.path.stem().string();
  s.frames.push_back(file_frame(o.path.stem().string(), o.path));
  apply(shared_camera(o.calib_file), s.frames.back());
  in.sequences.push_back(std::move(s));
  in.camera_note = shared_note(o.calib_file);
  return in;
}

Inputs open_folder(const InputOptions& o) {
  data::ImageFolderOptions fo;
  fo.dir = o.path;
  fo.source_offsets = {};
  const data::ImageFolderDataset ds(fo);
  const SharedCamera cam = shared_camera(o.calib_file);
  Inputs in;
  Sequence s;
  s.name = o.path.filename().string();
  std::set<std::string> keys;
  for (const fs::path& f : ds.files()) {
    const std::string key = f.stem().string();
    if (!keys.insert(key).second)
      throw Error(f.string() + ": another image of " + o.path.string() + " has the stem '" + key +
                  "', which names the outputs: rename one of them");
    s.frames.push_back(file_frame(key, f));
    apply(cam, s.frames.back());
  }
  in.sequences.push_back(std::move(s));
  in.camera_note = shared_note(o.calib_file);
  return in;
}

Inputs open_video(const InputOptions& o) {
  if (!is_file(o.path)) throw Error(o.path.string() + ": file not found");
  if (!data::video_support_available()) throw Error(o.path.string() + ": this build has no OpenCV video support");
  data::VideoOptions vo;
  vo.file = o.path;
  vo.source_offsets = {};
  vo.frame_step = o.frame_step;
  vo.max_frames = o.max_frames > 0 ? o.max_frames + 1 : 0;  // + the successor of the last one
  auto ds = std::make_shared<const data::VideoDataset>(vo);
  if (ds->size() == 0) throw Error(o.path.string() + ": the video has no frames");
  const SharedCamera cam = shared_camera(o.calib_file);
  Inputs in;
  Sequence s;
  s.name = o.path.stem().string();
  for (size_t i = 0; i < ds->size(); ++i) {
    char key[32];
    std::snprintf(key, sizeof key, "frame_%06zu", i * size_t(o.frame_step));
    Frame f;
    f.key = key;
    f.source = o.path.string() + "#" + std::to_string(i * size_t(o.frame_step));
    f.load = [ds, i] { return ds->load(i).target; };
    apply(cam, f);
    s.frames.push_back(std::move(f));
  }
  in.sequences.push_back(std::move(s));
  in.camera_note = shared_note(o.calib_file);
  return in;
}

// ---- KITTI raw ----

bool looks_like_date_dir(const fs::path& p) { return is_file(p / "calib_cam_to_cam.txt"); }
bool looks_like_drive_dir(const fs::path& p) {
  const std::string n = p.filename().string();
  return n.size() > 5 && n.substr(n.size() - 5) == "_sync" && (is_dir(p / "image_02") || is_dir(p / "image_03"));
}

Inputs open_kitti_raw(const InputOptions& o) {
  data::KittiRawOptions ro;
  ro.source_offsets = {};
  ro.stereo = false;
  ro.split_file = o.split_file;
  const fs::path path = fs::absolute(o.path).lexically_normal();
  if (looks_like_drive_dir(path)) {
    ro.root = path.parent_path().parent_path();
    ro.drives = {path.parent_path().filename().string() + "/" + path.filename().string()};
  } else if (looks_like_date_dir(path)) {
    ro.root = path.parent_path();
    for (const fs::path& d : subdirs(path))
      if (looks_like_drive_dir(d)) ro.drives.push_back(path.filename().string() + "/" + d.filename().string());
    if (ro.drives.empty()) throw Error(path.string() + ": no <date>_drive_<nnnn>_sync folders");
  } else {
    ro.root = path;
  }
  if (!ro.split_file.empty()) ro.drives.clear();  // the split names the frames
  const data::KittiRawDataset ds(ro);
  if (ds.size() == 0) throw Error(o.path.string() + ": no KITTI raw frames found");

  // Emitted frames per (drive, camera), and the calibration of each drive.
  struct DriveFrames {
    std::set<long long> emitted;
    size_t calib_index = 0;  // a dataset index of this drive (for its calibration)
  };
  std::map<std::pair<std::string, bool>, DriveFrames> drives;
  for (size_t i = 0; i < ds.size(); ++i) {
    const auto& it = ds.item(i);
    auto& d = drives[{it.drive, it.right}];
    d.emitted.insert(it.frame);
    d.calib_index = i;
  }
  Inputs in;
  for (const auto& [drive_cam, d] : drives) {
    const auto& [drive, right] = drive_cam;
    const data::CamToCamCalib& calib = ds.calibration_of(d.calib_index);
    const int cam = right ? 3 : 2;
    // The emitted frames and their t-1 / t+1 neighbours that exist on disk.
    std::set<long long> frames = d.emitted;
    for (long long f : d.emitted)
      for (long long n : {f - 1, f + 1})
        if (n >= 0 && is_file(ds.image_path(drive, n, right))) frames.insert(n);
    const std::string folder = fs::path(drive).filename().string();
    Sequence* seq = nullptr;
    long long last = -2;
    for (long long f : frames) {
      if (f != last + 1 || !seq) {  // a gap starts a new sequence
        in.sequences.emplace_back();
        seq = &in.sequences.back();
        seq->name = folder + (right ? "_image_03" : "") + "_" + pad10(f);
      }
      last = f;
      const std::string key =
          d.emitted.count(f) ? folder + "_" + pad10(f) + (right ? "_image_03" : "") : std::string();
      Frame fr = file_frame(key, ds.image_path(drive, f, right));
      fr.intrinsics = calib.intrinsics(cam);
      fr.calibrated_size = calib.S_rect(cam);
      fr.baseline = calib.stereo_baseline();
      seq->frames.push_back(std::move(fr));
    }
  }
  in.camera_note = "calib_cam_to_cam.txt of each recording day";
  return in;
}

// ---- KITTI 2015 ----

fs::path kitti2015_root(const fs::path& p) {
  if (is_dir(p / "image_2")) return p;
  if (is_dir(p / "training" / "image_2")) return p / "training";
  if (is_dir(p / "testing" / "image_2")) return p / "testing";
  throw Error(p.string() + ": not a KITTI 2015 folder (no image_2/, training/image_2/ or testing/image_2/)");
}

// A single calib_cam_to_cam*.txt next to the training/ folder (the recording day's raw
// calibration, as the shared sample has), when no per-frame calibration exists.
fs::path find_shared_kitti2015_calib(const fs::path& root) {
  for (const fs::path& dir : {root, root.parent_path()}) {
    std::vector<fs::path> found;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string n = e.path().filename().string();
      if (e.is_regular_file(ec) && n.rfind("calib_cam_to_cam", 0) == 0 && e.path().extension() == ".txt")
        found.push_back(e.path());
    }
    if (found.size() == 1) return found.front();
  }
  return {};
}

Inputs open_kitti2015(const InputOptions& o) {
  const fs::path root = kitti2015_root(o.path);
  const bool per_frame = is_dir(root / "calib_cam_to_cam");
  fs::path calib_file = o.calib_file;
  if (calib_file.empty() && !per_frame) calib_file = find_shared_kitti2015_calib(root);
  data::Kitti2015Options ko;
  ko.root = root;
  ko.calib_file = calib_file;
  ko.need_next = false;
  ko.need_stereo = false;
  ko.load_gt = false;
  const data::Kitti2015Dataset ds(ko);  // indexes and checks the frames and calibrations
  const SharedCamera shared = shared_camera(calib_file);
  Inputs in;
  for (size_t i = 0; i < ds.size(); ++i) {
    const std::string id = ds.sample_id(i);
    Sequence s;
    s.name = id;
    SharedCamera cam = shared;
    if (per_frame && is_file(root / "calib_cam_to_cam" / (id + ".txt")))
      cam = shared_camera(root / "calib_cam_to_cam" / (id + ".txt"));
    s.frames.push_back(file_frame(id + "_10", root / "image_2" / (id + "_10.png")));
    const fs::path next = root / "image_2" / (id + "_11.png");
    if (is_file(next)) s.frames.push_back(file_frame("", next));
    for (Frame& f : s.frames) apply(cam, f);
    in.sequences.push_back(std::move(s));
  }
  in.camera_note = per_frame ? "calib_cam_to_cam/<frame>.txt" : shared_note(calib_file);
  return in;
}

// Keeps the first `max_frames` emitted frames (and the neighbour after the last one).
void limit_frames(Inputs& in, int max_frames) {
  if (max_frames <= 0) return;
  size_t left = size_t(max_frames);
  std::vector<Sequence> kept;
  for (Sequence& s : in.sequences) {
    if (left == 0) break;
    size_t end = 0;
    for (; end < s.frames.size() && left > 0; ++end)
      if (s.frames[end].emit()) --left;
    if (left == 0 && end < s.frames.size()) {
      s.frames[end].key.clear();  // the successor of the last output frame: a neighbour only
      ++end;
    }
    s.frames.resize(end);
    kept.push_back(std::move(s));
  }
  in.sequences = std::move(kept);
}

}  // namespace

InputKind parse_input_kind(const std::string& name) {
  const std::map<std::string, InputKind> kinds{{"auto", InputKind::Auto},          {"image", InputKind::Image},
                                               {"folder", InputKind::Folder},      {"video", InputKind::Video},
                                               {"kitti-raw", InputKind::KittiRaw}, {"kitti2015", InputKind::Kitti2015}};
  const auto it = kinds.find(name);
  if (it == kinds.end())
    throw Error("unknown input type '" + name + "' (auto, image, folder, video, kitti-raw, kitti2015)");
  return it->second;
}

std::string input_kind_name(InputKind kind) {
  switch (kind) {
    case InputKind::Auto: return "auto";
    case InputKind::Image: return "image";
    case InputKind::Folder: return "folder";
    case InputKind::Video: return "video";
    case InputKind::KittiRaw: return "kitti-raw";
    case InputKind::Kitti2015: return "kitti2015";
  }
  return "?";
}

size_t Inputs::emitted() const {
  size_t n = 0;
  for (const Sequence& s : sequences)
    for (const Frame& f : s.frames) n += f.emit() ? 1 : 0;
  return n;
}

InputKind detect_input_kind(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path.string() + ": file not found");
  if (!is_dir(path)) {
    if (is_video_file(path)) return InputKind::Video;
    if (is_image_file(path)) return InputKind::Image;
    throw Error(path.string() + ": unsupported input '" + path.extension().string() +
                "' (an image .png/.jpg/.jpeg, a video, or a folder; --type names the kind)");
  }
  if (is_dir(path / "image_2") || is_dir(path / "training" / "image_2") || is_dir(path / "testing" / "image_2"))
    return InputKind::Kitti2015;
  if (looks_like_drive_dir(path) || looks_like_date_dir(path)) return InputKind::KittiRaw;
  for (const fs::path& d : subdirs(path))
    if (looks_like_date_dir(d)) return InputKind::KittiRaw;
  return InputKind::Folder;
}

Inputs open_inputs(const InputOptions& options) {
  if (options.frame_step < 1) throw Error("--frame-step must be >= 1");
  if (options.max_frames < 0) throw Error("--max-frames must be >= 0");
  const InputKind kind = options.kind == InputKind::Auto ? detect_input_kind(options.path) : options.kind;
  std::error_code ec;
  if (!fs::exists(options.path, ec)) throw Error(options.path.string() + ": file not found");
  Inputs in;
  switch (kind) {
    case InputKind::Image: in = open_image(options); break;
    case InputKind::Folder: in = open_folder(options); break;
    case InputKind::Video: in = open_video(options); break;
    case InputKind::KittiRaw: in = open_kitti_raw(options); break;
    case InputKind::Kitti2015: in = open_kitti2015(options); break;
    case InputKind::Auto: break;
  }
  in.kind = kind;
  limit_frames(in, options.max_frames);
  if (in.emitted() == 0) throw Error(options.path.string() + ": no frames to process");
  return in;
}

data::Intrinsics default_intrinsics(int width, int height) {
  return {0.58 * width, 1.92 * height, 0.5 * width - 0.5, 0.5 * height - 0.5};
}

Camera resolve_camera(const Frame& frame, const CameraOverride& user, int width, int height) {
  Camera c;
  if (frame.intrinsics) {
    const auto [cw, ch] = frame.calibrated_size;
    c.k = (cw > 0 && ch > 0 && (cw != width || ch != height))
              ? data::scale_intrinsics(*frame.intrinsics, cw, ch, width, height)
              : *frame.intrinsics;
  } else {
    c.k = default_intrinsics(width, height);
  }
  if (frame.baseline > 0) c.baseline = frame.baseline;
  if (user.fx) c.k.fx = *user.fx;
  if (user.fy) c.k.fy = *user.fy;
  if (user.cx) c.k.cx = *user.cx;
  if (user.cy) c.k.cy = *user.cy;
  if (user.baseline) c.baseline = *user.baseline;
  return c;
}

}  // namespace epc::infer
