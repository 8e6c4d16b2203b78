// epc-synth: writes procedural KITTI-like stereo sequences with exact ground truth in the KITTI
// raw and KITTI 2015 layouts (docs/synth.md). The same arguments give byte-identical files,
// whatever --threads is.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <iostream>
#include <thread>

#include "data/kitti_io.hpp"
#include "data/synth.hpp"

int main(int argc, char** argv) {
  using epc::data::synth::GeneratorOptions;
  GeneratorOptions o;
  o.threads = int(std::max(1u, std::thread::hardware_concurrency()));
  std::string out;
  bool static_ahead = false;
  int png_level = 1;
  bool no_sky_flow = false;

  CLI::App app{
      "epc-synth: procedural KITTI-like street scenes (stereo, 10 fps) with exact depth, disparity, optical flow,\n"
      "occlusion and moving-object ground truth, written as KITTI raw drives (<out>/<date>/<date>_drive_XXXX_sync/)\n"
      "and KITTI 2015 training pairs (<out>/kitti2015/training/). See docs/synth.md."};
  app.add_option("--out", out, "output directory")->required();
  app.add_option("--width", o.width, "image width (px); intrinsics are KITTI's scaled by width/1242")->capture_default_str();
  app.add_option("--height", o.height, "image height (px); fy, cy scaled by height/375")->capture_default_str();
  app.add_option("--sequences", o.sequences, "KITTI raw drives to write")->capture_default_str();
  app.add_option("--frames", o.frames, "frames per drive")->capture_default_str();
  app.add_option("--kitti2015-pairs", o.kitti2015_pairs, "KITTI 2015 training pairs (_10/_11) to write")->capture_default_str();
  app.add_option("--objects", o.objects, "moving cars per drive / pair (besides the Fig.-4 car)")->capture_default_str();
  app.add_option("--crossing", o.crossing,
                 "cars crossing the street at junctions with side streets, per drive / pair (besides --objects)")
      ->capture_default_str();
  app.add_option("--parked", o.parked_per_100m, "parked cars per 100 m of kerb, each side")->capture_default_str();
  app.add_option("--static-ahead-prob", o.static_ahead_prob,
                 "probability that a drive / pair has the Fig.-4 car (ahead in the ego lane at the ego speed)")
      ->capture_default_str();
  app.add_flag("--static-ahead", static_ahead, "the Fig.-4 car in every drive and pair (= --static-ahead-prob 1)");
  app.add_option("--speed-min", o.ego_speed_min, "slowest ego speed, m/s")->capture_default_str();
  app.add_option("--speed-max", o.ego_speed_max, "fastest ego speed, m/s")->capture_default_str();
  app.add_option("--ss", o.supersample,
                 "anti-aliasing: ss x ss colour samples in pixels with a geometric edge (elsewhere one sample, textures "
                 "band-limited to the pixel)")
      ->capture_default_str();
  bool full_ss = false;
  app.add_flag("--full-ss", full_ss, "ss x ss samples in every pixel (reference quality check; about 4x slower)");
  app.add_option("--threads", o.threads, "worker threads (default: all cores); output does not depend on it")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "random seed; the same arguments give byte-identical files")->capture_default_str();
  app.add_option("--date", o.date, "recording 'date' of the raw drives (folder name)")->capture_default_str();
  app.add_flag("--raw-motion-gt", o.raw_motion_gt,
               "also write flow_occ, flow_noc, obj_map, disp_occ_1 (t -> t+1) per raw frame under <drive>/synth_gt/");
  app.add_flag("--no-sky-flow", no_sky_flow,
               "mark sky pixels invalid in flow_occ / flow_noc (as real KITTI has no ground truth there); by default "
               "their exact flow (a point at infinity: rotation only) is valid");
  app.add_option("--png-level", png_level, "zlib level of the PNGs (0..9; 1 is fastest, files ~12 % larger than at 6)")
      ->capture_default_str();
  app.add_flag("-v,--verbose", o.verbose, "progress on stderr");
  CLI11_PARSE(app, argc, argv);

  o.out = out;
#if defined(__GLIBC__)
  // Every frame allocates and frees a few MB of buffers; keep them in the heap instead of
  // mmap/munmap round trips (page faults were about 10 % of the run time).
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
#endif
  if (static_ahead) o.static_ahead_prob = 1.0;
  o.sky_flow = !no_sky_flow;
  o.adaptive = !full_ss;
  try {
    epc::data::set_png_compression_level(png_level);
    const auto r = epc::data::synth::generate(o);
    std::printf("epc-synth: %ld raw frames (%d drives x %d), %ld KITTI 2015 pairs in %.1f s (%.1f stereo frames/s, %d threads) -> %s\n",
                r.raw_frames, o.sequences, o.frames, r.kitti2015_pairs, r.seconds,
                r.seconds > 0 ? double(r.raw_frames + 2 * r.kitti2015_pairs) / r.seconds : 0.0, o.threads, out.c_str());
  } catch (const std::exception& e) {
    std::cerr << "epc-synth: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
