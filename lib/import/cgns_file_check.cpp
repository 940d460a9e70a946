#include "import/cgns_file_check.h"

#include <cgns_io.h>
#include <cgnslib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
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

// The tables of an ADF file, checked the way the CGNS library's ADF code will read them
// (ADF_internals of CGNS 3 and 4; the layout is public in its header): the library allocates
// a node's sub-node table from the count in the node's header (`entries_for_sub_nodes`), then
// reads as many entries as the table's own chunk length holds, and lists `num_sub_nodes` of
// them; a data chunk table likewise. A file whose counts disagree overruns the library's heap
// buffer (found by fuzzing), so every node reachable from the root is checked first: its
// header tags, num_sub_nodes <= the entries its table holds <= entries_for_sub_nodes, the
// tables' tags, and that everything lies inside the file.
class AdfCheck {
 public:
  AdfCheck(std::ifstream& in, const std::string& path, uint64_t size)
      : in_(in), path_(path), size_(size) {}

  void run() {
    const std::string header = read(0, kFileHeader, "the file header");
    // Version A (what CGNS writes) stores every number and disk pointer as ASCII hex; the
    // library reads other versions' pointers as binary, a layout hv does not check.
    if (header[25] != 'A')
      fail(ExitCode::invalid_input,
           "{}: ADF database version '{}' (byte 25), hv reads version A (what the CGNS library "
           "writes)",
           path_, header.substr(25, 6));
    if (header.compare(4, 12, "ADF Database") != 0 || header.compare(130, 4, "AdF4") != 0 ||
        header.compare(182, 4, "AdF5") != 0)
      fail(ExitCode::invalid_input, "{}: corrupt ADF file header (its tags are not in place)",
           path_);
    std::vector<uint64_t> pending = {pointer(header, 134, "the root node pointer", "/")};
    std::vector<std::string> paths = {""};
    std::set<uint64_t> seen;
    while (!pending.empty()) {
      const uint64_t at = pending.back();
      const std::string where = paths.back();
      pending.pop_back();
      paths.pop_back();
      // A node reached twice is a cycle or a shared child: the library would walk it again.
      if (!seen.insert(at).second) bad(where, at, "is reached twice (a cycle in the node tree)");
      node(at, where, pending, paths);
    }
  }

 private:
  static constexpr uint64_t kBlock = 4096;          // DISK_BLOCK_SIZE
  static constexpr size_t kFileHeader = 186;        // FILE_HEADER_SIZE
  static constexpr size_t kNodeHeader = 246;        // NODE_HEADER_SIZE
  static constexpr size_t kTagPointer = 4 + 12;     // TAG_SIZE + DISK_POINTER_SIZE
  static constexpr size_t kSubNodeEntry = 32 + 12;  // ADF_NAME_LENGTH + DISK_POINTER_SIZE
  static constexpr size_t kDataChunkEntry = 2 * 12;

