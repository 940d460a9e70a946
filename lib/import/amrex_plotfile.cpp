#include "import/amrex_plotfile.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include "core/error.h"
#include "core/parallel.h"

namespace hv {

namespace fs = std::filesystem;

namespace {

// A small text file read whole, handed out line by line with the line number for messages.
class TextLines {
 public:
  explicit TextLines(const std::string& path) : path_(path) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec))
      fail(ExitCode::invalid_input, "{}: missing (a plotfile needs it)", path);
    const uint64_t size = fs::file_size(path, ec);
    if (size > (64u << 20))
      fail(ExitCode::invalid_input, "{}: {} bytes is not a plotfile header", path, size);
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    text_ = text.str();
  }
  const std::string& path() const { return path_; }
  int line() const { return line_; }
  bool done() const { return pos_ >= text_.size(); }
  std::string next(const char* what) {
    if (done())
      fail(ExitCode::invalid_input, "{}: ends after line {} where {} should follow (truncated?)",
           path_, line_, what);
    const size_t end = text_.find('\n', pos_);
    std::string line =
        text_.substr(pos_, end == std::string::npos ? std::string::npos : end - pos_);
    pos_ = end == std::string::npos ? text_.size() : end + 1;
    ++line_;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  }
  [[noreturn]] void bad(const std::string& what) const {
    fail(ExitCode::invalid_input, "{}:{}: {}", path_, line_, what);
  }

 private:
  std::string path_;
  std::string text_;
  size_t pos_ = 0;
  int line_ = 0;
};

std::vector<double> numbers(TextLines& in, const std::string& line, size_t count,
                            const char* what) {
  std::istringstream words(line);
  std::vector<double> values;
  std::string word;
  while (words >> word) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(word, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != word.size() || !std::isfinite(v))
      in.bad(fmt::format("'{}' in {} is not a finite number", word, what));
    values.push_back(v);
  }
  if (count != 0 && values.size() != count)
    in.bad(fmt::format("{} has {} numbers where {} are expected", what, values.size(), count));
  return values;
}

int64_t integer(TextLines& in, double value, const char* what) {
  if (value != std::floor(value) || std::abs(value) > 1e15)
    in.bad(fmt::format("{} {} is not an integer", what, value));
  return static_cast<int64_t>(value);
}

// "((0,0,0) (31,31,31) (0,0,0))" from `text` at `pos`; false when it is not a 3-D box.
bool parse_box(const std::string& text, size_t& pos, IndexBox& box) {
  auto skip = [&] {
    while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\t')) ++pos;
  };
  auto expect = [&](char c) {
    skip();
    if (pos >= text.size() || text[pos] != c) return false;
    ++pos;
    return true;
  };
  auto triple = [&](std::array<int32_t, 3>& out) {
    if (!expect('(')) return false;
    for (int a = 0; a < 3; ++a) {
      skip();
      size_t used = 0;
      long long v = 0;
      try {
        v = std::stoll(text.substr(pos, 24), &used);
      } catch (const std::exception&) {
        return false;
      }
      if (used == 0 || v < INT32_MIN || v > INT32_MAX) return false;
      out[static_cast<size_t>(a)] = static_cast<int32_t>(v);
      pos += used;
      if (a < 2 && !expect(',')) return false;
    }
    return expect(')');
  };
  std::array<int32_t, 3> type{};
  if (!expect('(') || !triple(box.lo) || !triple(box.hi) || !triple(type) || !expect(')'))
    return false;
  return type == std::array<int32_t, 3>{0, 0, 0} && box.plausible();
}

bool nearly(double a, double b, double scale) {
  return std::abs(a - b) <= 1e-6 * scale;
}

// A MultiFab header: the boxes and where each FAB is.
struct FabEntry {
  IndexBox box;  // the valid box
  std::string file;
  uint64_t offset = 0;
};
struct CellHeader {
  int components = 0;
  int ghost = 0;
  std::vector<FabEntry> fabs;
};

