// epc-infer: depth, disparity, optical flow, camera trajectory, moving-object masks and 3-D
// motion maps from a trained EPC checkpoint, for an image, an image folder, a video, a KITTI
// raw recording or KITTI 2015 (docs/infer.md). Headless; any Vulkan device or lavapipe.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <iostream>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <optional>
#include <regex>
#include <string>

#include "engine/context.hpp"
#include "infer/inputs.hpp"
#include "infer/pipeline.hpp"

namespace {

// "832x256" -> (832, 256); Error on anything else.
std::pair<int, int> parse_size(const std::string& s) {
  std::smatch m;
  if (!std::regex_match(s, m, std::regex(R"((\d{1,5})[xX](\d{1,5}))")))
    throw epc::Error("--size '" + s + "': expected WIDTHxHEIGHT, e.g. 832x256");
  return {std::stoi(m[1]), std::stoi(m[2])};
}

void print_devices() {
  const auto devices = epc::Context::list_devices();
  std::printf("Vulkan devices:\n");
  for (const auto& d : devices) std::printf("  [%u] %s (%s)\n", d.index, d.name.c_str(), d.type_name().c_str());
  if (devices.empty()) std::printf("  (none: install a Vulkan driver, e.g. mesa-vulkan-drivers for lavapipe)\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string checkpoint, input, out, type = "auto", size, calib, split;
  std::optional<uint32_t> device;
  std::optional<double> fx, fy, cx, cy, baseline;
  epc::infer::PipelineOptions po;
  int frame_step = 1, max_frames = 0;
  bool list_devices = false, quiet = false;

  CLI::App app{
      "epc-infer: per-frame depth, disparity, optical flow, camera poses, moving-object masks and 3-D motion from an\n"
      "EPC checkpoint. Outputs go to OUT/<kind>/<key>.png, OUT/poses.txt and OUT/summary.json (docs/infer.md)."};
  app.add_option("--checkpoint,-c", checkpoint, "checkpoint written by epc-train (.safetensors)");
  app.add_option("--input,-i", input,
                 "an image (.png/.jpg), an image folder, a video file, a KITTI raw folder (root, date or drive "
                 "folder) or a KITTI 2015 folder (with image_2/ or training/image_2/)");
  app.add_option("--out,-o", out, "output folder");
  app.add_option("--type", type, "input kind: auto, image, folder, video, kitti-raw, kitti2015")->capture_default_str();
  app.add_option("--size", size, "inference size WIDTHxHEIGHT, multiples of 64 (default: the checkpoint's training size)");
  app.add_option("--batch", po.batch, "frames per graph replay")->capture_default_str();
  app.add_option("--device", device, "Vulkan device index (--list-devices; default: the best device, or EPC_DEVICE)");
  app.add_flag("--list-devices", list_devices, "print the Vulkan devices and exit");
  app.add_option("--fx", fx, "focal length x in pixels of the input images (overrides calibration / default camera)");
  app.add_option("--fy", fy, "focal length y (pixels)");
  app.add_option("--cx", cx, "principal point x (pixels; pixel centres at integers)");
  app.add_option("--cy", cy, "principal point y (pixels)");
  app.add_option("--baseline", baseline, "stereo baseline in metres for disparity (default: calibration, else 0.54)");
  app.add_option("--calib", calib,
                 "calib_cam_to_cam.txt whose camera 2 serves frames without their own calibration (scaled to the "
                 "image size)");
  app.add_option("--split", split, "KITTI raw: only the frames of this split file (monodepth2 or 'left right' lines)");
  app.add_option("--frame-step", frame_step, "video: every k-th frame")->capture_default_str();
  app.add_option("--max-frames", max_frames, "at most this many output frames (0 = all)")->capture_default_str();
  app.add_flag("--ply", po.outputs.ply, "also write a coloured point cloud OUT/cloud/<key>.ply per frame");
  app.add_flag("--depth-only", po.depth_only, "only depth, depth_color, disp (and clouds): no flow or motion network");
  app.add_option("--motion-range", po.outputs.motion_range, "metres of 3-D motion drawn at full colour in motion3d/")
      ->capture_default_str();
  app.add_option("--writers", po.writers, "threads that encode the output files")->capture_default_str();
  app.add_option("--png-level", po.png_level, "zlib level of the PNGs, 0..9 (values do not depend on it)")
      ->capture_default_str();
  app.add_flag("-q,--quiet", quiet, "no progress output");
  app.add_flag("--profile", po.profile, "time every dispatch and print the per-op tables of the last replay of each graph");
  CLI11_PARSE(app, argc, argv);

#if defined(__GLIBC__)
  // Every frame allocates and frees tens of MB of maps and PNG rows; keep them in the heap
  // instead of mmap/munmap round trips (page faults), as epc-synth does.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
#endif
  try {
    if (list_devices) {
      print_devices();
      return 0;
    }
    if (checkpoint.empty() || input.empty() || out.empty())
      throw epc::Error("--checkpoint, --input and --out are required (see --help)");
    if (po.png_level < 0 || po.png_level > 9) throw epc::Error("--png-level must be 0..9");
    if (!(po.outputs.motion_range > 0)) throw epc::Error("--motion-range must be positive");
    if (size.size()) std::tie(po.width, po.height) = parse_size(size);
    po.out = out;
    po.progress = !quiet;
    po.camera = {fx, fy, cx, cy, baseline};

    epc::infer::InputOptions io;
    io.path = input;
    io.kind = epc::infer::parse_input_kind(type);
    io.calib_file = calib;
    io.split_file = split;
    io.frame_step = frame_step;
    io.max_frames = max_frames;
    const epc::infer::Inputs inputs = epc::infer::open_inputs(io);

    epc::ContextOptions co = epc::ContextOptions::from_env();
    if (device) {
      const auto devices = epc::Context::list_devices();
      if (*device >= devices.size())
        throw epc::Error("--device " + std::to_string(*device) + ": there are " + std::to_string(devices.size()) +
                         " Vulkan devices (--list-devices)");
      co.device = *device;
    }
    epc::Context ctx(co);
    epc::infer::Pipeline pipeline(ctx, checkpoint, po);
    const auto& cfg = pipeline.config();
    if (!quiet)
      std::printf("epc-infer: %zu frames (%s) at %ldx%ld, batch %d, on %s\n", inputs.emitted(),
                  epc::infer::input_kind_name(inputs.kind).c_str(), long(cfg.width), long(cfg.height), po.batch,
                  ctx.summary().c_str());
    const epc::infer::RunSummary s = pipeline.run(inputs);
    if (!quiet)
      std::printf("epc-infer: %zu frames in %.1f s (%.1f ms/frame: depth %.1f, flow+motion %.1f, writing %.1f) -> %s\n",
                  s.frames.size(), s.seconds, s.ms_per_frame, s.depth_ms_per_frame, s.pair_ms_per_frame,
                  s.write_ms_per_frame, out.c_str());
    if (po.profile) std::printf("%s", pipeline.profile_report().c_str());
    // With EPC_VALIDATION=1 a validation message is a failure, as in the tests.
    const auto messages = ctx.take_validation_messages();
    for (const auto& m : messages) std::cerr << "epc-infer: validation: " << m << "\n";
    if (!messages.empty()) return 2;
  } catch (const std::exception& e) {
    std::cerr << "epc-infer: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
