#include "synth/cgns_writer.h"

#include <cgnslib.h>

#include <filesystem>

#include "core/error.h"
#include "import/cgns_elements.h"
#include "import/cgns_library.h"

namespace hv {

namespace {

void check(int rc, const std::string& path, const std::string& what) {
  if (rc != CG_OK) fail(ExitCode::runtime, "{}: cannot write {}: {}", path, what, cg_get_error());
}

std::string step_name(const char* prefix, size_t step) {
  return fmt::format("{}{:05d}", prefix, step);
}

// A [32, steps] character array of node names.
void write_pointers(const std::string& path, const char* name,
                    const std::vector<std::string>& names) {
  std::vector<char> text(32 * names.size(), ' ');
  for (size_t s = 0; s < names.size(); ++s)
    std::copy(names[s].begin(), names[s].end(), text.begin() + static_cast<long>(32 * s));
  const cgsize_t dims[2] = {32, static_cast<cgsize_t>(names.size())};
  check(cg_array_write(name, CGNS_ENUMV(Character), 2, dims, text.data()), path, name);
}

}  // namespace

CgnsSeriesWriter::CgnsSeriesWriter(const std::string& path,
                                   const std::vector<NearBodyBlock>& blocks)
    : path_(path) {
  auto lock = cgns_lock();
  file_ = std::make_unique<CgnsFile>(path, CgnsFile::Mode::write);
  const int fn = file_->handle();
  int B = 0;
  check(cg_base_write(fn, "Base", 3, 3, &B), path, "the base");
  check(cg_simulation_type_write(fn, B, CGNS_ENUMV(TimeAccurate)), path, "the simulation type");
  for (const NearBodyBlock& block : blocks) {
    const cgsize_t size[3] = {static_cast<cgsize_t>(block.points.size()),
                              static_cast<cgsize_t>(block.cell_count()), 0};
    int Z = 0;
    check(cg_zone_write(fn, B, block.name.c_str(), size, CGNS_ENUMV(Unstructured), &Z), path,
          block.name);
    std::vector<double> xyz(block.points.size());
    const char* axes[3] = {"CoordinateX", "CoordinateY", "CoordinateZ"};
    for (int a = 0; a < 3; ++a) {
      for (size_t p = 0; p < block.points.size(); ++p) xyz[p] = block.points[p][a];
      int C = 0;
      check(cg_coord_write(fn, B, Z, CGNS_ENUMV(RealDouble), axes[a], xyz.data(), &C), path,
            axes[a]);
    }
    std::vector<cgsize_t> elements, offsets{0};
    elements.reserve(block.connectivity.size() + block.cell_count());
    for (uint64_t c = 0; c < block.cell_count(); ++c) {
      const CellType type = static_cast<CellType>(block.cell_types[c]);
      elements.push_back(cgns_element_type(type));
      const int32_t* ids = block.cell_nodes(c);
      const int* order = cgns_to_vtk_order(type);  // its own inverse
      for (int k = 0; k < cell_node_count(type); ++k) elements.push_back(ids[order[k]] + 1);
      offsets.push_back(static_cast<cgsize_t>(elements.size()));
    }
    int S = 0;
    check(cg_poly_section_write(fn, B, Z, "Cells", CGNS_ENUMV(MIXED), 1,
                                static_cast<cgsize_t>(block.cell_count()), 0, elements.data(),
                                offsets.data(), &S),
          path, block.name + "/Cells");
    zone_names_.push_back(block.name);
    cell_counts_.push_back(block.cell_count());
  }
}

CgnsSeriesWriter::~CgnsSeriesWriter() = default;

void CgnsSeriesWriter::add_step(double time, const std::vector<BlockStep>& blocks) {
  HV_CHECK(blocks.size() == zone_names_.size());
  auto lock = cgns_lock();
  const int fn = file_->handle(), B = 1;
  const size_t step = times_.size();
  for (size_t b = 0; b < blocks.size(); ++b) {
    const int Z = static_cast<int>(b + 1);
    const BlockStep& in = blocks[b];
    int R = 0;
    const std::string motion = step_name("Motion", step);
    check(cg_rigid_motion_write(fn, B, Z, motion.c_str(), CGNS_ENUMV(VariableRate), &R), path_,
          motion);
    check(cg_goto(fn, B, "Zone_t", Z, "RigidGridMotion_t", R, "end"), path_, motion);
    const double origin[6] = {0, 0, 0, 0, 0, 0};
    const cgsize_t origin_dims[2] = {3, 2}, angle_dims[1] = {3};
    check(cg_array_write("OriginLocation", CGNS_ENUMV(RealDouble), 2, origin_dims, origin), path_,
          motion);
    check(cg_array_write("RigidRotationAngle", CGNS_ENUMV(RealDouble), 1, angle_dims,
                         in.angles.data()),
          path_, motion);

    auto write_solution = [&](const std::string& name, CGNS_ENUMT(GridLocation_t) location,
                              Association association) {
      int S = 0;
      check(cg_sol_write(fn, B, Z, name.c_str(), location, &S), path_, name);
      if (in.arrays != nullptr)
        for (const DataArray& array : *in.arrays) {
          if (array.association != association) continue;
          const uint64_t tuples = array.tuple_count();
          std::vector<float> values(tuples);
          for (int c = 0; c < array.components; ++c) {
            for (uint64_t t = 0; t < tuples; ++t)
              values[t] = array.values[t * array.components + c];
            const std::string field = array.components == 1 ? array.name
                                      : array.components == 3
                                          ? array.name + static_cast<char>('X' + c)
                                          : fmt::format("{}_{}", array.name, c);
            int F = 0;
            check(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), field.c_str(), values.data(),
                                 &F),
                  path_, name + "/" + field);
          }
        }
      if (association == Association::cell && in.holes != nullptr) {
        std::vector<int> iblank(in.holes->size());
        for (size_t c = 0; c < iblank.size(); ++c) iblank[c] = (*in.holes)[c] ? 0 : 1;
        int F = 0;
        check(cg_field_write(fn, B, Z, S, CGNS_ENUMV(Integer), "Iblank", iblank.data(), &F), path_,
              name + "/Iblank");
      }
    };
    write_solution(step_name("Vertex", step), CGNS_ENUMV(Vertex), Association::point);
    bool cell_data = in.holes != nullptr;
    if (in.arrays != nullptr)
      for (const DataArray& a : *in.arrays)
        cell_data = cell_data || a.association == Association::cell;
    if (cell_data) {
      write_solution(step_name("Cell", step), CGNS_ENUMV(CellCenter), Association::cell);
      any_cell_solution_ = true;
    }
  }
  times_.push_back(time);
}

