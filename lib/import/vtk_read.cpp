#include "import/vtk_read.h"

#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>

#include <spdlog/spdlog.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDataArraySelection.h>
#include <vtkIdList.h>
#include <vtkImageData.h>
#include <vtkLogger.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkOutputWindow.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "core/error.h"
#include "core/parallel.h"
#include "import/field_tools.h"
#include "mesh/cell_orientation.h"

namespace hv {

// ---- VTK's messages ----------------------------------------------------------------------------
// VTK reports read errors through its output window, not through return values. A window that
// keeps the messages per thread lets each read turn them into an Error naming its file.

namespace {

thread_local std::vector<std::string> t_vtk_errors;

// "ERROR: In file.cxx, line 12\nvtkXMLReader (0x55..): what\n\n" -> "what".
std::string clean_vtk_message(const char* text) {
  std::string message = text != nullptr ? text : "";
  std::istringstream lines(message);
  std::string line, last;
  while (std::getline(lines, line))
    if (!line.empty() && line.rfind("ERROR: In ", 0) != 0 && line.rfind("Warning: In ", 0) != 0)
      last = line;
  const size_t object_end = last.find("): ");
  if (object_end != std::string::npos && last.find(" (0x") != std::string::npos)
    last = last.substr(object_end + 3);
  return last.empty() ? message : last;
}

class CaptureOutputWindow : public vtkOutputWindow {
 public:
  static CaptureOutputWindow* New();
  vtkTypeMacro(CaptureOutputWindow, vtkOutputWindow);
  void DisplayText(const char* text) override { spdlog::debug("VTK: {}", clean_vtk_message(text)); }
  void DisplayErrorText(const char* text) override {
    t_vtk_errors.push_back(clean_vtk_message(text));
  }
  void DisplayWarningText(const char* text) override {
    spdlog::debug("VTK warning: {}", clean_vtk_message(text));
  }
  void DisplayGenericWarningText(const char* text) override { DisplayWarningText(text); }
  void DisplayDebugText(const char*) override {}
};
vtkStandardNewMacro(CaptureOutputWindow);

void install_capture_window() {
  static std::once_flag once;
  std::call_once(once, [] {
    vtkSmartPointer<CaptureOutputWindow> window = vtkSmartPointer<CaptureOutputWindow>::New();
    vtkOutputWindow::SetInstance(window);
    // VTK 9 also logs errors through loguru on stderr; hv reports them itself.
    vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
  });
}

}  // namespace

void clear_vtk_messages() {
  install_capture_window();
  t_vtk_errors.clear();
}

void throw_if_vtk_failed(const std::string& path, const std::string& what) {
  if (t_vtk_errors.empty()) return;
  std::string message = t_vtk_errors.front();
  const size_t more = t_vtk_errors.size() - 1;
  t_vtk_errors.clear();
  fail(ExitCode::invalid_input, "{}: VTK could not read the {}: {}{}", path, what, message,
       more > 0 ? fmt::format(" (and {} more messages)", more) : std::string());
}

// ---- arrays ------------------------------------------------------------------------------------

namespace {

// Arrays VTK adds for its own bookkeeping (vtkGhostType, vtkOriginalCellIds) are not fields.
bool is_vtk_internal(const std::string& name) {
  return name.rfind("vtk", 0) == 0;
}

std::vector<float> to_float(vtkDataArray* array) {
  const uint64_t count =
      static_cast<uint64_t>(array->GetNumberOfTuples()) * array->GetNumberOfComponents();
  std::vector<float> out(count);
  if (count == 0) return out;
  if (array->GetDataType() == VTK_FLOAT) {
    std::memcpy(out.data(), array->GetVoidPointer(0), count * sizeof(float));
  } else if (array->GetDataType() == VTK_DOUBLE) {
    const double* values = static_cast<const double*>(array->GetVoidPointer(0));
    for (uint64_t i = 0; i < count; ++i) out[i] = static_cast<float>(values[i]);
  } else {
    const int components = array->GetNumberOfComponents();
    for (uint64_t i = 0; i < count; ++i)
      out[i] = static_cast<float>(array->GetComponent(static_cast<vtkIdType>(i / components),
                                                      static_cast<int>(i % components)));
  }
  return out;
}

void collect_arrays(vtkFieldData* data, Association association, std::vector<DataArray>& arrays) {
  if (data == nullptr) return;
  for (int i = 0; i < data->GetNumberOfArrays(); ++i) {
    vtkDataArray* array = vtkDataArray::SafeDownCast(data->GetAbstractArray(i));
    if (array == nullptr) continue;  // string and other non-numeric arrays carry no field
    const std::string name = array->GetName() != nullptr ? array->GetName() : "";
    if (is_vtk_internal(name)) continue;
    DataArray out;
    out.name = name;
    out.association = association;
    out.components = array->GetNumberOfComponents();
    out.values = to_float(array);
    arrays.push_back(std::move(out));
  }
}

// Overset blanking is read whatever the fields asked for: an IBLANK array (any case) and VTK's
// ghost array (vtkGhostType: HIDDENCELL on cells, HIDDENPOINT on points).
constexpr char kVtkGhostName[] = "vtkGhostType";
constexpr uint8_t kVtkHiddenCell = 32, kVtkHiddenPoint = 2;  // vtkDataSetAttributes

void select_arrays(vtkDataArraySelection* selection, const ArrayWanted& wanted) {
  for (int i = 0; i < selection->GetNumberOfArrays(); ++i) {
    const char* name = selection->GetArrayName(i);
    if (name == nullptr) continue;
    if (wanted.wants(name) || is_blanking_name(name) || std::string(name) == kVtkGhostName)
      selection->EnableArray(name);
    else
      selection->DisableArray(name);
  }
}

template <typename T>
const T* typed_pointer(vtkDataArray* array) {
  return static_cast<const T*>(array->GetVoidPointer(0));
}

}  // namespace

namespace {

// An integer attribute of `tag` in [lo, hi], the whole text; else Error(invalid_input) naming
// the file, the line and the attribute.
int int_attribute(const XmlTag& tag, const std::string& key, const std::string& text, int lo,
                  int hi, const std::string& path) {
  size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || v < lo || v > hi)
    fail(ExitCode::invalid_input, "{}:{}: <{}> {}='{}' is not an integer in [{}, {}]", path,
         tag.line, tag.name, key, text, lo, hi);
  return static_cast<int>(v);
}

}  // namespace

