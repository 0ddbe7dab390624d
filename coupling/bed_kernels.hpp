#pragma once
// Bed results (dem/bed.hpp) as PBM kernels (issue 7, MODEL.md §2, §3.2): the selection rate S_i
// of each feed class measured in the bed (per second and per unit strain) and the breakage
// function b_ij of its broken-out mass, on the size grid of the feed (top = largest feed size,
// ratio = the bed's class_ratio), with the loading conditions they belong to.
//
// File DIR/bed_kernels.h5 (same conventions as coupling/kernels_file.hpp, written atomically):
//   /  attributes format = "pulvis bed kernels 1", loading, strain_rate_1_s,
//      confining_stress_Pa, specific_energy_J_per_kg, specific_energy_per_strain_J_per_kg,
//      inertial_number, program_version, config (text), seed
//   /grid/upper_um (attribute ratio)
//   /selection/S_per_s, S_per_strain, measured (0/1: a feed class of the bed)
//   /breakage/b [classes x classes], extrapolated (0/1: rows finer than 3 x_res)
//   /comparison/ (only with impact kernels) P_impact, broken_fraction_bed [classes]
#include <Eigen/Dense>
#include <filesystem>
#include <optional>
#include <string>

#include "coupling/kernels_file.hpp"
#include "dem/bed.hpp"
#include "pbm/size_grid.hpp"

namespace pulvis::coupling {

struct BedKernels {
  pbm::SizeGrid grid;
  Eigen::VectorXd S_per_s, S_per_strain;
  Eigen::VectorXi measured;
  Eigen::MatrixXd b;  ///< b(i, j), columns of measured broken classes sum to 1
  Eigen::MatrixXi extrapolated;
  std::string loading;
  double strain_rate_1_s = 0, confining_stress_Pa = 0, specific_energy_J_per_kg = 0,
         specific_energy_per_strain_J_per_kg = 0, inertial_number = 0;
  std::string program_version, config;
  std::uint64_t seed = 0;
  /// With impact kernels: P(x_i, W) of the impact fit at the bed's specific energy W (one
  /// stressing event carrying all of it, MODEL §2) next to the bed's broken fraction.
  Eigen::VectorXd P_impact, broken_fraction_bed;
};

/// Builds the kernels of one bed run. CLASSES: grid classes below the top (sink included).
BedKernels bed_kernels(const dem::BedSpec& spec, const dem::BedResult& result,
                       std::size_t classes = 16);
/// Fills P_impact / broken_fraction_bed from impact-campaign kernels at equal specific energy.
void compare_with_impact(BedKernels& k, const Kernels& impact);

void write_bed_kernels_h5(const std::filesystem::path& file, const BedKernels& k);
/// DIR/bed_kernels.csv for people: one row per class.
void write_bed_kernels_csv(const std::filesystem::path& file, const BedKernels& k);

}  // namespace pulvis::coupling