  std::string read(uint64_t at, uint64_t count, const std::string& what) {
    if (at > size_ || count > size_ - at)
      fail(ExitCode::invalid_input,
           "{}: {} ({} bytes at byte {}) lies past the end of the ADF file ({} bytes); the file "
           "is truncated or corrupt",
           path_, what, count, at, size_);
    std::string bytes(static_cast<size_t>(count), '\0');
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(at));
    in_.read(bytes.data(), static_cast<std::streamsize>(count));
    if (static_cast<uint64_t>(in_.gcount()) != count)
      fail(ExitCode::invalid_input, "{}: cannot read {} at byte {}", path_, what, at);
    return bytes;
  }

  bool hex(const std::string& bytes, size_t at, size_t digits, uint64_t& value) const {
    value = 0;
    for (size_t i = at; i < at + digits; ++i) {
      const char c = bytes[i];
      int v = 0;
      if (c >= '0' && c <= '9')
        v = c - '0';
      else if (c >= 'A' && c <= 'F')
        v = c - 'A' + 10;
      else if (c >= 'a' && c <= 'f')
        v = c - 'a' + 10;
      else
        return false;
      value = value * 16 + static_cast<uint64_t>(v);
    }
    return true;
  }

  uint64_t count(const std::string& header, size_t at, const std::string& where, uint64_t node,
                 const char* what) {
    uint64_t value = 0;
    if (!hex(header, at, 8, value)) bad(where, node, fmt::format("{} is not a hex count", what));
    return value;
  }

  // A disk pointer: 8 hex digits of block, 4 of offset within it (at most one block).
  uint64_t pointer(const std::string& bytes, size_t at, const char* what, const std::string& where,
                   uint64_t node = 0) {
    uint64_t block = 0, offset = 0;
    if (!hex(bytes, at, 8, block) || !hex(bytes, at + 8, 4, offset) || offset > kBlock)
      bad(where, node, fmt::format("{} '{}' is not a disk pointer", what, bytes.substr(at, 12)));
    return block * kBlock + offset;
  }

  [[noreturn]] void bad(const std::string& where, uint64_t at, const std::string& what) const {
    fail(ExitCode::invalid_input,
         "{}: ADF node {} (header at byte {}) {}; the file is corrupt or crafted, and the CGNS "
         "library would overrun its buffers on it",
         path_, where.empty() ? "/" : where, at, what);
  }

  // The table a node header points to at `field`: it must open with `tag` and a pointer to
  // its end tag that does not precede it. Returns where it starts and where its end tag is.
  std::pair<uint64_t, uint64_t> table_at(const std::string& header, size_t field, const char* tag,
                                         const char* what, const std::string& where, uint64_t at) {
    const uint64_t table = pointer(header, field, what, where, at);
    const std::string head = read(table, kTagPointer, what);
    if (head.compare(0, 4, tag) != 0)
      bad(where, at, fmt::format("points to no {} ({})", what, tag));
    const uint64_t end = pointer(head, 4, what, where, at);
    if (end < table + kTagPointer)
      bad(where, at, fmt::format("has a {} that ends before it starts", what));
    return {table, end};
  }

  void node(uint64_t at, const std::string& where, std::vector<uint64_t>& pending,
            std::vector<std::string>& paths) {
    const std::string header = read(at, kNodeHeader, "a node header");
    if (header.compare(0, 4, "NoDe") != 0 || header.compare(kNodeHeader - 4, 4, "TaiL") != 0)
      bad(where, at, "has no NoDe/TaiL tags");
    const uint64_t children = count(header, 68, where, at, "num_sub_nodes");
    const uint64_t entries = count(header, 76, where, at, "entries_for_sub_nodes");
    if (children > entries)
      bad(where, at,
          fmt::format("lists {} children but has room for {} (num_sub_nodes > "
                      "entries_for_sub_nodes)",
                      children, entries));
    if (entries > 0) {
      const auto [table, end] = table_at(header, 84, "SNTb", "sub-node table", where, at);
      // The library's count: the chunk's length over the entry size (integer division).
      const uint64_t held = (end - table) / kSubNodeEntry;
      if (held > entries || held < children)
        bad(where, at,
            fmt::format("has a sub-node table of {} entries where its header says {} (room) and "
                        "{} (children)",
                        held, entries, children));
      const std::string body =
          read(table + kTagPointer, end - table - kTagPointer + 4, "a sub-node table");
      if (body.compare(body.size() - 4, 4, "snTE") != 0)
        bad(where, at, "has a sub-node table without its end tag (snTE)");
      for (uint64_t i = 0; i < children; ++i) {
        const size_t e = static_cast<size_t>(i * kSubNodeEntry);
        const std::string name = body.substr(e, 32);
        const size_t last = name.find_last_not_of(' ');
        const std::string child_path =
            where + "/" + (last == std::string::npos ? std::string() : name.substr(0, last + 1));
        pending.push_back(pointer(body, e + 32, "a child pointer", where, at));
        paths.push_back(child_path);
      }
    }
    uint64_t chunks = 0;
    if (!hex(header, 226, 4, chunks)) bad(where, at, "number_of_data_chunks is not a hex count");
    if (chunks == 1) {
      // One data chunk: the library copies all of it into a buffer of the node's declared
      // size (dimensions x the data type's size), so the chunk must not be longer.
      const std::string type = header.substr(96, 2);
      const uint64_t size = type == "C1" || type == "B1"                                   ? 1
                            : type == "I4" || type == "U4" || type == "R4"                 ? 4
                            : type == "I8" || type == "U8" || type == "R8" || type == "X4" ? 8
                            : type == "X8"                                                 ? 16
                                                                                           : 0;
      uint64_t rank = 0;
      if (size > 0 && header.compare(98, 30, std::string(30, ' ')) == 0 &&
          hex(header, 128, 2, rank) && rank >= 1 && rank <= 12) {
        uint64_t declared = size;
        for (uint64_t d = 0; d < rank; ++d) {
          uint64_t extent = 0;
          if (!hex(header, static_cast<size_t>(130 + 8 * d), 8, extent))
            bad(where, at, "has a dimension that is not a hex count");
          declared = extent != 0 && declared > size_ / extent ? size_ + 1 : declared * extent;
        }
        const auto [chunk, end] = table_at(header, 230, "DaTa", "data chunk", where, at);
        const uint64_t held = end - chunk - kTagPointer;
        if (held > declared)
          bad(where, at,
              fmt::format("has a data chunk of {} bytes where its {} dimensions of type {} "
                          "declare {}",
                          held, rank, type, declared));
      }
    }
    if (chunks > 1) {
      const auto [table, end] = table_at(header, 230, "DCtb", "data chunk table", where, at);
      const uint64_t held = (end - table - kTagPointer) / kDataChunkEntry;
      if (held > chunks)
        bad(where, at,
            fmt::format("has a data chunk table of {} entries where its header says {}", held,
                        chunks));
      if (read(end, 4, "a data chunk table's end tag") != "dcTE")
        bad(where, at, "has a data chunk table without its end tag (dcTE)");
    }
  }

  std::ifstream& in_;
  const std::string& path_;
  uint64_t size_;
};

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
  if (std::string(adf, static_cast<size_t>(in.gcount())).find("ADF Database") !=
      std::string::npos) {
    AdfCheck(in, path, size).run();
    return;
  }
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
    std::error_code ec;
    file_size_ = std::filesystem::file_size(path, ec);
    if (cgio_open_file(path.c_str(), CGIO_MODE_READ, CGIO_FILE_NONE, &cgio_) != CG_OK)
      fail(ExitCode::invalid_input, "{}: the CGNS library cannot open the file", path);
  }

  // The most bytes of data a node of this file may declare: HDF5 stores a dataset's declared
  // size without its data when it was never written (and may deflate it, at most 1032:1),
  // and hv allocates what the nodes declare before the library copies the data in.
  uint64_t data_bound() const { return 1032 * file_size_ + (uint64_t(1) << 20); }

  // Every node below `n` (links to other files excepted: their data is not in this file):
  // declared elements times the data type's size within data_bound().
  void check_sizes(const Node& n, int depth) {
    if (depth > 64) bad(n.path, "lies more than 64 levels deep (a cycle of links?)");
    for (const Node& child : children(n)) {
      int link = 0;
      if (cgio_is_link(cgio_, child.id, &link) != CG_OK) bad(child.path, "cannot read the node");
      if (link > 0) continue;
      const std::string type = data_type(child);
      const int size = type == "C1" || type == "B1"                                   ? 1
                       : type == "I4" || type == "U4" || type == "R4"                 ? 4
                       : type == "I8" || type == "U8" || type == "R8" || type == "X4" ? 8
                       : type == "X8"                                                 ? 16
                                                                                      : 0;
      if (size > 0) {
        const int64_t count = element_count(child);
        if (uint64_t(count) > data_bound() / uint64_t(size))
          bad(child.path, fmt::format("declares {} values of type {} in a file of {} bytes (more "
                                      "than its data can hold)",
                                      count, type, file_size_));
      }
      check_sizes(child, depth + 1);
    }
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
    // hv sizes the mesh by these counts: three coordinates of at least 4 bytes per vertex and
    // at least 4 vertex ids of 4 bytes per cell must fit what the file can hold.
    if (uint64_t(vertices) > data_bound() / 12 || uint64_t(cells) > data_bound() / 16)
      bad(zone.path, fmt::format("the zone's size declares {} vertices and {} cells, more than "
                                 "a file of {} bytes can hold",
                                 vertices, cells, file_size_));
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
  uint64_t file_size_ = 0;
  int cgio_ = -1;
};

}  // namespace

void scan_cgns_tree(const std::string& path) {
  TreeScan scan(path);
  scan.check_sizes(scan.root(), 0);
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
