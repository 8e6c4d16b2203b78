// fuzz_seeds OUT SHARED_DATA REPO: writes OUT/<target>/* for the inputs neither epc-synth nor the
// samples of shared/data provide: small crops of the samples (a whole 1242x375 PNG decodes a
// hundred times slower than a 64x48 one), JPEGs, checkpoints, model JSON, config chains, pose
// predictions with summary.json, split files of both formats. Run by scripts/fuzz.sh; the
// corpus is made at fuzz time, never stored in the repository.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/kitti_io.hpp"
#include "data/velodyne.hpp"
#include "fuzz_util.hpp"
#include "nets/model.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace epc;

void put(const fs::path& file, const std::string& bytes) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
}

std::string slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <class T>
std::vector<T> crop(const std::vector<T>& v, int width, int channels, int x0, int y0, int w, int h) {
  std::vector<T> out;
  for (int y = y0; y < y0 + h; ++y)
    for (int x = x0; x < x0 + w; ++x)
      for (int c = 0; c < channels; ++c) out.push_back(v[(size_t(y) * size_t(width) + size_t(x)) * size_t(channels) + size_t(c)]);
  return out;
}

// A safetensors file of F32 tensors, written here from the format's definition (the writer of
// the engine is not part of the fuzz build).
std::string safetensors(const std::vector<std::pair<std::string, std::vector<int64_t>>>& tensors,
                        const std::map<std::string, std::string>& metadata) {
  json header = json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::string data;
  for (const auto& [name, shape] : tensors) {
    int64_t n = 1;
    for (int64_t d : shape) n *= d;
    header[name] = {{"dtype", "F32"}, {"shape", shape}, {"data_offsets", {data.size(), data.size() + size_t(n) * 4}}};
    for (int64_t i = 0; i < n; ++i) {
      const float v = 0.25f * float(i) - 1.0f;
      data.append(reinterpret_cast<const char*>(&v), 4);
    }
  }
  std::string text = header.dump();
  while ((8 + text.size()) % 8 != 0) text += ' ';
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[size_t(i)] = char((uint64_t(text.size()) >> (8 * i)) & 0xFF);
  return out + text + data;
}

