#include "data/datasets.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "data/file_util.hpp"
#include "data/text_parse.hpp"
#include "engine/error.hpp"


namespace fs = std::filesystem;

namespace epc::data {
namespace {



void require_dir(const fs::path& p, const std::string& what) {
  if (!is_dir(p)) throw Error(p.string() + ": " + what + " folder not found");
}

std::vector<fs::path> list_dir(const fs::path& dir, bool want_dirs) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code e2;
    const bool is_dir = it->is_directory(e2);
    const bool is_file = it->is_regular_file(e2);
    if ((want_dirs && is_dir) || (!want_dirs && is_file)) out.push_back(it->path());
  }
  if (ec) throw Error(dir.string() + ": cannot list the folder: " + ec.message());
  std::sort(out.begin(), out.end(), [](const fs::path& a, const fs::path& b) {
    return natural_less(a.filename().string(), b.filename().string());
  });
  return out;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

bool all_digits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

std::string pad(long long v, int width) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%0*lld", width, v);
  return buf;
}

std::string size_str(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// Index-time problem: throw, or count it when skipping.
void bad(bool skip, SkipLog& log, const std::string& reason) {
  if (!skip) throw Error(reason);
  log.add(reason);
}

void require_same_size(const ImageRGB& img, const ImageRGB& ref, const fs::path& file, const std::string& ref_name) {
  if (img.width != ref.width || img.height != ref.height)
    throw Error(file.string() + ": image is " + size_str(img.width, img.height) + " but " + ref_name + " is " +
                size_str(ref.width, ref.height));
}

std::pair<int, int> offset_span(const std::vector<int>& offsets) {
  int lo = 0, hi = 0;
  for (int o : offsets) {
    if (o == 0) throw Error("source offset 0 is the target frame itself");
    lo = std::min(lo, o);
    hi = std::max(hi, o);
  }
  return {lo, hi};
}

ImageRGB crop_rows(const ImageRGB& img, int rows) {
  ImageRGB o;
  o.width = img.width;
  o.height = rows;
  o.rgb.assign(img.rgb.begin(), img.rgb.begin() + long(size_t(rows) * size_t(img.width) * 3));
  return o;
}

}  // namespace

