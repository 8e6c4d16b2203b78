// `epc-eval pose`: PRED/poses.txt and PRED/summary.json (kPartSeparator between them; without
// it there is no summary.json) against fixed ground truth of 12 poses.
#include <Eigen/Geometry>

#include "data/kitti_io.hpp"
#include "eval/protocols.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  static const fs::path gt = [] {
    std::vector<Eigen::Isometry3d> poses;
    for (int i = 0; i < 12; ++i) {
      Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
      p.translation() = Eigen::Vector3d(0.01 * i, 0, 0.8 * i);
      p.linear() = Eigen::AngleAxisd(0.02 * i, Eigen::Vector3d::UnitY()).toRotationMatrix();
      poses.push_back(p);
    }
    const fs::path f = epc::fuzz::scratch_dir() / "gt_poses.txt";
    epc::data::write_kitti_poses(f, poses);
    return f;
  }();
  const auto parts = epc::fuzz::split_parts(epc::fuzz::as_text(data, size), 2);
  fs::create_directories(epc::fuzz::scratch_dir() / "pred");
  epc::fuzz::write_file("pred/poses.txt", parts[0]);
  if (parts.size() > 1) epc::fuzz::write_file("pred/summary.json", parts[1]);
  else fs::remove(epc::fuzz::scratch_dir() / "pred/summary.json");
  epc::eval::PoseProtocolOptions o;
  o.gt_poses = gt;
  o.pred = epc::fuzz::scratch_dir() / "pred";
  o.snippet_length = 5;
  epc::fuzz::reads_or_rejects([&] { (void)epc::eval::evaluate_pose(o); });
  return 0;
}
