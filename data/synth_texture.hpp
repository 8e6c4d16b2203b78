#pragma once
// Procedural textures of epc-synth (internal). Every colour is a pure function of the surface
// point in its owner's frame (plus the sample footprint, used to band-limit the patterns), so a
// point keeps its colour as it moves: brightness constancy holds up to that band limit.
#include <cstdint>

#include "data/synth.hpp"

namespace epc::data::synth {

struct SurfaceSample {
  Material material = Material::Ground;
  uint32_t seed = 0;
  int axis = 1;      // face normal axis in the owner's frame (0 x, 1 y, 2 z)
  int sign = -1;     // face normal direction along that axis (+1 / -1)
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // point in the owner's frame
  // The box, in the owner's frame (unused for the ground).
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
};

// Albedo (0..1 per channel). fp: footprint of one colour sample on the surface, metres.
Eigen::Vector3d surface_albedo(const Scene& scene, const SurfaceSample& s, double fp);
// Lambert shading with a sky term; n: unit normal in world orientation.
Eigen::Vector3d shade(const Scene& scene, const Eigen::Vector3d& albedo, const Eigen::Vector3d& n);
// Sky colour of a unit world direction; angular_fp: sample footprint in radians.
Eigen::Vector3d sky_colour(const Scene& scene, const Eigen::Vector3d& dir, double angular_fp);

}  // namespace epc::data::synth
