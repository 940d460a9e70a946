#include "synth/synth_writer.h"

#include <cstring>
#include <filesystem>
#include <fstream>

#include <vtkAMRBox.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkOverlappingAMR.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkStructuredData.h>
#include <vtkUniformGrid.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUniformGridAMRWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "import/vtk_read.h"

namespace fs = std::filesystem;

namespace hv {

namespace {

vtkSmartPointer<vtkFloatArray> to_vtk(const DataArray& array) {
  auto out = vtkSmartPointer<vtkFloatArray>::New();
  out->SetName(array.name.c_str());
  out->SetNumberOfComponents(array.components);
  out->SetNumberOfTuples(static_cast<vtkIdType>(array.tuple_count()));
  if (!array.values.empty())
    std::memcpy(out->GetPointer(0), array.values.data(), array.values.size() * sizeof(float));
  return out;
}

void add_arrays(const std::vector<DataArray>& arrays, vtkDataSet* data) {
  for (const DataArray& array : arrays) {
    auto vtk_array = to_vtk(array);
    if (array.association == Association::point)
      data->GetPointData()->AddArray(vtk_array);
    else
      data->GetCellData()->AddArray(vtk_array);
  }
}

// Raw appended binary with LZ4: the fastest form VTK writes that ParaView reads.
template <typename Writer>
void configure(Writer* writer) {
  writer->SetDataModeToAppended();
  writer->EncodeAppendedDataOff();
  writer->SetCompressorTypeToLZ4();
  writer->SetHeaderTypeToUInt64();
}

uint64_t size_of(const fs::path& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return fs::file_size(path, ec);
  uint64_t total = 0;
  if (fs::is_directory(path, ec))
    for (const auto& entry : fs::recursive_directory_iterator(path, ec))
      if (entry.is_regular_file(ec)) total += entry.file_size(ec);
  return total;
}

}  // namespace

uint64_t write_block_vtu(const NearBodyBlock& block, const std::string& path) {
  vtkNew<vtkUnstructuredGrid> grid;
  vtkNew<vtkDoubleArray> coords;
  coords->SetNumberOfComponents(3);
  coords->SetNumberOfTuples(static_cast<vtkIdType>(block.points.size()));
  double* xyz = coords->GetPointer(0);
  for (size_t p = 0; p < block.points.size(); ++p) {
    xyz[3 * p] = block.points[p].x;
    xyz[3 * p + 1] = block.points[p].y;
    xyz[3 * p + 2] = block.points[p].z;
  }
  vtkNew<vtkPoints> points;
  points->SetData(coords);
  grid->SetPoints(points);

  vtkNew<vtkIdTypeArray> offsets, connectivity;
  offsets->SetNumberOfTuples(static_cast<vtkIdType>(block.cell_offsets.size()));
  for (size_t i = 0; i < block.cell_offsets.size(); ++i)
    offsets->SetValue(static_cast<vtkIdType>(i), block.cell_offsets[i]);
  connectivity->SetNumberOfTuples(static_cast<vtkIdType>(block.connectivity.size()));
  for (size_t i = 0; i < block.connectivity.size(); ++i)
    connectivity->SetValue(static_cast<vtkIdType>(i), block.connectivity[i]);
  vtkNew<vtkCellArray> cells;
  cells->SetData(offsets, connectivity);
  vtkNew<vtkUnsignedCharArray> types;
  types->SetNumberOfTuples(static_cast<vtkIdType>(block.cell_types.size()));
  if (!block.cell_types.empty())
    std::memcpy(types->GetPointer(0), block.cell_types.data(), block.cell_types.size());
  grid->SetCells(types, cells);
  add_arrays(block.arrays, grid);

  vtkNew<vtkXMLUnstructuredGridWriter> writer;
  configure(writer.Get());
  writer->SetFileName(path.c_str());
  writer->SetInputData(grid);
  clear_vtk_messages();
  if (writer->Write() != 1)
    fail(ExitCode::runtime, "{}: VTK could not write the near-body block '{}'", path, block.name);
  return size_of(path);
}

uint64_t write_amr_vthb(const AmrHierarchy& amr, const std::string& path) {
  const int levels = amr.level_count();
  std::vector<int> per_level(static_cast<size_t>(levels), 0);
  for (const AmrPatch& patch : amr.patches) ++per_level[static_cast<size_t>(patch.level)];
  vtkNew<vtkOverlappingAMR> data;
  data->Initialize(levels, per_level.data());
  const double origin[3] = {amr.origin.x, amr.origin.y, amr.origin.z};
  data->SetOrigin(origin);
  data->SetGridDescription(VTK_XYZ_GRID);
  for (int l = 0; l < levels; ++l) {
    const Vec3d h = amr.level_spacing(l);
    const double spacing[3] = {h.x, h.y, h.z};
    data->SetSpacing(static_cast<unsigned>(l), spacing);
    if (l + 1 < levels)
      data->SetRefinementRatio(static_cast<unsigned>(l),
                               amr.refinement_ratios[static_cast<size_t>(l)]);
  }
  std::vector<unsigned> next_index(static_cast<size_t>(levels), 0);
  for (const AmrPatch& patch : amr.patches) {
    const unsigned level = static_cast<unsigned>(patch.level);
    const unsigned index = next_index[level]++;
    data->SetAMRBox(level, index, vtkAMRBox(patch.box.lo.data(), patch.box.hi.data()));
    const Box3d bounds = amr.patch_bounds(patch);
    const Vec3d h = amr.level_spacing(patch.level);
    const auto dims = patch.box.cell_dims();
    vtkNew<vtkUniformGrid> grid;
    grid->SetOrigin(bounds.lo.x, bounds.lo.y, bounds.lo.z);
    grid->SetSpacing(h.x, h.y, h.z);
    grid->SetDimensions(dims[0] + 1, dims[1] + 1, dims[2] + 1);
    add_arrays(patch.arrays, grid);
    data->SetDataSet(level, index, grid);
  }
  vtkNew<vtkXMLUniformGridAMRWriter> writer;
  configure(writer.Get());
  writer->SetFileName(path.c_str());
  writer->SetInputData(data);
  clear_vtk_messages();
  if (writer->Write() != 1)
    fail(ExitCode::runtime, "{}: VTK could not write the AMR hierarchy", path);
  const fs::path file(path);
  return size_of(file) + size_of(file.parent_path() / file.stem());
}

void write_pvd(const std::string& path, const std::vector<PvdDataSet>& entries) {
  std::string text =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const PvdDataSet& e : entries)
    text += fmt::format(
        "    <DataSet timestep=\"{:.17g}\" group=\"\" part=\"{}\" file=\"{}\"{}/>\n", e.time,
        e.part, e.file, e.name.empty() ? std::string() : " name=\"" + e.name + "\"");
  text += "  </Collection>\n</VTKFile>\n";
  write_file_atomically(path, text);
}

}  // namespace hv