std::vector<ArraySignature> declared_arrays(const VtkXmlFile& file) {
  std::set<ArraySignature> found;
  std::string section;
  for (const XmlTag& tag : file.tags) {
    if (tag.name == "PointData" || tag.name == "CellData") {
      section = tag.closing || tag.self_closing ? "" : tag.name;
      continue;
    }
    if (tag.name != "DataArray" || tag.closing || section.empty()) continue;
    const std::string* name = tag.find("Name");
    if (name == nullptr || is_vtk_internal(*name)) continue;
    const std::string* type = tag.find("type");
    if (type != nullptr && vtk_xml_type_size(*type) == 0) continue;  // strings, bits
    ArraySignature signature;
    signature.name = *name;
    signature.association = section == "PointData" ? Association::point : Association::cell;
    if (const std::string* nc = tag.find("NumberOfComponents"))
      signature.components = int_attribute(tag, "NumberOfComponents", *nc, 1, 1024, file.path);
    found.insert(signature);
  }
  return {found.begin(), found.end()};
}

// Overset holes (docs/import-and-synth.md, "Blanking"): a cell goes where its cell IBLANK is 0
// or its vtkGhostType has HIDDENCELL, or where any of its nodes has IBLANK 0 or HIDDENPOINT;
// fringe values (IBLANK -1, 2) keep the cell. Clears keep[c] for those; returns how many of the
// cells still kept it cleared.
uint64_t blank_hole_cells(vtkUnstructuredGrid* grid, const std::string& path,
                          std::vector<uint8_t>& keep) {
  const vtkIdType cell_count = grid->GetNumberOfCells();
  const vtkIdType point_count = grid->GetNumberOfPoints();
  std::vector<uint8_t> hole_point;
  auto scan = [&](vtkFieldData* data, vtkIdType count, bool cells) {
    if (data == nullptr) return;
    for (int i = 0; i < data->GetNumberOfArrays(); ++i) {
      vtkDataArray* array = vtkDataArray::SafeDownCast(data->GetAbstractArray(i));
      if (array == nullptr || array->GetName() == nullptr) continue;
      const std::string name = array->GetName();
      const bool ghost = name == kVtkGhostName, iblank = is_blanking_name(name);
      if (!ghost && !iblank) continue;
      if (array->GetNumberOfComponents() != 1 || array->GetNumberOfTuples() != count)
        fail(ExitCode::invalid_input,
             "{}: {} array '{}' has {} tuples of {} components, not {} of 1", path,
             cells ? "cell" : "point", name, array->GetNumberOfTuples(),
             array->GetNumberOfComponents(), count);
      const uint8_t hidden = cells ? kVtkHiddenCell : kVtkHiddenPoint;
      for (vtkIdType k = 0; k < count; ++k) {
        const double v = array->GetComponent(k, 0);
        const bool hole = ghost ? (static_cast<uint32_t>(v) & hidden) != 0 : v == 0.0;
        if (!hole) continue;
        if (cells) {
          if (keep[static_cast<size_t>(k)] == 1) keep[static_cast<size_t>(k)] = 2;
        } else {
          if (hole_point.empty()) hole_point.assign(static_cast<size_t>(count), 0);
          hole_point[static_cast<size_t>(k)] = 1;
        }
      }
    }
  };
  scan(grid->GetCellData(), cell_count, true);
  scan(grid->GetPointData(), point_count, false);
  if (!hole_point.empty()) {
    vtkNew<vtkIdList> ids;
    for (vtkIdType c = 0; c < cell_count; ++c) {
      if (keep[static_cast<size_t>(c)] != 1) continue;
      grid->GetCellPoints(c, ids);
      for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k) {
        const vtkIdType p = ids->GetId(k);
        if (p >= 0 && p < point_count && hole_point[static_cast<size_t>(p)]) {
          keep[static_cast<size_t>(c)] = 2;
          break;
        }
      }
    }
  }
  uint64_t blanked = 0;
  for (uint8_t& k : keep) {
    if (k == 2) {
      k = 0;
      ++blanked;
    }
  }
  return blanked;
}