bool natural_less(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      size_t is = i, js = j;  // skip leading zeros
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      if (ie - i != je - j) return ie - i < je - j;  // fewer leading zeros first
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

void Dataset::check_index(size_t index) const {
  if (index >= size())
    throw Error(name() + ": sample index " + std::to_string(index) + " out of range (" + std::to_string(size()) +
                " samples)");
}

// ================================ KITTI raw ================================

std::vector<KittiRawDataset::Item> read_kitti_split(const fs::path& file, bool skip, SkipLog* log) {
  SkipLog local;
  SkipLog& lg = log ? *log : local;
  const std::vector<std::string> lines = text::read_lines(file);
  std::vector<KittiRawDataset::Item> items;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = text::trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    const auto toks = text::split_ws(line);
    const std::string where = text::where(file, i);
    KittiRawDataset::Item it;
    long long frame = 0;
    const bool looks_like_path = toks.size() == 2 && toks[0].find("image_0") != std::string_view::npos;
    if ((toks.size() == 2 || toks.size() == 3) && !looks_like_path && text::parse_int64(toks[1], frame)) {
      // "<date>/<drive>_sync <frame> [l|r]"
      std::string drive(toks[0]);
      while (!drive.empty() && drive.back() == '/') drive.pop_back();
      const std::string side = toks.size() == 3 ? std::string(toks[2]) : "l";
      if (side != "l" && side != "r") {
        bad(skip, lg, where + ": side '" + printable(side) + "' is not l or r");
        continue;
      }
      if (frame < 0) {
        bad(skip, lg, where + ": negative frame number");
        continue;
      }
      it.drive = drive;
      it.frame = frame;
      it.right = side == "r";
    } else if (toks.size() == 2) {
      // "<date>/<drive>/image_02/data/<frame>.png <date>/<drive>/image_03/data/<frame>.png"
      auto parse_path = [&](std::string_view s, std::string& drive, long long& f, bool& right) {
        const fs::path p{std::string(s)};
        std::vector<std::string> parts;
        for (const auto& c : p) parts.push_back(c.string());
        // ... <date> <drive> image_0X data <frame>.<ext>
        if (parts.size() < 5) return false;
        const size_t n = parts.size();
        if (parts[n - 2] != "data" || (parts[n - 3] != "image_02" && parts[n - 3] != "image_03")) return false;
        if (!text::parse_int64(fs::path(parts[n - 1]).stem().string(), f) || f < 0) return false;
        drive = parts[n - 5] + "/" + parts[n - 4];
        right = parts[n - 3] == "image_03";
        return true;
      };
      std::string d0, d1;
      long long f0 = 0, f1 = 0;
      bool r0 = false, r1 = false;
      if (!parse_path(toks[0], d0, f0, r0) || !parse_path(toks[1], d1, f1, r1)) {
        bad(skip, lg, where + ": malformed split line (expected '<date>/<drive>_sync <frame> <l|r>' or two image paths '.../image_02/data/<frame>.png .../image_03/data/<frame>.png'): '" +
                          printable(line) + "'");
        continue;
      }
      if (d0 != d1 || f0 != f1 || r0 == r1) {
        bad(skip, lg, where + ": the two paths are not the two cameras of one frame: '" + printable(line) + "'");
        continue;
      }
      it.drive = d0;
      it.frame = f0;
      it.right = r0;
    } else {
      bad(skip, lg,
          where + ": malformed split line (expected '<date>/<drive>_sync <frame> <l|r>' or two image paths): '" +
              printable(line) + "'");
      continue;
    }
    it.line = int(i + 1);
    items.push_back(it);
  }
  return items;
}

std::vector<std::string> list_kitti_raw_drives(const fs::path& root) {
  std::vector<std::string> out;
  for (const fs::path& date_dir : list_dir(root, true))
    for (const fs::path& drive_dir : list_dir(date_dir, true))
      if (is_dir(drive_dir / "image_02" / "data"))
        out.push_back(date_dir.filename().string() + "/" + drive_dir.filename().string());
  return out;
}

fs::path kitti_raw_depth_path(const fs::path& root, const std::string& drive, long long frame, bool right,
                              KittiRawDepth kind) {
  return root / drive / "proj_depth" / (kind == KittiRawDepth::groundtruth ? "groundtruth" : "velodyne_raw") /
         (right ? "image_03" : "image_02") / (pad(frame, 10) + ".png");
}

fs::path KittiRawDataset::image_path(const std::string& drive, long long frame, bool right) const {
  return options_.root / drive / (right ? "image_03" : "image_02") / "data" / (pad(frame, 10) + options_.image_ext);
}

