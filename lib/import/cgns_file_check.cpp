#include "import/cgns_file_check.h"

#include <cgns_io.h>
#include <cgnslib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/error.h"

namespace hv {

namespace {

constexpr std::array<unsigned char, 8> kHdf5Signature = {0x89, 'H',  'D',  'F',
                                                         '\r', '\n', 0x1a, '\n'};

uint64_t little_endian(const unsigned char* bytes, int size) {
  uint64_t value = 0;
  for (int i = size - 1; i >= 0; --i) value = (value << 8) | bytes[i];
  return value;
}

// The end-of-file address the HDF5 superblock at `offset` declares (relative to the base
// address), or 0 when the superblock version is one hv does not know (HDF5 then decides).
uint64_t hdf5_declared_end(std::ifstream& in, uint64_t offset, uint64_t* base_address) {
  unsigned char head[128] = {};
  in.clear();
  in.seekg(static_cast<std::streamoff>(offset));
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  const std::streamsize got = in.gcount();
  const int version = head[8];
  if (version == 0 || version == 1) {
    // signature 8, versions 4 bytes, reserved 1, offset size, length size, reserved 1,
    // K values 4, flags 4, [v1: 4 more], then base, free-space, end-of-file addresses.
    const int offset_size = head[13];
    const int start = version == 0 ? 24 : 28;
    if ((offset_size != 4 && offset_size != 8) || got < start + 3 * offset_size) return 0;
    *base_address = little_endian(head + start, offset_size);
    return little_endian(head + start + 2 * offset_size, offset_size);
  }
  if (version == 2 || version == 3) {
    // signature 8, version 1, offset size 1, length size 1, flags 1, then base, extension,
    // end-of-file addresses.
    const int offset_size = head[9];
    if ((offset_size != 4 && offset_size != 8) || got < 12 + 3 * offset_size) return 0;
    *base_address = little_endian(head + 12, offset_size);
    return little_endian(head + 12 + 2 * offset_size, offset_size);
  }
  return 0;
}

}  // namespace

void check_cgns_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ExitCode::invalid_input, "{}: no such CGNS file", path);
  if (!fs::is_regular_file(path, ec))
    fail(ExitCode::invalid_input, "{}: not a regular file (a CGNS file was expected)", path);
  const uint64_t size = fs::file_size(path, ec);
  if (ec || size == 0) fail(ExitCode::invalid_input, "{}: the CGNS file is empty", path);
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ExitCode::invalid_input, "{}: cannot open the CGNS file for reading", path);

  // HDF5 looks for its signature at 0, 512, 1024, 2048, ... (a user block may come first).
  for (uint64_t offset = 0; offset + kHdf5Signature.size() <= size;
       offset = offset == 0 ? 512 : offset * 2) {
    std::array<unsigned char, 8> signature{};
    in.clear();
    in.seekg(static_cast<std::streamoff>(offset));
    in.read(reinterpret_cast<char*>(signature.data()), signature.size());
    if (signature != kHdf5Signature) continue;
    uint64_t base = 0;
    const uint64_t end = hdf5_declared_end(in, offset, &base);
    if (end != 0 && base + end > size)
      fail(ExitCode::invalid_input,
           "{}: truncated: the file has {} bytes but its HDF5 superblock says {} (an incomplete "
           "copy or an interrupted write)",
           path, size, base + end);
    return;
  }
  // The ADF format (CGNS before HDF5) opens with a "@(#)ADF Database" what-string.
  char adf[32] = {};
  in.clear();
  in.seekg(0);
  in.read(adf, sizeof(adf));
  if (std::string(adf, static_cast<size_t>(in.gcount())).find("ADF Database") != std::string::npos)
    return;
  fail(ExitCode::invalid_input,
       "{}: not a CGNS file (neither the HDF5 signature nor an ADF header is there)", path);
}