// ---- near-body blocks --------------------------------------------------------------------------

NearBodyBlock read_vtu_block(const std::string& path, const std::string& name,
                             const ArrayWanted& wanted, bool skip_unsupported,
                             FileCounters& counters) {
  const std::string what = "near-body block";
  const VtkXmlFile head = scan_vtk_xml(path, "UnstructuredGrid", what);
  check_vtk_xml_sizes(head);

  clear_vtk_messages();
  auto reader = vtkSmartPointer<vtkXMLUnstructuredGridReader>::New();
  reader->SetFileName(path.c_str());
  reader->UpdateInformation();
  throw_if_vtk_failed(path, what);
  select_arrays(reader->GetPointDataArraySelection(), wanted);
  select_arrays(reader->GetCellDataArraySelection(), wanted);
  reader->Update();
  throw_if_vtk_failed(path, what);
  vtkUnstructuredGrid* grid = reader->GetOutput();
  if (grid == nullptr) fail(ExitCode::invalid_input, "{}: VTK returned no unstructured grid", path);

  NearBodyBlock block;
  block.name = name;
  const vtkIdType point_count = grid->GetNumberOfPoints();
  const vtkIdType cell_count = grid->GetNumberOfCells();
  if (point_count == 0 || cell_count == 0)
    fail(ExitCode::invalid_input, "{}: empty {} ({} points, {} cells)", path, what, point_count,
         cell_count);
  if (point_count > INT32_MAX)
    fail(ExitCode::invalid_input, "{}: {} points exceed hv's 32-bit vertex indices", path,
         point_count);

  vtkDataArray* coords = grid->GetPoints()->GetData();
  block.points.resize(static_cast<size_t>(point_count));
  if (coords->GetDataType() == VTK_DOUBLE || coords->GetDataType() == VTK_FLOAT) {
    const bool is_double = coords->GetDataType() == VTK_DOUBLE;
    for (vtkIdType p = 0; p < point_count; ++p) {
      for (int a = 0; a < 3; ++a)
        block.points[static_cast<size_t>(p)][a] =
            is_double ? typed_pointer<double>(coords)[3 * p + a]
                      : double(typed_pointer<float>(coords)[3 * p + a]);
    }
  } else {
    for (vtkIdType p = 0; p < point_count; ++p) {
      double xyz[3];
      coords->GetTuple(p, xyz);
      block.points[static_cast<size_t>(p)] = {xyz[0], xyz[1], xyz[2]};
    }
  }

  vtkCellArray* cells = grid->GetCells();
  vtkUnsignedCharArray* types = grid->GetCellTypesArray();
  if (cells == nullptr || types == nullptr || types->GetNumberOfTuples() != cell_count ||
      cells->GetNumberOfCells() != cell_count)
    fail(ExitCode::invalid_input, "{}: cell types and cells disagree ({} cells)", path, cell_count);
  const bool wide = cells->IsStorage64Bit();
  vtkDataArray* offsets = cells->GetOffsetsArray();
  vtkDataArray* connectivity = cells->GetConnectivityArray();
  auto offset_at = [&](vtkIdType i) -> int64_t {
    return wide ? typed_pointer<int64_t>(offsets)[i] : typed_pointer<int32_t>(offsets)[i];
  };
  auto node_at = [&](int64_t i) -> int64_t {
    return wide ? typed_pointer<int64_t>(connectivity)[i] : typed_pointer<int32_t>(connectivity)[i];
  };
  const unsigned char* type_ids = types->GetPointer(0);

  // Unsupported types are reported by type and count, or dropped (with their cell data).
  std::map<int, uint64_t> unsupported;
  std::vector<uint8_t> keep(static_cast<size_t>(cell_count), 1);
  for (vtkIdType c = 0; c < cell_count; ++c)
    if (!cell_type_from_vtk(type_ids[c])) {
      ++unsupported[type_ids[c]];
      keep[static_cast<size_t>(c)] = 0;
    }
  if (!unsupported.empty() && !skip_unsupported) {
    std::string list;
    for (const auto& [type, count] : unsupported)
      list += fmt::format("{}{} '{}' (VTK id {})", list.empty() ? "" : ", ", count,
                          vtk_cell_type_name(type), type);
    fail(ExitCode::invalid_input,
         "{}: cells of unsupported type: {}; hv reads tetra, pyramid, wedge and hexahedron "
         "(--skip-unsupported-cells drops the others)",
         path, list);
  }
  uint64_t skipped = 0;
  for (const auto& entry : unsupported) skipped += entry.second;
  if (skipped == static_cast<uint64_t>(cell_count))
    fail(ExitCode::invalid_input, "{}: all {} cells are of unsupported types", path, cell_count);
  const uint64_t blanked = blank_hole_cells(grid, path, keep);
  const uint64_t dropped = skipped + blanked;
  if (dropped == static_cast<uint64_t>(cell_count))
    fail(ExitCode::invalid_input, "{}: every cell is blanked (IBLANK 0 or vtkGhostType hidden)",
         path);

  const int64_t connectivity_size = connectivity->GetNumberOfTuples();
  block.cell_types.reserve(static_cast<size_t>(cell_count) - dropped);
  block.cell_offsets.reserve(static_cast<size_t>(cell_count) - dropped + 1);
  block.connectivity.reserve(static_cast<size_t>(connectivity_size));
  for (vtkIdType c = 0; c < cell_count; ++c) {
    if (!keep[static_cast<size_t>(c)]) continue;
    const int64_t begin = offset_at(c), end = offset_at(c + 1);
    if (begin < 0 || end < begin || end > connectivity_size || end - begin > 64)
      fail(ExitCode::invalid_input, "{}: cell {} has corrupt offsets ({}..{} of {})", path, c,
           begin, end, connectivity_size);
    block.cell_types.push_back(type_ids[c]);
    for (int64_t k = begin; k < end; ++k) {
      const int64_t id = node_at(k);
      // Out-of-range ids are kept as -1 so that the validator reports the cell.
      block.connectivity.push_back(id >= 0 && id < point_count ? static_cast<int32_t>(id) : -1);
    }
    block.cell_offsets.push_back(static_cast<int64_t>(block.connectivity.size()));
  }

  collect_arrays(grid->GetPointData(), Association::point, block.arrays);
  std::vector<DataArray> cell_arrays;
  collect_arrays(grid->GetCellData(), Association::cell, cell_arrays);
  for (DataArray& array : cell_arrays) {
    if (dropped > 0 && array.tuple_count() == static_cast<uint64_t>(cell_count)) {
      std::vector<float> kept;
      kept.reserve((static_cast<size_t>(cell_count) - dropped) * array.components);
      for (vtkIdType c = 0; c < cell_count; ++c)
        if (keep[static_cast<size_t>(c)])
          kept.insert(kept.end(), array.values.begin() + c * array.components,
                      array.values.begin() + (c + 1) * array.components);
      array.values = std::move(kept);
    }
    block.arrays.push_back(std::move(array));
  }

  // Orientation by signed volume (mesh/cell_orientation.h): cells written with the other
  // handedness (gmsh's wedge, a mirrored hexahedron) are flipped in place; tangled ones are
  // left for the tetrahedralization, which splits them where it can and counts them.
  const OrientationFix orientation = orient_cells(block);
  counters.flipped_cells += orientation.flipped;
  counters.skipped_cells += skipped;
  if (orientation.flipped > 0)
    spdlog::debug("{}: flipped the orientation of {} cells", path, orientation.flipped);
  if (orientation.inverted > 0)
    spdlog::debug("{}: {} inverted cells whose neighbours say they are tangled, not mirrored", path,
                  orientation.inverted);
  if (skipped > 0) spdlog::info("{}: skipped {} cells of unsupported type", path, skipped);
  if (blanked > 0) spdlog::info("{}: removed {} blanked (hole) cells", path, blanked);
  counters.blanked_cells += blanked;

  HybridStep single;
  single.blocks.push_back(std::move(block));
  require_valid(single, path, CellVolumeCheck::leave_to_tetrahedralization);
  return std::move(single.blocks.front());
}