KittiRawDataset::KittiRawDataset(KittiRawOptions options) : options_(std::move(options)) {
  require_dir(options_.root, "KITTI raw root");
  const auto [lo, hi] = offset_span(options_.source_offsets);
  const bool skip = options_.skip_bad;

  std::vector<Item> candidates;
  std::vector<std::string> origin;  // for messages: "split.txt:12" or the drive
  if (!options_.split_file.empty()) {
    candidates = read_kitti_split(options_.split_file, skip, &skipped_);
    for (const Item& it : candidates) origin.push_back(text::where(options_.split_file, size_t(it.line - 1)));
  } else {
    const std::set<std::string> wanted(options_.drives.begin(), options_.drives.end());
    std::set<std::string> seen;
    for (const std::string& drive : list_kitti_raw_drives(options_.root)) {
      const fs::path left_dir = options_.root / drive / "image_02" / "data";
      if (!wanted.empty() && !wanted.count(drive)) continue;
      seen.insert(drive);
      std::set<long long> frames;
      for (const fs::path& f : list_dir(left_dir, false)) {
        long long n = 0;
        if (lower(f.extension().string()) == lower(options_.image_ext) && text::parse_int64(f.stem().string(), n))
          frames.insert(n);
      }
      const long long need = hi - lo + 1;
      if (static_cast<long long>(frames.size()) < need) {
        bad(skip, skipped_,
            left_dir.string() + ": sequence too short: " + std::to_string(frames.size()) +
                " frames, a sample needs " + std::to_string(need) + " (offsets " + std::to_string(lo) + ".." +
                std::to_string(hi) + ")");
        continue;
      }
      for (long long t : frames) {
        bool ok = true;
        for (int o : options_.source_offsets) ok = ok && frames.count(t + o);
        if (!ok) continue;  // sequence ends (or gaps): not a sample, not an error
        for (int side = 0; side < (options_.both_sides ? 2 : 1); ++side) {
          Item it;
          it.drive = drive;
          it.frame = t;
          it.right = side == 1;
          candidates.push_back(it);
          origin.push_back(drive);
        }
      }
    }
    for (const std::string& d : wanted)
      if (!seen.count(d)) bad(skip, skipped_, (options_.root / d).string() + ": drive not found (no image_02/data)");
    if (candidates.empty() && skipped_.count == 0)
      throw Error(options_.root.string() + ": no KITTI raw drive with image_02/data found");
  }

  // Calibration per date, read once; a broken one fails (or skips) every sample of that date.
  std::map<std::string, long long> calib_of_date;  // -1 = unusable
  std::map<std::string, std::string> calib_error;  // date -> why unusable
  for (size_t k = 0; k < candidates.size(); ++k) {
    Item it = candidates[k];
    const std::string& where = origin[k];
    const std::string date = fs::path(it.drive).parent_path().string();
    if (date.empty()) {
      bad(skip, skipped_, where + ": drive '" + it.drive + "' is not '<date>/<drive>'");
      continue;
    }
    auto c = calib_of_date.find(date);
    if (c == calib_of_date.end()) {
      long long idx = -1;
      try {
        calibs_.push_back(read_calib_cam_to_cam(options_.root / date / "calib_cam_to_cam.txt"));
        idx = static_cast<long long>(calibs_.size() - 1);
      } catch (const Error& e) {
        if (!skip) throw;
        calib_error[date] = e.what();
      }
      c = calib_of_date.emplace(date, idx).first;
    }
    if (c->second < 0) {  // counted per sample, with the calibration's own error
      skipped_.add(where + ": " + it.drive + " frame " + std::to_string(it.frame) +
                   ": no usable calibration: " + calib_error[date]);
      continue;
    }
    it.calib = size_t(c->second);
    // Every file the sample needs must exist.
    const std::string what = where + ": " + it.drive + " frame " + std::to_string(it.frame);
    const std::string needs = " (a sample needs frames t" + std::to_string(lo) + "..t+" + std::to_string(hi) +
                              (options_.stereo ? " and the other camera's t)" : ")");
    std::string missing;
    for (int o : options_.source_offsets)
      if (missing.empty() && it.frame + o < 0)
        missing = what + ": frame " + std::to_string(it.frame + o) + " does not exist, file not found" + needs;
    std::vector<fs::path> need = {image_path(it.drive, it.frame, it.right)};
    for (int o : options_.source_offsets)
      if (it.frame + o >= 0) need.push_back(image_path(it.drive, it.frame + o, it.right));
    if (options_.stereo) need.push_back(image_path(it.drive, it.frame, !it.right));
    for (const fs::path& p : need)
      if (missing.empty() && !is_file(p)) missing = what + ": file not found: " + p.string() + needs;
    if (!missing.empty()) {
      bad(skip, skipped_, missing);
      continue;
    }
    items_.push_back(it);
  }
}

std::string KittiRawDataset::sample_id(size_t index) const {
  check_index(index);
  const Item& it = items_[index];
  return it.drive + " " + std::to_string(it.frame) + (it.right ? " r" : " l");
}