std::string sep() { return std::string(fuzz::kPartSeparator); }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: fuzz_seeds OUT SHARED_DATA REPO\n");
    return 2;
  }
  const fs::path out = argv[1], shared = argv[2], repo = argv[3];
  try {
    for (const char* t : {"png_image", "jpeg_image", "kitti_scalar_png", "obj_map_png", "kitti_flow_png", "velodyne_bin"})
      fs::create_directories(out / t);
    // Crops of the real samples, in each PNG layout the readers take.
    const fs::path raw = shared / "kitti_raw_tiny/2011_09_26/2011_09_26_drive_0023_sync";
    const fs::path k15 = shared / "kitti2015_tiny/training";
    const data::ImageRGB img = data::read_png_rgb(raw / "image_02/data/0000000000.png");
    for (int k = 0; k < 2; ++k) {
      data::ImageRGB c{48, 32, crop(img.rgb, img.width, 3, 300 + 400 * k, 150, 48, 32)};
      const std::string stem = "crop" + std::to_string(k);
      data::write_png_rgb(out / "png_image" / (stem + ".png"), c);
      data::write_jpeg_rgb(out / "jpeg_image" / (stem + ".jpg"), c, 90);
      data::write_jpeg_rgb(out / "jpeg_image" / (stem + "_q30.jpg"), c, 30);
    }
    const auto scalar = [&](const fs::path& src, const std::string& name) {
      const data::ScalarMap m = data::read_kitti_scalar_png(src);
      data::write_kitti_scalar_png(out / "kitti_scalar_png" / name,
                                   {40, 24, crop(m.values, m.width, 1, 500, 200, 40, 24)});
    };
    scalar(k15 / "disp_occ_0/000001_10.png", "disp_crop.png");
    scalar(raw / "proj_depth/velodyne_raw/image_02/0000000000.png", "depth_crop.png");
    const data::LabelMap obj = data::read_obj_map_png(k15 / "obj_map/000001_10.png");
    data::write_obj_map_png(out / "obj_map_png/obj_crop.png", {40, 24, crop(obj.labels, obj.width, 1, 500, 200, 40, 24)});
    data::LabelMap wide{8, 4, std::vector<uint16_t>(32, 300)};  // 16-bit ids
    data::write_obj_map_png(out / "obj_map_png/obj_16bit.png", wide);
    data::FlowMap flow{8, 6, std::vector<float>(48, 1.5f), std::vector<float>(48, -0.25f), std::vector<uint8_t>(48, 1)};
    flow.valid[5] = 0;
    data::write_kitti_flow_png(out / "kitti_flow_png/flow_small.png", flow);

    // Velodyne: the first points of the sample scan.
    auto points = data::read_velodyne_bin(shared / "kitti_velodyne_sample/velodyne/0000000001.bin");
    points.resize(64);
    data::write_velodyne_bin(out / "velodyne_bin/scan64.bin", points);

    // Checkpoints and the model JSON.
    nets::ModelConfig model;
    model.height = 128;
    model.width = 256;
    const std::string model_json = nets::to_json(model).dump();
    put(out / "model_json/model.json", model_json);
    put(out / "model_json/model_default.json", nets::to_json(nets::ModelConfig{}).dump(2));
    put(out / "safetensors/checkpoint.safetensors",
        safetensors({{"depth.conv1.weight", {2, 3, 1, 1}}, {"depth.conv1.bias", {2}}, {"adam.geometry.m.x", {1, 4}}},
                    {{nets::kModelMetadataKey, model_json}, {"adam.geometry.step", "12"}}));
    put(out / "safetensors/empty.safetensors", safetensors({}, {}));

    // Configs: the repository's (their `base: tiny.yaml` pointed at the part after them), a
    // three-file chain, anchors and merge keys.
    const std::string tiny = slurp(repo / "configs/tiny.yaml");
    for (const auto& e : fs::directory_iterator(repo / "configs")) {
      if (e.path().extension() != ".yaml") continue;
      std::string text = slurp(e.path());
      const size_t at = text.find("base: tiny.yaml");
      if (at != std::string::npos) text.replace(at, 15, "base: b.yaml"), text += sep() + tiny;
      put(out / "yaml_config" / e.path().filename(), text);
    }
    put(out / "yaml_config/chain3.yaml", "base: b.yaml\nname: a\nstages:\n  flow:\n    lr: 0.001\n" + sep() +
                                             "base: c.yaml\nseed: 7\nloss:\n  vs: null\n" + sep() + tiny);
    put(out / "yaml_config/anchors.yaml",
        "stage: &s {steps: 10, lr: 0.002, batch: 2}\nname: 'quoted'\nstages:\n  depth_motion:\n    <<: *s\n"
        "    steps: 5\n  flow: *s\ndata:\n  val_drives: [a/b_sync, \"c/d_sync\"]\n  split: |\n    block\n");

    // Pose predictions: the ground truth's own 12 poses, and 5 of them named by summary.json.
    std::vector<Eigen::Isometry3d> poses;
    for (int i = 0; i < 12; ++i) {
      Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
      p.translation() = Eigen::Vector3d(0.01 * i, 0, 0.8 * i);
      poses.push_back(p);
    }
    const fs::path tmp = out / "eval_pose.tmp";
    data::write_kitti_poses(tmp, poses);
    const std::string all = slurp(tmp);
    put(out / "eval_pose/all12.txt", all);
    data::write_kitti_poses(tmp, {poses.begin() + 3, poses.begin() + 8});
    json summary = {{"frames", json::array()}};
    for (int f = 3; f < 8; ++f) {
      char key[64];
      std::snprintf(key, sizeof key, "2011_09_26_drive_0023_sync_%010d", f);
      summary["frames"].push_back({{"key", key}});
    }
    put(out / "eval_pose/part5.txt", slurp(tmp) + sep() + summary.dump(1));
    fs::remove(tmp);

    // Split files: both line formats and a comment.
    put(out / "split_file/mixed.txt",
        "# comment\n2011_09_26/2011_09_26_drive_0023_sync 3 l\n2011_09_26/2011_09_26_drive_0023_sync 4 r\n"
        "2011_09_26/2011_09_26_drive_0023_sync/image_02/data/0000000001.png "
        "2011_09_26/2011_09_26_drive_0023_sync/image_03/data/0000000001.png\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