std::vector<VtmLeaf> vtm_leaves(const std::string& path, const std::string& part_name) {
  const VtkXmlFile file = scan_vtk_xml(path, "vtkMultiBlockDataSet", "near-body multiblock");
  std::vector<VtmLeaf> leaves;
  const std::string directory = directory_of(path);
  for (const XmlTag& tag : file.tags) {
    if (tag.closing || tag.name != "DataSet") continue;
    const std::string* file_name = tag.find("file");
    if (file_name == nullptr || file_name->empty())
      fail(ExitCode::invalid_input, "{}:{}: DataSet has no file (an empty block)", path, tag.line);
    VtmLeaf leaf;
    leaf.file = join_path(directory, *file_name);
    leaf.line = tag.line;
    const std::string* name = tag.find("name");
    leaf.name =
        name != nullptr && !name->empty() ? *name : fmt::format("{}/{}", part_name, leaves.size());
    leaves.push_back(std::move(leaf));
  }
  if (leaves.empty())
    fail(ExitCode::invalid_input, "{}: the multiblock holds no data set (empty)", path);
  return leaves;
}

// ---- the AMR hierarchy -------------------------------------------------------------------------

namespace {

std::vector<double> parse_numbers(const XmlTag& tag, const std::string& key, size_t count,
                                  const std::string& path) {
  const std::string& text = tag.require(key, path);
  std::istringstream in(text);
  std::vector<double> values;
  double v = 0;
  while (in >> v) values.push_back(v);
  bool finite = true;
  for (double x : values) finite = finite && std::isfinite(x);
  if (values.size() != count || !in.eof() || !finite)
    fail(ExitCode::invalid_input, "{}:{}: <{}> {}='{}' needs {} finite numbers", path, tag.line,
         tag.name, key, text, count);
  return values;
}

bool nearly(double a, double b, double scale) {
  return std::abs(a - b) <= 1e-6 * scale;
}

}  // namespace