Sample KittiRawDataset::load(size_t index, bool swap) const {
  check_index(index);
  if (swap && !options_.stereo) throw Error(name() + ": swap_stereo without stereo images");
  const Item& it = items_[index];
  const CamToCamCalib& calib = calibs_[it.calib];
  const bool right = it.right != swap;
  Sample s;
  s.id = sample_id(index);
  s.swapped = swap;
  const fs::path target_file = image_path(it.drive, it.frame, right);
  s.target = read_image_rgb(target_file);
  const int cam = right ? 3 : 2;
  const auto S = calib.S_rect(cam);
  if (s.target.width != S[0] || s.target.height != S[1])
    throw Error(target_file.string() + ": image is " + size_str(s.target.width, s.target.height) + " but " +
                calib.raw.file.string() + " gives S_rect_0" + std::to_string(cam) + " = " + size_str(S[0], S[1]));
  s.source_offsets = options_.source_offsets;
  for (int o : options_.source_offsets) {
    const fs::path f = image_path(it.drive, it.frame + o, right);
    s.sources.push_back(read_image_rgb(f));
    require_same_size(s.sources.back(), s.target, f, "the target " + target_file.string());
  }
  if (options_.stereo) {
    const fs::path f = image_path(it.drive, it.frame, !right);
    s.stereo = read_image_rgb(f);
    require_same_size(*s.stereo, s.target, f, "the target " + target_file.string());
    s.baseline = calib.stereo_baseline();
  }
  s.intrinsics = calib.intrinsics(cam);
  s.stereo_side = right ? -1 : +1;
  if (options_.load_depth_gt) {
    const fs::path d = kitti_raw_depth_path(options_.root, it.drive, it.frame, right, KittiRawDepth::velodyne_raw);
    if (is_file(d)) s.gt.depth = read_kitti_scalar_png(d);
  }
  return s;
}

// ================================ KITTI 2015 ================================

const std::vector<std::string>& Kitti2015Dataset::gt_kinds() {
  static const std::vector<std::string> kinds = {"disp_occ_0", "disp_noc_0", "disp_occ_1", "disp_noc_1",
                                                 "flow_occ",   "flow_noc",   "obj_map"};
  return kinds;
}

Kitti2015Dataset::Kitti2015Dataset(Kitti2015Options options) : options_(std::move(options)) {
  require_dir(options_.root, "KITTI 2015");
  require_dir(options_.root / "image_2", "KITTI 2015 image_2");
  const bool skip = options_.skip_bad;
  const auto& kinds = gt_kinds();
  for (const std::string& k : options_.need_gt)
    if (std::find(kinds.begin(), kinds.end(), k) == kinds.end())
      throw Error("Kitti2015Options::need_gt: unknown ground truth '" + k + "'");

  int shared_calib = -1;
  if (!options_.calib_file.empty()) {
    calibs_.push_back(read_calib_cam_to_cam(options_.calib_file));  // a broken shared calib is always an error
    shared_calib = 0;
  }
  const fs::path calib_dir = options_.root / "calib_cam_to_cam";
  const bool per_frame_calib = is_dir(calib_dir);

  for (const fs::path& f : list_dir(options_.root / "image_2", false)) {
    const std::string name = f.filename().string();
    if (name.size() != 13 || name.substr(6) != "_10.png" || !all_digits(name.substr(0, 6))) continue;
    Frame fr;
    fr.id = name.substr(0, 6);
    fr.next = is_file(options_.root / "image_2" / (fr.id + "_11.png"));
    fr.stereo = is_file(options_.root / "image_3" / (fr.id + "_10.png"));
    fr.stereo_next = is_file(options_.root / "image_3" / (fr.id + "_11.png"));
    for (const std::string& k : kinds) fr.gt.push_back(is_file(options_.root / k / (fr.id + "_10.png")));
    std::string missing;
    if (options_.need_next && !fr.next) missing = (options_.root / "image_2" / (fr.id + "_11.png")).string();
    if (missing.empty() && options_.need_stereo && !fr.stereo)
      missing = (options_.root / "image_3" / (fr.id + "_10.png")).string();
    if (missing.empty() && options_.need_stereo && options_.need_next && !fr.stereo_next)
      missing = (options_.root / "image_3" / (fr.id + "_11.png")).string();
    for (const std::string& k : options_.need_gt) {
      if (!missing.empty()) break;
      const size_t ki = size_t(std::find(kinds.begin(), kinds.end(), k) - kinds.begin());
      if (!fr.gt[ki]) missing = (options_.root / k / (fr.id + "_10.png")).string();
    }
    if (!missing.empty()) {
      bad(skip, skipped_, "KITTI 2015 frame " + fr.id + ": file not found: " + missing);
      continue;
    }
    fr.calib = shared_calib;
    if (per_frame_calib && is_file(calib_dir / (fr.id + ".txt"))) {
      try {
        calibs_.push_back(read_calib_cam_to_cam(calib_dir / (fr.id + ".txt")));
        fr.calib = int(calibs_.size() - 1);
      } catch (const Error& e) {
        bad(skip, skipped_, e.what());
        continue;
      }
    }
    frames_.push_back(std::move(fr));
  }
  if (frames_.empty() && skipped_.count == 0)
    throw Error((options_.root / "image_2").string() + ": no NNNNNN_10.png frames found");
}

