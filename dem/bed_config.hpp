#pragma once
// The bed scene's TOML (issue 7): the only place the bed is read from a config file. See
// data/beds/shear_servo_small.toml for every key.
#include "common/toml_util.hpp"
#include "dem/bed.hpp"

namespace pulvis::dem {

/// Tables: [material] | material_file, [bond], [agglomerates], [feed], [bed], [loading], [run]
/// (and [study], read by the program, ignored here). pulvis::InputError on bad input.
BedSpec read_bed_config(const pulvis::TomlDoc& doc);

}  // namespace pulvis::dem