CellHeader read_cell_header(const std::string& path, const std::string& directory) {
  TextLines in(path);
  CellHeader header;
  const auto version = numbers(in, in.next("the version"), 1, "the version");
  if (version[0] != 1)
    in.bad(fmt::format("MultiFab header version {} (hv reads version 1)", version[0]));
  numbers(in, in.next("the layout"), 1, "the layout");
  header.components = static_cast<int>(
      integer(in, numbers(in, in.next("the component count"), 1, "the component count")[0],
              "component count"));
  const std::string ghost = in.next("the ghost width");
  if (ghost.find('(') != std::string::npos) {
    size_t pos = 0;
    std::array<int32_t, 3> g{};
    std::istringstream words(ghost);
    char c;
    if (!(words >> c >> g[0] >> c >> g[1] >> c >> g[2]) || g[0] != g[1] || g[1] != g[2])
      in.bad("ghost widths differ between axes (hv reads equal ones)");
    (void)pos;
    header.ghost = g[0];
  } else {
    header.ghost =
        static_cast<int>(integer(in, numbers(in, ghost, 1, "the ghost width")[0], "ghost width"));
  }
  if (header.components < 1 || header.ghost < 0 || header.ghost > 64)
    in.bad(fmt::format("{} components with {} ghost cells", header.components, header.ghost));
  std::string line = in.next("the box array");
  std::istringstream head(line);
  char paren = 0;
  long long box_count = -1, hash = 0;
  if (!(head >> paren >> box_count >> hash) || paren != '(' || box_count < 1 ||
      box_count > (1 << 24))
    in.bad(fmt::format("'{}' does not open a box array", line));
  std::vector<IndexBox> boxes;
  for (long long b = 0; b < box_count; ++b) {
    line = in.next("a box");
    size_t pos = 0;
    IndexBox box;
    if (!parse_box(line, pos, box)) in.bad(fmt::format("'{}' is not a cell-centred 3-D box", line));
    boxes.push_back(box);
  }
  line = in.next("')' closing the box array");
  if (line.find(')') == std::string::npos) in.bad("the box array holds more boxes than it says");
  const auto fab_count =
      integer(in, numbers(in, in.next("the FAB count"), 1, "the FAB count")[0], "FAB count");
  if (fab_count != box_count)
    in.bad(fmt::format("{} FABs for {} boxes (counts disagree)", fab_count, box_count));
  for (long long f = 0; f < fab_count; ++f) {
    line = in.next("a FabOnDisk line");
    std::istringstream words(line);
    std::string tag, name;
    long long offset = -1;
    if (!(words >> tag >> name >> offset) || tag != "FabOnDisk:" || offset < 0 ||
        name.find('/') != std::string::npos)
      in.bad(fmt::format("'{}' is not 'FabOnDisk: <file> <offset>'", line));
    header.fabs.push_back(
        {boxes[static_cast<size_t>(f)], directory + "/" + name, static_cast<uint64_t>(offset)});
  }
  return header;
}