std::string Kitti2015Dataset::sample_id(size_t index) const {
  check_index(index);
  return frames_[index].id;
}

bool Kitti2015Dataset::has_gt(size_t index, const std::string& kind) const {
  check_index(index);
  const auto& kinds = gt_kinds();
  const auto it = std::find(kinds.begin(), kinds.end(), kind);
  if (it == kinds.end()) throw Error("Kitti2015Dataset: unknown ground truth '" + kind + "'");
  return frames_[index].gt[size_t(it - kinds.begin())];
}

size_t Kitti2015Dataset::count_gt(const std::string& kind) const {
  size_t n = 0;
  for (size_t i = 0; i < frames_.size(); ++i) n += has_gt(i, kind) ? 1 : 0;
  return n;
}

Sample Kitti2015Dataset::load(size_t index, bool swap) const {
  check_index(index);
  const Frame& fr = frames_[index];
  if (swap && !fr.stereo) throw Error(name() + " frame " + fr.id + ": swap_stereo without image_3");
  const std::string cam_dir = swap ? "image_3" : "image_2", other_dir = swap ? "image_2" : "image_3";
  Sample s;
  s.id = fr.id;
  s.swapped = swap;
  const fs::path target_file = options_.root / cam_dir / (fr.id + "_10.png");
  s.target = read_image_rgb(target_file);
  const bool next = swap ? fr.stereo_next : fr.next;
  if (next) {
    const fs::path f = options_.root / cam_dir / (fr.id + "_11.png");
    s.sources.push_back(read_image_rgb(f));
    s.source_offsets.push_back(1);
    require_same_size(s.sources.back(), s.target, f, "the target " + target_file.string());
  }
  if (fr.stereo) {
    const fs::path f = options_.root / other_dir / (fr.id + "_10.png");
    s.stereo = read_image_rgb(f);
    require_same_size(*s.stereo, s.target, f, "the target " + target_file.string());
  }
  s.stereo_side = swap ? -1 : +1;
  if (fr.calib >= 0) {
    const CamToCamCalib& c = calibs_[size_t(fr.calib)];
    const int cam = swap ? 3 : 2;
    const auto S = c.S_rect(cam);
    if (s.target.width != S[0] || s.target.height != S[1])
      throw Error(target_file.string() + ": image is " + size_str(s.target.width, s.target.height) + " but " +
                  c.raw.file.string() + " gives S_rect_0" + std::to_string(cam) + " = " + size_str(S[0], S[1]) +
                  " (a calibration of another recording day?)");
    s.intrinsics = c.intrinsics(cam);
    if (fr.stereo) s.baseline = c.stereo_baseline();
  }
  if (options_.load_gt && !swap) {  // the ground truth is of the left image
    const auto& kinds = gt_kinds();
    auto path = [&](size_t k) { return options_.root / kinds[k] / (fr.id + "_10.png"); };
    auto check = [&](const auto& map, size_t k) {
      if (map.width != s.target.width || map.height != s.target.height)
        throw Error(path(k).string() + ": map is " + size_str(map.width, map.height) + " but the image is " +
                    size_str(s.target.width, s.target.height));
    };
    std::optional<ScalarMap>* disp[4] = {&s.gt.disp_occ_0, &s.gt.disp_noc_0, &s.gt.disp_occ_1, &s.gt.disp_noc_1};
    for (size_t k = 0; k < 4; ++k)
      if (fr.gt[k]) {
        *disp[k] = read_kitti_scalar_png(path(k));
        check(**disp[k], k);
      }
    if (fr.gt[4]) {
      s.gt.flow_occ = read_kitti_flow_png(path(4));
      check(*s.gt.flow_occ, 4);
    }
    if (fr.gt[5]) {
      s.gt.flow_noc = read_kitti_flow_png(path(5));
      check(*s.gt.flow_noc, 5);
    }
    if (fr.gt[6]) {
      s.gt.obj_map = read_obj_map_png(path(6));
      check(*s.gt.obj_map, 6);
    }
  }
  return s;
}

