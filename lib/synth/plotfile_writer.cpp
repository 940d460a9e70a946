#include "synth/plotfile_writer.h"

#include <bit>
#include <filesystem>
#include <fstream>
#include <limits>

#include <fmt/format.h>

#include "core/error.h"

namespace hv {

namespace fs = std::filesystem;

namespace {

std::string box_text(const IndexBox& b) {
  return fmt::format("(({},{},{}) ({},{},{}) (0,0,0))", b.lo[0], b.lo[1], b.lo[2], b.hi[0], b.hi[1],
                     b.hi[2]);
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) fail(ExitCode::runtime, "{}: cannot write", path.string());
}

}  // namespace

uint64_t write_plotfile(const AmrHierarchy& amr, double time, int64_t step,
                        const std::string& dir) {
  static_assert(std::endian::native == std::endian::little, "the FAB header says little-endian");
  if (amr.patches.empty()) fail(ExitCode::usage, "{}: no AMR patch to write", dir);
  // Variables: every array of the first patch, vectors split into x_/y_/z_ components.
  std::vector<std::string> variables;
  std::vector<std::pair<size_t, int>> source;  // (array, component) per variable
  const std::vector<DataArray>& first = amr.patches.front().arrays;
  for (size_t a = 0; a < first.size(); ++a) {
    if (first[a].association != Association::cell)
      fail(ExitCode::usage, "{}: '{}' is point data; plotfiles hold cell data", dir, first[a].name);
    for (int c = 0; c < first[a].components; ++c) {
      variables.push_back(first[a].components == 1 ? first[a].name
                          : first[a].components == 3
                              ? fmt::format("{}_{}", char('x' + c), first[a].name)
                              : fmt::format("{}_{}", first[a].name, c));
      source.emplace_back(a, c);
    }
  }
  const int levels = amr.level_count();
  IndexBox domain;
  bool have = false;
  for (const AmrPatch& p : amr.patches)
    if (p.level == 0) {
      if (!have) domain = p.box;
      for (int a = 0; a < 3; ++a) {
        domain.lo[a] = std::min(domain.lo[a], p.box.lo[a]);
        domain.hi[a] = std::max(domain.hi[a], p.box.hi[a]);
      }
      have = true;
    }
  std::error_code ec;
  fs::create_directories(fs::path(dir), ec);
  if (ec) fail(ExitCode::runtime, "{}: cannot create: {}", dir, ec.message());

  std::string header = "HyperCLaw-V1.1\n";
  header += fmt::format("{}\n", variables.size());
  for (const std::string& v : variables) header += v + "\n";
  header += fmt::format("3\n{:.17g}\n{}\n", time, levels - 1);
  const Vec3d lo = amr.origin + Vec3d(domain.lo[0], domain.lo[1], domain.lo[2]) * amr.spacing;
  const Vec3d hi =
      amr.origin + Vec3d(domain.hi[0] + 1, domain.hi[1] + 1, domain.hi[2] + 1) * amr.spacing;
  // With the domain starting at index 0 the problem's corner is index 0's: shift to it.
  IndexBox shift = domain;
  header += fmt::format("{:.17g} {:.17g} {:.17g} \n{:.17g} {:.17g} {:.17g} \n", lo.x, lo.y, lo.z,
                        hi.x, hi.y, hi.z);
  for (int l = 0; l + 1 < levels; ++l) header += fmt::format("{} ", amr.refinement_ratios[l]);
  header += "\n";
  auto shifted = [&](const IndexBox& box, int level) {
    const int ratio = amr.ratio_to_level(level);
    IndexBox out = box;
    for (int a = 0; a < 3; ++a) {
      out.lo[a] -= shift.lo[a] * ratio;
      out.hi[a] -= shift.lo[a] * ratio;
    }
    return out;
  };
  for (int l = 0; l < levels; ++l) {
    const IndexBox level_domain = shifted(domain.refined(amr.ratio_to_level(l)), l);
    header += box_text(level_domain) + " ";
  }
  header += "\n";
  for (int l = 0; l < levels; ++l) header += fmt::format("{} ", step);
  header += "\n";
  for (int l = 0; l < levels; ++l) {
    const Vec3d h = amr.level_spacing(l);
    header += fmt::format("{:.17g} {:.17g} {:.17g} \n", h.x, h.y, h.z);
  }
  header += "0\n0\n";

  uint64_t bytes = 0;
  for (int l = 0; l < levels; ++l) {
    std::vector<const AmrPatch*> patches;
    for (const AmrPatch& p : amr.patches)
      if (p.level == l) patches.push_back(&p);
    const Vec3d h = amr.level_spacing(l);
    header += fmt::format("{} {} {:.17g}\n{}\n", l, patches.size(), time, step);
    for (const AmrPatch* p : patches) {
      const IndexBox b = shifted(p->box, l);
      for (int a = 0; a < 3; ++a)
        header +=
            fmt::format("{:.17g} {:.17g}\n", lo[a] + b.lo[a] * h[a], lo[a] + (b.hi[a] + 1) * h[a]);
    }
    const std::string level_dir = fmt::format("Level_{}", l);
    header += level_dir + "/Cell\n";
    fs::create_directories(fs::path(dir) / level_dir, ec);
    if (ec) fail(ExitCode::runtime, "{}/{}: cannot create: {}", dir, level_dir, ec.message());

    // One data file per level: each FAB's text header, then its components one after another.
    const fs::path data_path = fs::path(dir) / level_dir / "Cell_D_00000";
    std::ofstream data(data_path, std::ios::binary | std::ios::trunc);
    std::string cell_h = fmt::format("1\n0\n{}\n0\n({} 0\n", variables.size(), patches.size());
    for (const AmrPatch* p : patches) cell_h += box_text(shifted(p->box, l)) + "\n";
    cell_h += fmt::format(")\n{}\n", patches.size());
    std::string minima, maxima;
    for (const AmrPatch* p : patches) {
      const uint64_t offset = static_cast<uint64_t>(data.tellp());
      cell_h += fmt::format("FabOnDisk: Cell_D_00000 {}\n", offset);
      data << "FAB ((8, (64 11 52 0 1 12 0 1023)),(8, (8 7 6 5 4 3 2 1)))"
           << box_text(shifted(p->box, l)) << " " << variables.size() << "\n";
      const uint64_t cells = static_cast<uint64_t>(p->box.cell_count());
      std::vector<double> values(cells);
      for (const auto& [a, c] : source) {
        const DataArray* array = find_array(p->arrays, first[a].name);
        if (array == nullptr || array->tuple_count() != cells)
          fail(ExitCode::usage, "{}: a patch of level {} lacks '{}'", dir, l, first[a].name);
        double vmin = std::numeric_limits<double>::max(), vmax = -vmin;
        for (uint64_t v = 0; v < cells; ++v) {
          values[v] = array->values[v * array->components + c];
          vmin = std::min(vmin, values[v]);
          vmax = std::max(vmax, values[v]);
        }
        data.write(reinterpret_cast<const char*>(values.data()),
                   static_cast<std::streamsize>(values.size() * sizeof(double)));
        minima += fmt::format("{:.17g},", vmin);
        maxima += fmt::format("{:.17g},", vmax);
      }
      minima += "\n";
      maxima += "\n";
    }
    if (!data) fail(ExitCode::runtime, "{}: cannot write", data_path.string());
    bytes += static_cast<uint64_t>(data.tellp());
    cell_h += fmt::format("\n{},{}\n{}\n{},{}\n{}", patches.size(), variables.size(), minima,
                          patches.size(), variables.size(), maxima);
    write_text(fs::path(dir) / level_dir / "Cell_H", cell_h);
    bytes += cell_h.size();
  }
  write_text(fs::path(dir) / "Header", header);
  return bytes + header.size();
}

}  // namespace hv