// One FAB: checks its header against what the MultiFab header says, then reads the wanted
// components of its valid box (component-major, x fastest) as floats.
std::vector<std::vector<float>> read_fab(const FabEntry& fab, const CellHeader& header,
                                         const std::vector<int>& components,
                                         const std::string& where) {
  std::error_code ec;
  const uint64_t file_size = fs::file_size(fab.file, ec);
  if (ec) fail(ExitCode::invalid_input, "{}: missing ({} names it)", fab.file, where);
  if (fab.offset >= file_size)
    fail(ExitCode::invalid_input, "{}: offset {} from {} is past the end ({} bytes; truncated?)",
         fab.file, fab.offset, where, file_size);
  std::ifstream in(fab.file, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(fab.offset));
  std::string line;
  std::getline(in, line);
  const std::string at = fmt::format("{} at offset {}", fab.file, fab.offset);
  if (line.rfind("FAB ", 0) != 0) fail(ExitCode::invalid_input, "{}: no FAB header there", at);
  // "FAB ((8, (64 11 52 0 1 12 0 1023)),(8, (8 7 6 5 4 3 2 1)))((lo) (hi) (t)) ncomp"
  const size_t box_start = line.find(")))");
  if (box_start == std::string::npos)
    fail(ExitCode::invalid_input, "{}: '{}' has no real descriptor", at, line);
  const std::string descriptor = line.substr(4, box_start + 3 - 4);
  int bytes = 0;
  bool big_endian = false;
  if (descriptor == "((8, (64 11 52 0 1 12 0 1023)),(8, (8 7 6 5 4 3 2 1)))") {
    bytes = 8;
  } else if (descriptor == "((8, (64 11 52 0 1 12 0 1023)),(8, (1 2 3 4 5 6 7 8)))") {
    bytes = 8;
    big_endian = true;
  } else if (descriptor == "((8, (32 8 23 0 1 9 0 127)),(4, (4 3 2 1)))") {
    bytes = 4;
  } else if (descriptor == "((8, (32 8 23 0 1 9 0 127)),(4, (1 2 3 4)))") {
    bytes = 4;
    big_endian = true;
  } else {
    fail(ExitCode::invalid_input, "{}: real format {} is not IEEE single or double", at,
         descriptor);
  }
  size_t pos = box_start + 3;
  IndexBox box;
  if (!parse_box(line, pos, box)) fail(ExitCode::invalid_input, "{}: '{}' holds no box", at, line);
  long long ncomp = -1;
  try {
    ncomp = std::stoll(line.substr(pos));
  } catch (const std::exception&) {
  }
  IndexBox grown = fab.box;
  for (int a = 0; a < 3; ++a) {
    grown.lo[a] -= header.ghost;
    grown.hi[a] += header.ghost;
  }
  if (box.lo != grown.lo || box.hi != grown.hi || ncomp != header.components)
    fail(ExitCode::invalid_input,
         "{}: FAB of box ({},{},{})-({},{},{}) with {} components, but {} says "
         "({},{},{})-({},{},{}) "
         "with {} (counts disagree)",
         at, box.lo[0], box.lo[1], box.lo[2], box.hi[0], box.hi[1], box.hi[2], ncomp, where,
         grown.lo[0], grown.lo[1], grown.lo[2], grown.hi[0], grown.hi[1], grown.hi[2],
         header.components);
  const uint64_t data_start = fab.offset + line.size() + 1;
  const uint64_t cells = static_cast<uint64_t>(box.cell_count());
  const uint64_t need =
      data_start + cells * static_cast<uint64_t>(ncomp) * static_cast<uint64_t>(bytes);
  if (need > file_size)
    fail(ExitCode::invalid_input,
         "{}: the FAB needs bytes up to {} but the file has {} (truncated)", at, need, file_size);
  const auto dims = box.cell_dims();
  const auto valid = fab.box.cell_dims();
  std::vector<std::vector<float>> out;
  std::vector<unsigned char> raw(cells * static_cast<uint64_t>(bytes));
  for (int c : components) {
    in.clear();
    in.seekg(static_cast<std::streamoff>(data_start + static_cast<uint64_t>(c) * cells * bytes));
    in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size()));
    if (static_cast<uint64_t>(in.gcount()) != raw.size())
      fail(ExitCode::invalid_input, "{}: short read of component {}", at, c);
    if (big_endian)
      for (uint64_t v = 0; v < cells; ++v)
        std::reverse(raw.begin() + v * bytes, raw.begin() + (v + 1) * bytes);
    std::vector<float> values;
    values.reserve(static_cast<size_t>(fab.box.cell_count()));
    const int g = header.ghost;
    for (int k = 0; k < valid[2]; ++k)
      for (int j = 0; j < valid[1]; ++j)
        for (int i = 0; i < valid[0]; ++i) {
          const uint64_t v =
              (uint64_t(k + g) * dims[1] + uint64_t(j + g)) * dims[0] + uint64_t(i + g);
          if (bytes == 8) {
            double d;
            std::memcpy(&d, raw.data() + v * 8, 8);
            values.push_back(static_cast<float>(d));
          } else {
            float f;
            std::memcpy(&f, raw.data() + v * 4, 4);
            values.push_back(f);
          }
        }
    out.push_back(std::move(values));
  }
  return out;
}

}  // namespace