uint64_t CgnsSeriesWriter::finish() {
  auto lock = cgns_lock();
  const int fn = file_->handle(), B = 1;
  const int steps = static_cast<int>(times_.size());
  check(cg_biter_write(fn, B, "TimeIterValues", steps), path_, "BaseIterativeData");
  check(cg_goto(fn, B, "BaseIterativeData_t", 1, "end"), path_, "BaseIterativeData");
  const cgsize_t count[1] = {steps};
  check(cg_array_write("TimeValues", CGNS_ENUMV(RealDouble), 1, count, times_.data()), path_,
        "TimeValues");
  std::vector<int> iterations(times_.size());
  for (int s = 0; s < steps; ++s) iterations[static_cast<size_t>(s)] = s;
  check(cg_array_write("IterationValues", CGNS_ENUMV(Integer), 1, count, iterations.data()), path_,
        "IterationValues");
  for (size_t z = 0; z < zone_names_.size(); ++z) {
    const int Z = static_cast<int>(z + 1);
    check(cg_ziter_write(fn, B, Z, "ZoneIterativeData"), path_, "ZoneIterativeData");
    check(cg_goto(fn, B, "Zone_t", Z, "ZoneIterativeData_t", 1, "end"), path_, "ZoneIterativeData");
    std::vector<std::string> motions, vertex, cell;
    for (size_t s = 0; s < times_.size(); ++s) {
      motions.push_back(step_name("Motion", s));
      vertex.push_back(step_name("Vertex", s));
      cell.push_back(step_name("Cell", s));
    }
    write_pointers(path_, "RigidGridMotionPointers", motions);
    write_pointers(path_, "FlowSolutionPointers", vertex);
    if (any_cell_solution_) write_pointers(path_, "FlowSolutionCellPointers", cell);
  }
  file_->close();
  std::error_code ec;
  return std::filesystem::file_size(path_, ec);
}

}  // namespace hv