namespace {

struct Node {
  double id = 0;
  std::string name, label, path;
};

class TreeScan {
 public:
  explicit TreeScan(const std::string& path) : path_(path) {
    if (cgio_open_file(path.c_str(), CGIO_MODE_READ, CGIO_FILE_NONE, &cgio_) != CG_OK)
      fail(ExitCode::invalid_input, "{}: the CGNS library cannot open the file", path);
  }
  ~TreeScan() { cgio_close_file(cgio_); }

  Node root() {
    Node n;
    if (cgio_get_root_id(cgio_, &n.id) != CG_OK) bad("/", "cannot read the root node");
    return n;
  }
  std::vector<Node> children(const Node& parent) {
    int count = 0;
    if (cgio_number_children(cgio_, parent.id, &count) != CG_OK || count < 0)
      bad(parent.path, "cannot list the node's children");
    std::vector<double> ids(static_cast<size_t>(count));
    int got = 0;
    if (count > 0 && cgio_children_ids(cgio_, parent.id, 1, count, &got, ids.data()) != CG_OK)
      bad(parent.path, "cannot list the node's children");
    std::vector<Node> out;
    for (int i = 0; i < got; ++i) {
      Node n;
      n.id = ids[static_cast<size_t>(i)];
      char name[CGIO_MAX_NAME_LENGTH + 1] = {}, label[CGIO_MAX_LABEL_LENGTH + 1] = {};
      if (cgio_get_name(cgio_, n.id, name) != CG_OK || cgio_get_label(cgio_, n.id, label) != CG_OK)
        bad(parent.path, "cannot read a child's name");
      n.name = name;
      n.label = label;
      n.path = parent.path + "/" + n.name;
      out.push_back(n);
    }
    return out;
  }
  int64_t element_count(const Node& n) {
    int rank = 0;
    cgsize_t dims[CGIO_MAX_DIMENSIONS] = {};
    if (cgio_get_dimensions(cgio_, n.id, &rank, dims) != CG_OK || rank < 0 ||
        rank > CGIO_MAX_DIMENSIONS)
      bad(n.path, "cannot read the node's dimensions");
    int64_t count = rank == 0 ? 0 : 1;
    for (int d = 0; d < rank; ++d) {
      if (dims[d] < 0) bad(n.path, "has a negative dimension");
      // Saturated: a count this large is refused by every caller, and never overflows.
      count =
          dims[d] != 0 && count > (int64_t(1) << 48) / dims[d] ? int64_t(1) << 48 : count * dims[d];
    }
    return count;
  }
  std::string text(const Node& n) {
    const int64_t count = element_count(n);
    if (count < 0 || count > 256) return {};
    if (data_type(n) != "C1") return {};
    std::string out(static_cast<size_t>(count), '\0');
    if (count > 0 && cgio_read_all_data(cgio_, n.id, out.data()) != CG_OK) return {};
    return std::string(out.c_str());
  }
  // The zone's vertex and cell counts from its size array ([index dimension, 3], I4 or I8).
  std::pair<int64_t, int64_t> zone_counts(const Node& zone) {
    int rank = 0;
    cgsize_t dims[CGIO_MAX_DIMENSIONS] = {};
    if (cgio_get_dimensions(cgio_, zone.id, &rank, dims) != CG_OK || rank != 2 || dims[1] != 3 ||
        dims[0] < 1 || dims[0] > 3)
      bad(zone.path, "the zone's size is not an [index dimension, 3] array");
    const std::vector<int64_t> size =
        integers(zone, static_cast<size_t>(dims[0] * 3), "cannot read the zone's size");
    // Counts past 2^40 are no mesh hv can hold; the bound keeps the products from overflowing.
    constexpr int64_t kLargest = int64_t(1) << 40;
    int64_t vertices = 1, cells = 1;
    for (int64_t d = 0; d < dims[0]; ++d) {
      const int64_t v = size[static_cast<size_t>(d)], c = size[static_cast<size_t>(dims[0] + d)];
      if (v < 0 || c < 0 || v > kLargest || c > kLargest)
        bad(zone.path, fmt::format("the zone's size holds an implausible count ({} or {})", v, c));
      vertices = std::min(vertices * v, kLargest);
      cells = std::min(cells * c, kLargest);
    }
    return {vertices, cells};
  }
  int64_t integer(const Node& n) {
    if (element_count(n) != 1) bad(n.path, "is not a single integer");
    return integers(n, 1, "cannot read the value").front();
  }
  std::string data_type(const Node& n) {
    // CGIO_MAX_DATATYPE_LENGTH is 2, but an ADF file's data-type field is 32 characters and
    // the library copies what the file holds there, unterminated when full (a fuzzed ADF file
    // overran a buffer of 3); the buffer takes the whole field and the text is cut at 32.
    char type[64] = {};
    if (cgio_get_data_type(cgio_, n.id, type) != CG_OK) return {};
    return std::string(type, strnlen(type, 32));
  }
  // `count` integers of an I4 or I8 node (`count` its element count), read in the node's own
  // type: the library converts types for HDF5 files only (for ADF it refuses).
  std::vector<int64_t> integers(const Node& n, size_t count, const char* what) {
    const std::string type = data_type(n);
    std::vector<int64_t> values(count);
    if (type == "I8") {
      if (cgio_read_all_data(cgio_, n.id, values.data()) != CG_OK) bad(n.path, what);
    } else if (type == "I4") {
      std::vector<int32_t> narrow(count);
      if (cgio_read_all_data(cgio_, n.id, narrow.data()) != CG_OK) bad(n.path, what);
      std::copy(narrow.begin(), narrow.end(), values.begin());
    } else {
      bad(n.path, fmt::format("{}: data type '{}', not I4 or I8", what, type));
    }
    return values;
  }
  [[noreturn]] void bad(const std::string& node, const std::string& what) const {
    fail(ExitCode::invalid_input, "{}: {}: {}", path_, node.empty() ? "/" : node, what);
  }