PlotfileInfo read_plotfile_header(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    fail(ExitCode::invalid_input, "{}: not a directory (an AMReX plotfile is one)", dir);
  TextLines in((fs::path(dir) / "Header").string());
  PlotfileInfo info;
  info.path = dir;
  const std::string version = in.next("the version");
  if (version.rfind("HyperCLaw-V1.1", 0) != 0)
    in.bad(fmt::format("version '{}' is not an AMReX plotfile's (HyperCLaw-V1.1)", version));
  const auto ncomp = integer(
      in, numbers(in, in.next("the variable count"), 1, "the variable count")[0], "variable count");
  if (ncomp < 1 || ncomp > 4096) in.bad(fmt::format("{} variables", ncomp));
  for (int64_t v = 0; v < ncomp; ++v) {
    std::string name = in.next("a variable name");
    while (!name.empty() && name.back() == ' ') name.pop_back();
    if (name.empty()) in.bad("empty variable name");
    info.variables.push_back(name);
  }
  const auto dim = numbers(in, in.next("the dimension"), 1, "the dimension");
  if (dim[0] != 3) in.bad(fmt::format("a {}-D plotfile (hv reads 3-D ones)", dim[0]));
  info.time = numbers(in, in.next("the time"), 1, "the time")[0];
  const auto finest = integer(
      in, numbers(in, in.next("the finest level"), 1, "the finest level")[0], "finest level");
  if (finest < 0 || finest > 30) in.bad(fmt::format("finest level {}", finest));
  const size_t levels = static_cast<size_t>(finest + 1);
  const auto lo = numbers(in, in.next("the problem's lower corner"), 3, "the lower corner");
  const auto hi = numbers(in, in.next("the problem's upper corner"), 3, "the upper corner");
  info.prob_lo = {lo[0], lo[1], lo[2]};
  info.prob_hi = {hi[0], hi[1], hi[2]};
  const auto ratios =
      numbers(in, in.next("the refinement ratios"), levels - 1, "the refinement ratios");
  for (double r : ratios) {
    const int64_t ratio = integer(in, r, "refinement ratio");
    if (ratio < 2 || ratio > 64) in.bad(fmt::format("refinement ratio {} (at least 2)", ratio));
    info.refinement_ratios.push_back(static_cast<int32_t>(ratio));
  }
  const std::string domain_line = in.next("the level domains");
  size_t pos = 0;
  for (size_t l = 0; l < levels; ++l) {
    IndexBox box;
    if (!parse_box(domain_line, pos, box))
      in.bad(fmt::format("level {}'s domain is not a cell-centred 3-D box", l));
    info.domains.push_back(box);
  }
  numbers(in, in.next("the level steps"), levels, "the level steps");
  for (size_t l = 0; l < levels; ++l) {
    const auto h = numbers(in, in.next("a level's cell size"), 3, "the cell size");
    if (!(h[0] > 0 && h[1] > 0 && h[2] > 0))
      in.bad(fmt::format("level {} cell size must be positive", l));
    info.cell_sizes.push_back({h[0], h[1], h[2]});
  }
  for (int a = 0; a < 3; ++a) {
    const double expected = (info.prob_hi[a] - info.prob_lo[a]) / info.domains[0].cell_dims()[a];
    if (!nearly(info.cell_sizes[0][a], expected, expected))
      in.bad(fmt::format(
          "level 0 cell size {} on axis {} disagrees with the problem box and domain ({})",
          info.cell_sizes[0][a], a, expected));
    for (size_t l = 1; l < levels; ++l) {
      const double finer = info.cell_sizes[l - 1][a] / info.refinement_ratios[l - 1];
      if (!nearly(info.cell_sizes[l][a], finer, finer))
        in.bad(fmt::format("level {} cell size {} is not level {}'s divided by the ratio {}", l,
                           info.cell_sizes[l][a], l - 1, info.refinement_ratios[l - 1]));
    }
  }
  const auto coord = numbers(in, in.next("the coordinate system"), 1, "the coordinate system");
  if (coord[0] != 0) in.bad("not Cartesian coordinates (coordinate system 0)");
  numbers(in, in.next("the boundary width"), 1, "the boundary width");
  for (size_t l = 0; l < levels; ++l) {
    const auto head = numbers(in, in.next("a level's grid count"), 3, "the level line");
    if (integer(in, head[0], "level") != static_cast<int64_t>(l))
      in.bad(fmt::format("level {} where level {} should follow", head[0], l));
    const auto grids = integer(in, head[1], "grid count");
    if (grids < 1 || grids > (1 << 24)) in.bad(fmt::format("level {} has {} grids", l, grids));
    numbers(in, in.next("the level's step"), 1, "the level's step");
    PlotfileLevel level;
    const Vec3d h = info.cell_sizes[l];
    for (int64_t g = 0; g < grids; ++g) {
      IndexBox box;
      for (int a = 0; a < 3; ++a) {
        const auto bounds = numbers(in, in.next("a grid's bounds"), 2, "the grid's bounds");
        const double first = (bounds[0] - info.prob_lo[a]) / h[a];
        const double last = (bounds[1] - info.prob_lo[a]) / h[a];
        if (!nearly(first, std::round(first), 1e3) || !nearly(last, std::round(last), 1e3) ||
            std::round(last) <= std::round(first))
          in.bad(fmt::format("grid {} of level {}: bounds {} {} on axis {} are not whole cells", g,
                             l, bounds[0], bounds[1], a));
        box.lo[a] = static_cast<int32_t>(std::round(first));
        box.hi[a] = static_cast<int32_t>(std::round(last)) - 1;
      }
      level.boxes.push_back(box);
    }
    level.cell_prefix = in.next("the level's MultiFab path");
    if (level.cell_prefix.empty() || level.cell_prefix.find("..") != std::string::npos ||
        level.cell_prefix.front() == '/')
      in.bad(fmt::format("'{}' is not a MultiFab path inside the plotfile", level.cell_prefix));
    info.levels.push_back(std::move(level));
  }
  return info;
}

