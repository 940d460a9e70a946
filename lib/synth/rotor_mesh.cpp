#include "synth/rotor_mesh.h"

#include <cmath>
#include <functional>

#include "core/error.h"
#include "core/parallel.h"
#include "mesh/cell_geometry.h"

namespace hv {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Wall distance of point layer k of nk: geometric growth, so the boundary layer is thin.
double layer_distance(int k, int nk, double shell) {
  constexpr double kGrowth = 1.3;
  return shell * (std::pow(kGrowth, k) - 1) / (std::pow(kGrowth, nk) - 1);
}

using Mapping = std::function<Vec3d(int i, int j, int k)>;

class OGridBuilder {
 public:
  OGridBuilder(const OGridResolution& res, const Mapping& map) : res_(res) {
    ni_ = res.along;
    nj_ = res.around;
    nk_ = res.layers_bl + res.layers_outer;
    HV_CHECK(ni_ >= 2 && nj_ >= 3 && res.layers_bl >= 1 && res.layers_outer >= 1);
    quad_cells_ = static_cast<int>(std::lround(res.quad_fraction * (ni_ - 1)));
    block_.points.resize(static_cast<size_t>(ni_) * nj_ * (nk_ + 1));
    for (int k = 0; k <= nk_; ++k)
      for (int i = 0; i < ni_; ++i)
        for (int j = 0; j < nj_; ++j)
          block_.points[static_cast<size_t>(id(i, j, k))] = map(i, j, k);
  }

  RotorBlock build(const std::string& name) {
    block_.name = name;
    for (int k = 0; k < nk_; ++k)
      for (int i = 0; i + 1 < ni_; ++i)
        for (int j = 0; j < nj_; ++j) add_column_cell(i, j, k);
    RotorBlock out;
    out.block = std::move(block_);
    out.centroids.resize(out.block.cell_count());
    for (uint64_t c = 0; c < out.block.cell_count(); ++c) {
      Vec3d sum;
      const int size = out.block.cell_size(c);
      for (int n = 0; n < size; ++n)
        sum += out.block.points[static_cast<size_t>(out.block.cell_nodes(c)[n])];
      out.centroids[c] = sum / static_cast<double>(size);
    }
    return out;
  }

 private:
  int32_t id(int i, int j, int k) const {
    return static_cast<int32_t>((static_cast<int64_t>(k) * ni_ + i) * nj_ +
                                ((j % nj_) + nj_) % nj_);
  }

  // Adds a cell with positive orientation (the mapping's handedness decides the node order).
  void add(CellType type, std::vector<int32_t> ids) {
    Vec3d nodes[8];
    for (size_t n = 0; n < ids.size(); ++n) nodes[n] = block_.points[static_cast<size_t>(ids[n])];
    if (cell_signed_volume(type, nodes) < 0) flip_cell_orientation(type, ids.data());
    block_.add_cell(static_cast<uint8_t>(type), ids.data(), static_cast<int>(ids.size()));
  }

  // Corner (a, b, c) of the structured cell (i, j, k).
  int32_t corner(int i, int j, int k, int a, int b, int c) const { return id(i + a, j + b, k + c); }

  void add_column_cell(int i, int j, int k) {
    const bool quad = i < quad_cells_;
    auto v = [&](int a, int b, int c) { return corner(i, j, k, a, b, c); };
    if (k < res_.layers_bl) {
      if (quad) {
        add(CellType::hexahedron, {v(0, 0, 0), v(1, 0, 0), v(1, 1, 0), v(0, 1, 0), v(0, 0, 1),
                                   v(1, 0, 1), v(1, 1, 1), v(0, 1, 1)});
      } else {
        // Two prisms on the triangles either side of the (0,0)-(1,1) diagonal.
        add(CellType::wedge,
            {v(0, 0, 0), v(1, 0, 0), v(1, 1, 0), v(0, 0, 1), v(1, 0, 1), v(1, 1, 1)});
        add(CellType::wedge,
            {v(0, 0, 0), v(1, 1, 0), v(0, 1, 0), v(0, 0, 1), v(1, 1, 1), v(0, 1, 1)});
      }
      return;
    }
    if (quad && k == res_.layers_bl) {
      // Transition: a pyramid on the boundary layer's quad, apex at the cell's centre, and two
      // tetrahedra on each other face, cut along the face's lowest-to-highest diagonal.
      Vec3d centre;
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
          for (int c = 0; c < 2; ++c) centre += block_.points[static_cast<size_t>(v(a, b, c))];
      const int32_t apex = static_cast<int32_t>(block_.points.size());
      block_.points.push_back(centre / 8.0);
      add(CellType::pyramid, {v(0, 0, 0), v(1, 0, 0), v(1, 1, 0), v(0, 1, 0), apex});
      auto face = [&](int32_t lo, int32_t p, int32_t hi, int32_t q) {
        add(CellType::tetra, {lo, p, hi, apex});
        add(CellType::tetra, {lo, hi, q, apex});
      };
      face(v(0, 0, 0), v(0, 1, 0), v(0, 1, 1), v(0, 0, 1));  // a = 0
      face(v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1));  // a = 1
      face(v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1));  // b = 0
      face(v(0, 1, 0), v(1, 1, 0), v(1, 1, 1), v(0, 1, 1));  // b = 1
      face(v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1));  // c = 1
      return;
    }
    // Kuhn split: one tetrahedron per path from corner (0,0,0) to (1,1,1) along the axes.
    static constexpr int kPaths[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                         {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    for (const auto& path : kPaths) {
      int step[3] = {0, 0, 0};
      std::vector<int32_t> ids{v(0, 0, 0)};
      for (int s = 0; s < 2; ++s) {
        step[path[s]] = 1;
        ids.push_back(v(step[0], step[1], step[2]));
      }
      ids.push_back(v(1, 1, 1));
      add(CellType::tetra, ids);
    }
  }

  OGridResolution res_;
  int ni_ = 0, nj_ = 0, nk_ = 0, quad_cells_ = 0;
  NearBodyBlock block_;
};

}  // namespace