VthbLayout vthb_layout(const std::string& path) {
  const VtkXmlFile file = scan_vtk_xml(path, "vtkOverlappingAMR", "AMR hierarchy");
  VthbLayout layout;
  const std::string directory = directory_of(path);
  bool have_root = false;
  int32_t level = -1;
  for (const XmlTag& tag : file.tags) {
    if (tag.closing) continue;
    if (tag.name == "vtkOverlappingAMR") {
      const auto o = parse_numbers(tag, "origin", 3, path);
      layout.origin = {o[0], o[1], o[2]};
      if (const std::string* grid = tag.find("grid_description"); grid && *grid != "XYZ")
        fail(ExitCode::invalid_input, "{}:{}: grid_description '{}' is not 3-D (XYZ)", path,
             tag.line, *grid);
      have_root = true;
    } else if (tag.name == "Block") {
      const int parsed = int_attribute(tag, "level", tag.require("level", path), 0, 1 << 20, path);
      if (parsed != level + 1)
        fail(ExitCode::invalid_input, "{}:{}: Block level {} follows level {}", path, tag.line,
             parsed, level);
      level = parsed;
      const auto h = parse_numbers(tag, "spacing", 3, path);
      if (!(h[0] > 0 && h[1] > 0 && h[2] > 0))
        fail(ExitCode::invalid_input, "{}:{}: level {} spacing must be positive", path, tag.line,
             level);
      layout.level_spacing.push_back({h[0], h[1], h[2]});
    } else if (tag.name == "DataSet") {
      if (level < 0)
        fail(ExitCode::invalid_input, "{}:{}: DataSet outside a Block", path, tag.line);
      const auto b = parse_numbers(tag, "amr_box", 6, path);
      VthbPatch patch;
      patch.level = level;
      patch.line = tag.line;
      for (double v : b)
        if (v != std::round(v) || std::abs(v) > IndexBox::kMaxIndex)
          fail(ExitCode::invalid_input,
               "{}:{}: amr_box of level {} holds {}, not an integer within +-{}", path, tag.line,
               level, v, IndexBox::kMaxIndex);
      for (int a = 0; a < 3; ++a) {
        patch.box.lo[a] = static_cast<int32_t>(b[2 * a]);
        patch.box.hi[a] = static_cast<int32_t>(b[2 * a + 1]);
      }
      if (patch.box.empty())
        fail(ExitCode::invalid_input, "{}:{}: amr_box of level {} is empty", path, tag.line, level);
      if (!patch.box.plausible())
        fail(ExitCode::invalid_input, "{}:{}: amr_box of level {} holds {} cells (at most {})",
             path, tag.line, level, patch.box.cell_count(), IndexBox::kMaxCells);
      const std::string* name = tag.find("file");
      if (name == nullptr || name->empty())
        fail(ExitCode::invalid_input, "{}:{}: AMR patch (level {}) has no file", path, tag.line,
             level);
      patch.file = join_path(directory, *name);
      layout.patches.push_back(std::move(patch));
    }
  }
  if (!have_root) fail(ExitCode::invalid_input, "{}: no <vtkOverlappingAMR> element", path);
  if (layout.patches.empty())
    fail(ExitCode::invalid_input, "{}: the AMR hierarchy holds no patch (empty)", path);
  return layout;
}