std::vector<FieldInfo> plotfile_fields(const PlotfileInfo& info) {
  std::vector<FieldInfo> out;
  for (const FieldSource& s : group_components(info.variables)) {
    FieldInfo f;
    f.name = s.name;
    f.association = Association::cell;
    f.components = static_cast<int>(s.components.size());
    f.amr = true;
    out.push_back(f);
  }
  return out;
}

AmrHierarchy read_plotfile(const PlotfileInfo& info, const std::vector<std::string>& fields,
                           const std::vector<std::string>& magnitudes) {
  const std::vector<FieldSource> all = group_components(info.variables);
  for (const std::string& field : fields) {
    bool found = false;
    for (const FieldSource& s : all) {
      found = found || s.name == field;
      for (const std::string& m : magnitudes)
        found = found || (field == m + "_magnitude" && s.name == m);
    }
    if (!found)
      fail(ExitCode::invalid_input, "{}: no field '{}' (the plotfile has: {})", info.path, field,
           fmt::join(info.variables, ", "));
  }
  const std::vector<FieldSource> sources = select_sources(all, fields, magnitudes);
  std::vector<int> components;  // variable indices to read, in source order
  for (const FieldSource& s : sources)
    for (const std::string& c : s.components)
      components.push_back(static_cast<int>(
          std::find(info.variables.begin(), info.variables.end(), c) - info.variables.begin()));

  AmrHierarchy amr;
  amr.origin = info.prob_lo;
  amr.spacing = info.cell_sizes[0];
  amr.refinement_ratios = info.refinement_ratios;
  struct Job {
    int32_t level;
    FabEntry fab;
    const CellHeader* header;
    std::string where;
  };
  std::vector<CellHeader> headers(info.levels.size());
  std::vector<Job> jobs;
  for (size_t l = 0; l < info.levels.size(); ++l) {
    const PlotfileLevel& level = info.levels[l];
    const fs::path header_path = fs::path(info.path) / (level.cell_prefix + "_H");
    headers[l] = read_cell_header(header_path.string(), header_path.parent_path().string());
    const CellHeader& header = headers[l];
    if (header.components != static_cast<int>(info.variables.size()))
      fail(ExitCode::invalid_input,
           "{}: {} components but the Header names {} variables (counts disagree)",
           header_path.string(), header.components, info.variables.size());
    if (header.fabs.size() != level.boxes.size())
      fail(ExitCode::invalid_input,
           "{}: {} boxes but the Header lists {} grids on level {} (counts disagree)",
           header_path.string(), header.fabs.size(), level.boxes.size(), l);
    for (size_t b = 0; b < header.fabs.size(); ++b) {
      const IndexBox& box = header.fabs[b].box;
      if (box.lo != level.boxes[b].lo || box.hi != level.boxes[b].hi)
        fail(ExitCode::invalid_input,
             "{}: box {} is ({},{},{})-({},{},{}) but the Header's bounds give "
             "({},{},{})-({},{},{})",
             header_path.string(), b, box.lo[0], box.lo[1], box.lo[2], box.hi[0], box.hi[1],
             box.hi[2], level.boxes[b].lo[0], level.boxes[b].lo[1], level.boxes[b].lo[2],
             level.boxes[b].hi[0], level.boxes[b].hi[1], level.boxes[b].hi[2]);
      if (!info.domains[l].contains(box))
        fail(ExitCode::invalid_input, "{}: box {} lies outside level {}'s domain",
             header_path.string(), b, l);
      jobs.push_back({static_cast<int32_t>(l), header.fabs[b], &headers[l],
                      fmt::format("{} box {}", header_path.string(), b)});
    }
  }
  amr.patches.resize(jobs.size());
  std::mutex error_mutex;
  std::string first_error;
  parallel_for(0, static_cast<int64_t>(jobs.size()), [&](int64_t i) {
    const Job& job = jobs[static_cast<size_t>(i)];
    try {
      std::vector<std::vector<float>> values =
          read_fab(job.fab, *job.header, components, job.where);
      AmrPatch& patch = amr.patches[static_cast<size_t>(i)];
      patch.level = job.level;
      patch.box = job.fab.box;
      size_t next = 0;
      for (const FieldSource& s : sources) {
        DataArray array;
        array.name = s.name;
        array.association = Association::cell;
        array.components = static_cast<int>(s.components.size());
        const size_t cells = values[next].size();
        array.values.resize(cells * s.components.size());
        for (size_t c = 0; c < s.components.size(); ++c)
          for (size_t v = 0; v < cells; ++v)
            array.values[v * s.components.size() + c] = values[next + c][v];
        next += s.components.size();
        patch.arrays.push_back(std::move(array));
      }
    } catch (const Error& e) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (first_error.empty()) first_error = e.what();
    }
  });
  if (!first_error.empty()) throw Error(ExitCode::invalid_input, first_error);
  for (AmrPatch& patch : amr.patches) add_magnitudes(patch.arrays, magnitudes, info.path);
  for (AmrPatch& patch : amr.patches) keep_fields(patch.arrays, fields);
  HybridStep single;
  single.amr = std::move(amr);
  require_valid(single, info.path);
  return std::move(single.amr);
}

}  // namespace hv