// ================================ Cityscapes ================================

CityscapesCamera read_cityscapes_camera(const fs::path& file) {
  if (!is_file(file)) throw Error(file.string() + ": file not found");
  std::ifstream in(file);
  if (!in) throw Error(file.string() + ": cannot open for reading");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw Error(file.string() + ": malformed JSON: " + printable(e.what()));
  }
  auto num = [&](const char* group, const char* key) {
    if (!j.is_object() || !j.contains(group) || !j[group].is_object() || !j[group].contains(key) ||
        !j[group][key].is_number())
      throw Error(file.string() + ": no number '" + group + "." + key + "'");
    return j[group][key].get<double>();
  };
  CityscapesCamera c;
  c.intrinsics = {num("intrinsic", "fx"), num("intrinsic", "fy"), num("intrinsic", "u0"), num("intrinsic", "v0")};
  c.baseline = num("extrinsic", "baseline");
  if (!(c.intrinsics.fx > 0) || !(c.intrinsics.fy > 0)) throw Error(file.string() + ": non-positive focal length");
  if (!(c.baseline > 0)) throw Error(file.string() + ": non-positive baseline");
  return c;
}

fs::path CityscapesDataset::frame_path(const Item& it, long long frame, bool right) const {
  const std::string kind = right ? "rightImg8bit" : "leftImg8bit";
  return options_.root / (kind + "_sequence") / options_.split / it.city /
         (it.city + "_" + it.seq + "_" + pad(frame, it.width) + "_" + kind + ".png");
}

