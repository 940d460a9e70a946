// The near-body grid of hv-synth's turbine: a hub block around the nacelle and one block per
// blade, each an O-grid (span or axial index i, around j, off the wall k) that overlaps the hub
// block. The cell types sit where real meshes have them:
//  - boundary layers of prisms over the triangulated part of the surface (each surface quad cut
//    along its (i, j)-(i+1, j+1) diagonal), hexahedra over the part left quadrilateral;
//  - one transition layer over the quad part: a pyramid on each boundary-layer quad, closed by
//    tetrahedra around a centre point, so that the layer above sees triangles only;
//  - tetrahedra outside: each outer hexahedron cut into the six Kuhn tetrahedra, whose face
//    diagonals all run from a face's lowest (i, j, k) corner to its highest, so neighbouring
//    cells, prisms and transition cells meet face to face.
// Blocks are built once in the rotor frame; each step rotates them rigidly and blanks the cells
// whose centroids fall inside the (fixed) tower, as overset hole cutting does: points never
// change in count or order, only cells are removed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mesh/hybrid_step.h"
#include "synth/turbine_field.h"

namespace hv {

struct OGridResolution {
  int along = 16;              // points along the span (blade) or the axis (hub)
  int around = 16;             // points around the section (periodic)
  int layers_bl = 3;           // boundary-layer cell layers (prisms or hexahedra)
  int layers_outer = 2;        // tetrahedral layers, the first one holding the transition
  double quad_fraction = 0.2;  // share of the cells along i whose surface stays quadrilateral
};

struct RotorMeshOptions {
  RotorGeometry rotor;
  OGridResolution blade;
  OGridResolution hub;
};

// A block in the rotor frame with what each step needs: cell centroids for blanking.
struct RotorBlock {
  NearBodyBlock block;  // points in the rotor frame, every cell, no arrays
  std::vector<Vec3d> centroids;
};

// Builds the hub block ("hub") and the blade blocks ("blade0", ...) at rotor angle 0.
std::vector<RotorBlock> build_rotor_blocks(const RotorMeshOptions& options);

// The block at `time`: points rotated by the rotor angle, cells inside the tower removed
// (their count added to *blanked), point arrays velocity, vorticity_magnitude and pressure
// sampled from the near-body view of `field`. With `holes`, every cell is kept and (*holes)[c]
// is 1 for those the tower cuts (a format that blanks instead of removing, CGNS's IBLANK).
NearBodyBlock place_rotor_block(const RotorBlock& reference, const TurbineField& field, double time,
                                uint64_t* blanked, std::vector<uint8_t>* holes = nullptr);

// Rotation of the rotor frame by angle about +z.
Vec3d rotate_about_z(const Vec3d& p, double angle);

}  // namespace hv