 private:
  std::string path_;
  int cgio_ = -1;
};

}  // namespace

void scan_cgns_tree(const std::string& path) {
  TreeScan scan(path);
  for (const Node& base : scan.children(scan.root())) {
    if (base.label != "CGNSBase_t") continue;
    for (const Node& node : scan.children(base)) {
      if (node.label == "BaseIterativeData_t") {
        const int64_t steps = scan.integer(node);
        for (const Node& array : scan.children(node))
          if ((array.name == "TimeValues" || array.name == "IterationValues") &&
              scan.element_count(array) != steps)
            scan.bad(array.path,
                     fmt::format("holds {} values where {} are needed (NumberOfSteps of {}; "
                                 "counts disagree)",
                                 scan.element_count(array), steps, node.path));
      }
      if (node.label != "Zone_t") continue;
      const auto [vertices, cells] = scan.zone_counts(node);
      for (const Node& part : scan.children(node)) {
        if (part.label != "FlowSolution_t" && part.label != "GridCoordinates_t") continue;
        const std::vector<Node> children = scan.children(part);
        bool cell_centred = false, rind = false;
        for (const Node& child : children) {
          rind = rind || child.label == "Rind_t" || child.label == "IndexArray_t" ||
                 child.label == "IndexRange_t";  // rind planes or a point set: sized otherwise
          if (child.label != "GridLocation_t") continue;
          const std::string location = scan.text(child);
          if (location != "Vertex" && location != "CellCenter")
            scan.bad(part.path,
                     fmt::format("GridLocation {}: hv reads Vertex and CellCenter solutions",
                                 location.empty() ? "(unreadable)" : location));
          cell_centred = location == "CellCenter";
        }
        if (rind) continue;
        const int64_t expected = cell_centred ? cells : vertices;
        for (const Node& array : children)
          if (array.label == "DataArray_t" && scan.element_count(array) != expected)
            scan.bad(array.path,
                     fmt::format("holds {} values but the zone has {} {} (counts disagree)",
                                 scan.element_count(array), expected,
                                 cell_centred ? "cells" : "vertices"));
      }
    }
  }
}

}  // namespace hv