Vec3d rotate_about_z(const Vec3d& p, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * p.x - s * p.y, s * p.x + c * p.y, p.z};
}

std::vector<RotorBlock> build_rotor_blocks(const RotorMeshOptions& options) {
  const RotorGeometry& g = options.rotor;
  std::vector<RotorBlock> blocks;
  {
    const OGridResolution& res = options.hub;
    const int nk = res.layers_bl + res.layers_outer;
    // The quad (hexahedral) part is the rear of the nacelle: i runs from the back to the front.
    Mapping hub = [&](int i, int j, int k) {
      const double z = g.hub_z_max - (g.hub_z_max - g.hub_z_min) * i / (res.along - 1);
      const double theta = 2 * kPi * j / res.around;
      const double radius = g.hub_radius + layer_distance(k, nk, g.hub_shell);
      return Vec3d(radius * std::cos(theta), radius * std::sin(theta), z);
    };
    blocks.push_back(OGridBuilder(res, hub).build("hub"));
  }
  for (int b = 0; b < g.blade_count; ++b) {
    const OGridResolution& res = options.blade;
    const int nk = res.layers_bl + res.layers_outer;
    const double azimuth = g.blade_azimuth(b, 0.0);
    const Vec3d e_r(std::cos(azimuth), std::sin(azimuth), 0), e_t(-e_r.y, e_r.x, 0);
    Mapping blade = [&, e_r, e_t](int i, int j, int k) {
      const double span = static_cast<double>(i) / (res.along - 1);
      const double radius = g.root_radius + (g.tip_radius - g.root_radius) * span;
      const double chord = g.chord(span), beta = g.twist(span);
      const double d = layer_distance(k, nk, g.blade_shell);
      const double theta = 2 * kPi * j / res.around;
      const double u = (0.5 * chord + d) * std::cos(theta);
      const double v = (0.5 * chord * g.thickness_ratio + d) * std::sin(theta);
      const double tu = u * std::cos(beta) - v * std::sin(beta);
      const double tv = u * std::sin(beta) + v * std::cos(beta);
      return e_r * radius + e_t * tu + Vec3d(0, 0, tv);
    };
    blocks.push_back(OGridBuilder(res, blade).build("blade" + std::to_string(b)));
  }
  return blocks;
}

NearBodyBlock place_rotor_block(const RotorBlock& reference, const TurbineField& field, double time,
                                uint64_t* blanked, std::vector<uint8_t>* holes) {
  const RotorGeometry& g = field.rotor();
  const double angle = g.omega * time;
  const NearBodyBlock& source = reference.block;
  NearBodyBlock block;
  block.name = source.name;
  block.points.resize(source.points.size());
  parallel_for(
      0, static_cast<int64_t>(source.points.size()),
      [&](int64_t p) {
        block.points[static_cast<size_t>(p)] =
            rotate_about_z(source.points[static_cast<size_t>(p)], angle);
      },
      4096);
  // Hole cutting by the tower, a vertical cylinder below the nacelle that stays still.
  uint64_t removed = 0;
  if (holes != nullptr) holes->assign(source.cell_count(), 0);
  block.cell_types.reserve(source.cell_types.size());
  block.connectivity.reserve(source.connectivity.size());
  block.cell_offsets.reserve(source.cell_offsets.size());
  for (uint64_t c = 0; c < source.cell_count(); ++c) {
    const Vec3d centre = rotate_about_z(reference.centroids[c], angle);
    const double dz = centre.z - g.tower_z;
    if (centre.y < -0.5 * g.hub_radius &&
        centre.x * centre.x + dz * dz < g.tower_radius * g.tower_radius) {
      ++removed;
      if (holes == nullptr) continue;
      (*holes)[c] = 1;
    }
    block.add_cell(source.cell_types[c], source.cell_nodes(c), source.cell_size(c));
  }
  if (blanked != nullptr) *blanked += removed;

  DataArray velocity{"velocity", Association::point, 3, {}};
  DataArray vorticity{"vorticity_magnitude", Association::point, 1, {}};
  DataArray pressure{"pressure", Association::point, 1, {}};
  const size_t n = block.points.size();
  velocity.values.resize(3 * n);
  vorticity.values.resize(n);
  pressure.values.resize(n);
  parallel_for(
      0, static_cast<int64_t>(n),
      [&](int64_t p) {
        const FlowSample s = field.sample_near_body(block.points[static_cast<size_t>(p)], time);
        velocity.values[3 * p] = s.velocity.x;
        velocity.values[3 * p + 1] = s.velocity.y;
        velocity.values[3 * p + 2] = s.velocity.z;
        vorticity.values[p] = s.vorticity;
        pressure.values[p] = s.pressure;
      },
      1024);
  block.arrays = {std::move(velocity), std::move(vorticity), std::move(pressure)};
  return block;
}

}  // namespace hv
