#pragma once
// What a scene models. The force and integration loops are compiled once per combination
// (templates dispatched once per step), so a switched-off feature costs no branch per contact.
namespace pulvis::dem {

struct SceneFeatures {
  bool moments = false;           ///< bond bending/twisting moments (BondOptions::moments)
  bool friction = false;          ///< tan φ > 0: tangential springs in contacts
  bool damping = false;           ///< Cundall local damping λ > 0 or viscous restitution e < 1
  bool cell_deformation = false;  ///< periodic cell with L != 0 (mean-flow jumps, flips)
  bool planes = false;            ///< rigid planes present
};

}  // namespace pulvis::dem