CityscapesDataset::CityscapesDataset(CityscapesOptions options) : options_(std::move(options)) {
  const fs::path left_root = options_.root / "leftImg8bit_sequence" / options_.split;
  require_dir(left_root, "Cityscapes leftImg8bit_sequence/" + options_.split);
  if (!(options_.crop_bottom >= 0.0 && options_.crop_bottom < 1.0))
    throw Error("CityscapesOptions::crop_bottom " + std::to_string(options_.crop_bottom) + " not in [0, 1)");
  const auto [lo, hi] = offset_span(options_.source_offsets);
  const bool skip = options_.skip_bad;
  const std::string suffix = "_leftImg8bit.png";
  std::map<std::string, size_t> camera_index;  // json path -> cameras_ index

  for (const fs::path& city_dir : list_dir(left_root, true)) {
    const std::string city = city_dir.filename().string();
    // seq -> frames (and the digit count used in the names)
    std::map<std::string, std::pair<std::set<long long>, int>> seqs;
    for (const fs::path& f : list_dir(city_dir, false)) {
      const std::string n = f.filename().string();
      if (n.size() <= suffix.size() || n.compare(n.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
      const std::string stem = n.substr(0, n.size() - suffix.size());  // <city>_<seq>_<frame>
      const size_t b = stem.rfind('_');
      const size_t a = b == std::string::npos || b == 0 ? std::string::npos : stem.rfind('_', b - 1);
      if (a == std::string::npos || stem.substr(0, a) != city || !all_digits(stem.substr(b + 1)) ||
          !all_digits(stem.substr(a + 1, b - a - 1))) {
        bad(skip, skipped_, f.string() + ": not named <city>_<seq>_<frame>_leftImg8bit.png");
        continue;
      }
      long long frame = 0;
      text::parse_int64(stem.substr(b + 1), frame);
      auto& s = seqs[stem.substr(a + 1, b - a - 1)];
      s.first.insert(frame);
      s.second = int(stem.size() - b - 1);
    }
    const fs::path cam_dir = options_.root / "camera" / options_.split / city;
    for (const auto& [seq, frames_w] : seqs) {
      const auto& frames = frames_w.first;
      const long long need = hi - lo + 1;
      if (static_cast<long long>(frames.size()) < need) {
        bad(skip, skipped_,
            (city_dir / (city + "_" + seq)).string() + "_*: sequence too short: " + std::to_string(frames.size()) +
                " frames, a sample needs " + std::to_string(need));
        continue;
      }
      // Camera files of this sequence (Cityscapes ships one per annotated frame).
      std::map<long long, fs::path> cams;
      if (is_dir(cam_dir))
        for (const fs::path& f : list_dir(cam_dir, false)) {
          const std::string n = f.filename().string();
          const std::string pre = city + "_" + seq + "_", suf = "_camera.json";
          if (n.size() > pre.size() + suf.size() && n.compare(0, pre.size(), pre) == 0 &&
              n.compare(n.size() - suf.size(), suf.size(), suf) == 0) {
            long long fno = 0;
            if (text::parse_int64(n.substr(pre.size(), n.size() - pre.size() - suf.size()), fno)) cams[fno] = f;
          }
        }
      if (cams.empty()) {
        bad(skip, skipped_,
            (cam_dir / (city + "_" + seq + "_*_camera.json")).string() + ": no camera file for the sequence");
        continue;
      }
      for (long long t : frames) {
        bool ok = true;
        for (int o : options_.source_offsets) ok = ok && frames.count(t + o);
        if (!ok) continue;
        Item it;
        it.city = city;
        it.seq = seq;
        it.frame = t;
        it.width = frames_w.second;
        // The exact frame's camera, else the nearest in the sequence.
        auto c = cams.lower_bound(t);  // first camera frame >= t
        if (c == cams.end()) {
          c = std::prev(c);
        } else if (c->first != t && c != cams.begin()) {
          const auto p = std::prev(c);
          if (t - p->first <= c->first - t) c = p;
        }
        const std::string key = c->second.string();
        auto ci = camera_index.find(key);
        if (ci == camera_index.end()) {
          try {
            cameras_.push_back(read_cityscapes_camera(c->second));
            ci = camera_index.emplace(key, cameras_.size() - 1).first;
          } catch (const Error& e) {
            if (!skip) throw;
            skipped_.add(e.what());
            ci = camera_index.emplace(key, size_t(-1)).first;
          }
        }
        if (ci->second == size_t(-1)) {
          skipped_.add(frame_path(it, t, false).string() + ": unusable camera file " + key);
          continue;
        }
        it.camera = ci->second;
        if (options_.stereo && !is_file(frame_path(it, t, true))) {
          bad(skip, skipped_, frame_path(it, t, true).string() + ": file not found (the stereo image of " +
                                  frame_path(it, t, false).filename().string() + ")");
          continue;
        }
        items_.push_back(it);
      }
    }
  }
  if (items_.empty() && skipped_.count == 0) throw Error(left_root.string() + ": no Cityscapes sequence frames found");
}

std::string CityscapesDataset::sample_id(size_t index) const {
  check_index(index);
  const Item& it = items_[index];
  return it.city + "_" + it.seq + "_" + pad(it.frame, it.width);
}

Sample CityscapesDataset::load(size_t index, bool swap) const {
  check_index(index);
  if (swap && !options_.stereo) throw Error(name() + ": swap_stereo without stereo images");
  const Item& it = items_[index];
  const bool right = swap;
  Sample s;
  s.id = sample_id(index);
  s.swapped = swap;
  const fs::path target_file = frame_path(it, it.frame, right);
  s.target = read_image_rgb(target_file);
  s.source_offsets = options_.source_offsets;
  for (int o : options_.source_offsets) {
    const fs::path f = frame_path(it, it.frame + o, right);
    s.sources.push_back(read_image_rgb(f));
    require_same_size(s.sources.back(), s.target, f, "the target " + target_file.string());
  }
  if (options_.stereo) {
    const fs::path f = frame_path(it, it.frame, !right);
    s.stereo = read_image_rgb(f);
    require_same_size(*s.stereo, s.target, f, "the target " + target_file.string());
  }
  const CityscapesCamera& cam = cameras_[it.camera];
  s.intrinsics = cam.intrinsics;  // Cityscapes gives one rectified camera for both views
  s.baseline = options_.stereo ? cam.baseline : 0.0;
  s.stereo_side = right ? -1 : +1;
  if (options_.crop_bottom > 0) {
    const int rows = std::max(1, int(std::lround(double(s.target.height) * (1.0 - options_.crop_bottom))));
    s.target = crop_rows(s.target, rows);
    for (ImageRGB& src : s.sources) src = crop_rows(src, rows);
    if (s.stereo) s.stereo = crop_rows(*s.stereo, rows);
  }
  return s;
}

// ================================ Image folder ================================

ImageFolderDataset::ImageFolderDataset(ImageFolderOptions options) : options_(std::move(options)) {
  require_dir(options_.dir, "image");
  std::set<std::string> exts;
  for (const std::string& e : options_.extensions) exts.insert(lower(e));
  for (const fs::path& f : list_dir(options_.dir, false))
    if (exts.count(lower(f.extension().string()))) files_.push_back(f);
  if (files_.empty()) throw Error(options_.dir.string() + ": no images found");
  const auto [lo, hi] = offset_span(options_.source_offsets);
  const long long need = hi - lo + 1;
  if (static_cast<long long>(files_.size()) < need) {
    bad(options_.skip_bad, skipped_,
        options_.dir.string() + ": sequence too short: " + std::to_string(files_.size()) + " images, a sample needs " +
            std::to_string(need));
    return;
  }
  for (long long i = -lo; i + hi < static_cast<long long>(files_.size()); ++i) targets_.push_back(size_t(i));
  const fs::path& first = files_.front();
  if (lower(first.extension().string()) == ".png") {
    size_ = read_png_size(first);
  } else {
    const ImageRGB img = read_image_rgb(first);
    size_ = {img.width, img.height};
  }
}

std::string ImageFolderDataset::sample_id(size_t index) const {
  check_index(index);
  return files_[targets_[index]].filename().string();
}

Sample ImageFolderDataset::load(size_t index, bool swap) const {
  check_index(index);
  if (swap) throw Error(name() + ": swap_stereo: an image folder has no stereo images");
  const size_t t = targets_[index];
  auto read = [&](size_t k) {
    ImageRGB img = read_image_rgb(files_[k]);
    if (img.width != size_[0] || img.height != size_[1])
      throw Error(files_[k].string() + ": image is " + size_str(img.width, img.height) + " but " +
                  files_.front().filename().string() + " (the folder's first) is " + size_str(size_[0], size_[1]) +
                  ": one set of intrinsics needs one image size");
    return img;
  };
  Sample s;
  s.id = sample_id(index);
  s.target = read(t);
  s.source_offsets = options_.source_offsets;
  for (int o : options_.source_offsets) s.sources.push_back(read(size_t(static_cast<long long>(t) + o)));
  s.intrinsics = options_.intrinsics;
  return s;
}

}  // namespace epc::data