AmrHierarchy read_vthb(const std::string& path, const ArrayWanted& wanted) {
  const VthbLayout layout = vthb_layout(path);
  AmrHierarchy amr;
  amr.origin = layout.origin;
  amr.spacing = layout.level_spacing.front();
  for (size_t l = 0; l + 1 < layout.level_spacing.size(); ++l) {
    const Vec3d coarse = layout.level_spacing[l], fine = layout.level_spacing[l + 1];
    const double ratio = coarse.x / fine.x;
    const double rounded = std::round(ratio);
    if (rounded < 2 || !nearly(ratio, rounded, rounded) ||
        !nearly(coarse.y / fine.y, rounded, rounded) ||
        !nearly(coarse.z / fine.z, rounded, rounded))
      fail(ExitCode::invalid_input,
           "{}: levels {} and {} have spacings ({}, {}, {}) and ({}, {}, {}), not an integer "
           "refinement ratio of at least 2 on every axis",
           path, l, l + 1, coarse.x, coarse.y, coarse.z, fine.x, fine.y, fine.z);
    if (rounded > 64)
      fail(ExitCode::invalid_input,
           "{}: levels {} and {} have a refinement ratio of {} (at most 64)", path, l, l + 1,
           rounded);
    amr.refinement_ratios.push_back(static_cast<int32_t>(rounded));
  }

  amr.patches.resize(layout.patches.size());
  std::mutex error_mutex;
  std::string first_error;
  ExitCode first_code = ExitCode::invalid_input;
  parallel_for(0, static_cast<int64_t>(layout.patches.size()), [&](int64_t i) {
    const VthbPatch& source = layout.patches[static_cast<size_t>(i)];
    try {
      const std::string what = fmt::format("AMR patch (level {}) of {}", source.level, path);
      const VtkXmlFile head = scan_vtk_xml(source.file, "ImageData", what);
      check_vtk_xml_sizes(head);
      clear_vtk_messages();
      auto reader = vtkSmartPointer<vtkXMLImageDataReader>::New();
      reader->SetFileName(source.file.c_str());
      reader->UpdateInformation();
      throw_if_vtk_failed(source.file, what);
      select_arrays(reader->GetPointDataArraySelection(), wanted);
      select_arrays(reader->GetCellDataArraySelection(), wanted);
      reader->Update();
      throw_if_vtk_failed(source.file, what);
      vtkImageData* image = reader->GetOutput();
      const auto dims = source.box.cell_dims();
      int points[3];
      image->GetDimensions(points);
      if (points[0] != dims[0] + 1 || points[1] != dims[1] + 1 || points[2] != dims[2] + 1)
        fail(ExitCode::invalid_input,
             "{}: image of {}x{}x{} points, but its amr_box in {} (line {}) has {}x{}x{} cells",
             source.file, points[0], points[1], points[2], path, source.line, dims[0], dims[1],
             dims[2]);
      const Vec3d h = layout.level_spacing[static_cast<size_t>(source.level)];
      double spacing[3], origin[3];
      image->GetSpacing(spacing);
      image->GetOrigin(origin);
      int extent[6];
      image->GetExtent(extent);
      for (int a = 0; a < 3; ++a) {
        const double corner = origin[a] + extent[2 * a] * spacing[a];
        const double expected = layout.origin[a] + source.box.lo[a] * h[a];
        if (!nearly(spacing[a], h[a], h[a]) || !nearly(corner, expected, h[a] * 1e3))
          fail(ExitCode::invalid_input,
               "{}: corner {} and spacing {} on axis {} disagree with level {} of {} (corner "
               "{}, spacing {})",
               source.file, corner, spacing[a], a, source.level, path, expected, h[a]);
      }
      AmrPatch& patch = amr.patches[static_cast<size_t>(i)];
      patch.level = source.level;
      patch.box = source.box;
      collect_arrays(image->GetPointData(), Association::point, patch.arrays);
      collect_arrays(image->GetCellData(), Association::cell, patch.arrays);
    } catch (const Error& e) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (first_error.empty()) {
        first_error = e.what();
        first_code = e.code();
      }
    }
  });
  if (!first_error.empty()) throw Error(first_code, first_error);

  // Every patch carries the same arrays, or the hierarchy's parts disagree.
  auto signature = [](const AmrPatch& patch) {
    std::set<ArraySignature> s;
    for (const DataArray& a : patch.arrays) s.insert({a.name, a.association, a.components});
    return s;
  };
  const auto reference = signature(amr.patches.front());
  for (size_t i = 1; i < amr.patches.size(); ++i)
    if (signature(amr.patches[i]) != reference)
      fail(ExitCode::invalid_input,
           "{}: patch {} ({}) carries other arrays than patch 0 ({}); every patch must hold the "
           "same fields",
           path, i, layout.patches[i].file, layout.patches.front().file);
  HybridStep single;
  single.amr = std::move(amr);
  require_valid(single, path);
  return std::move(single.amr);
}

}  // namespace hv
