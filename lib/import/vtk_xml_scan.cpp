#include "import/vtk_xml_scan.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

#include <lz4.h>
#include <lzma.h>
#include <zlib.h>

#include "core/error.h"

namespace hv {

const std::string* XmlTag::find(const std::string& key) const {
  auto it = attributes.find(key);
  return it == attributes.end() ? nullptr : &it->second;
}

const std::string& XmlTag::require(const std::string& key, const std::string& path) const {
  const std::string* value = find(key);
  if (value == nullptr)
    fail(ExitCode::invalid_input, "{}:{}: <{}> has no '{}' attribute", path, line, name, key);
  return *value;
}

std::string directory_of(const std::string& path) {
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

std::string join_path(const std::string& directory, const std::string& name) {
  if (!name.empty() && name[0] == '/') return name;
  return directory + name;
}

int vtk_xml_type_size(const std::string& type) {
  if (type == "Int8" || type == "UInt8") return 1;
  if (type == "Int16" || type == "UInt16") return 2;
  if (type == "Int32" || type == "UInt32" || type == "Float32") return 4;
  if (type == "Int64" || type == "UInt64" || type == "Float64") return 8;
  return 0;
}

namespace {

// Largest markup prefix read before giving up on finding the appended data: files with inline
// data are read whole, but only when they are of a size one would inline.
constexpr uint64_t kFirstRead = uint64_t(1) << 20;

std::string read_range(std::ifstream& in, uint64_t offset, uint64_t size) {
  std::string bytes(size, '\0');
  in.clear();
  in.seekg(static_cast<std::streamoff>(offset));
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  bytes.resize(static_cast<size_t>(in.gcount()));
  return bytes;
}

std::string decode_entities(const std::string& raw) {
  if (raw.find('&') == std::string::npos) return raw;
  std::string out;
  for (size_t i = 0; i < raw.size(); ++i) {
    if (raw[i] != '&') {
      out += raw[i];
      continue;
    }
    static const std::pair<const char*, char> kEntities[] = {
        {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
    bool matched = false;
    for (const auto& [entity, ch] : kEntities) {
      const size_t len = std::strlen(entity);
      if (raw.compare(i, len, entity) == 0) {
        out += ch;
        i += len - 1;
        matched = true;
        break;
      }
    }
    if (!matched) out += '&';
  }
  return out;
}

bool is_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == ':' ||
         c == '.';
}

// Tokenizes the markup in `text`. Returns false when a tag runs past the end of the text (the
// caller reads more and tries again). Stops after the '_' that opens raw appended data.
class MarkupParser {
 public:
  MarkupParser(const std::string& text, VtkXmlFile& file) : text_(text), file_(file) {}

  bool run() {
    size_t pos = 0;
    int line = 1;
    while (true) {
      const size_t lt = text_.find('<', pos);
      if (lt == std::string::npos) return true;
      line += static_cast<int>(std::count(text_.begin() + static_cast<std::ptrdiff_t>(pos),
                                          text_.begin() + static_cast<std::ptrdiff_t>(lt), '\n'));
      size_t end = 0;
      if (text_.compare(lt, 4, "<!--") == 0) {
        end = text_.find("-->", lt);
        if (end == std::string::npos) return false;
        end += 3;
      } else if (text_.compare(lt, 2, "<?") == 0 || text_.compare(lt, 2, "<!") == 0) {
        end = text_.find('>', lt);
        if (end == std::string::npos) return false;
        end += 1;
      } else {
        XmlTag tag;
        tag.line = line;
        if (!parse_tag(lt, tag, end)) return false;
        tag.begin = lt;
        tag.end = end;
        const bool appended_start = !tag.closing && tag.name == "AppendedData";
        push(tag);
        if (appended_start) {
          const size_t underscore = text_.find('_', end);
          if (underscore == std::string::npos) return false;
          file_.has_appended = true;
          file_.appended_begin = underscore + 1;
          return true;
        }
      }
      line += static_cast<int>(std::count(text_.begin() + static_cast<std::ptrdiff_t>(lt),
                                          text_.begin() + static_cast<std::ptrdiff_t>(end), '\n'));
      pos = end;
    }
  }

  const std::vector<std::string>& open() const { return open_; }
  const std::vector<int>& open_lines() const { return open_lines_; }

 private:
  bool parse_tag(size_t lt, XmlTag& tag, size_t& end) {
    size_t i = lt + 1;
    if (i < text_.size() && text_[i] == '/') {
      tag.closing = true;
      ++i;
    }
    const size_t name_begin = i;
    while (i < text_.size() && is_name_char(text_[i])) ++i;
    if (i >= text_.size()) return false;
    tag.name = text_.substr(name_begin, i - name_begin);
    if (tag.name.empty())
      fail(ExitCode::invalid_input, "{}:{}: malformed XML (a '<' starts no tag)", file_.path,
           tag.line);
    while (true) {
      while (i < text_.size() && std::isspace(static_cast<unsigned char>(text_[i]))) ++i;
      if (i >= text_.size()) return false;
      if (text_[i] == '>') {
        end = i + 1;
        return true;
      }
      if (text_[i] == '/') {
        if (i + 1 >= text_.size()) return false;
        if (text_[i + 1] != '>') break;
        tag.self_closing = true;
        end = i + 2;
        return true;
      }
      const size_t key_begin = i;
      while (i < text_.size() && is_name_char(text_[i])) ++i;
      if (i >= text_.size()) return false;
      const std::string key = text_.substr(key_begin, i - key_begin);
      while (i < text_.size() && std::isspace(static_cast<unsigned char>(text_[i]))) ++i;
      if (i >= text_.size()) return false;
      if (key.empty() || text_[i] != '=') break;
      ++i;
      while (i < text_.size() && std::isspace(static_cast<unsigned char>(text_[i]))) ++i;
      if (i >= text_.size()) return false;
      const char quote = text_[i];
      if (quote != '"' && quote != '\'') break;
      const size_t close = text_.find(quote, i + 1);
      if (close == std::string::npos) return false;
      tag.attributes[key] = decode_entities(text_.substr(i + 1, close - i - 1));
      i = close + 1;
    }
    fail(ExitCode::invalid_input, "{}:{}: malformed XML in <{}>", file_.path, tag.line, tag.name);
  }

  void push(XmlTag& tag) {
    tag.depth = static_cast<int>(open_.size());
    if (tag.closing) {
      if (open_.empty() || open_.back() != tag.name)
        fail(ExitCode::invalid_input, "{}:{}: </{}> does not close {}", file_.path, tag.line,
             tag.name, open_.empty() ? std::string("any element") : "<" + open_.back() + ">");
      open_.pop_back();
      open_lines_.pop_back();
      tag.depth = static_cast<int>(open_.size());
    } else if (!tag.self_closing) {
      open_.push_back(tag.name);
      open_lines_.push_back(tag.line);
    }
    file_.tags.push_back(std::move(tag));
  }

  const std::string& text_;
  VtkXmlFile& file_;
  std::vector<std::string> open_;
  std::vector<int> open_lines_;
};

std::string decode_base64(const std::string& text, const std::string& where) {
  auto value = [&](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    if (c == '=') return 0;
    fail(ExitCode::invalid_input, "{}: corrupt base64 data (byte {:#04x})", where,
         static_cast<unsigned char>(c));
  };
  std::string out;
  for (size_t i = 0; i + 3 < text.size(); i += 4) {
    const uint32_t v = (uint32_t(value(text[i])) << 18) | (uint32_t(value(text[i + 1])) << 12) |
                       (uint32_t(value(text[i + 2])) << 6) | uint32_t(value(text[i + 3]));
    out += static_cast<char>((v >> 16) & 0xff);
    out += static_cast<char>((v >> 8) & 0xff);
    out += static_cast<char>(v & 0xff);
  }
  return out;
}

uint64_t read_word(const std::string& bytes, size_t at, int size, bool little_endian) {
  uint64_t value = 0;
  for (int b = 0; b < size; ++b) {
    const int shift = little_endian ? 8 * b : 8 * (size - 1 - b);
    value |= uint64_t(static_cast<unsigned char>(bytes[at + static_cast<size_t>(b)])) << shift;
  }
  return value;
}

bool parse_u64(const std::string& text, uint64_t& value) {
  std::istringstream in(text);
  long long v = -1;
  if (!(in >> v) || v < 0) return false;
  value = static_cast<uint64_t>(v);
  return true;
}

// Point and cell counts of a Piece: NumberOfPoints/NumberOfCells, or an image Extent.
struct PieceCounts {
  bool known_points = false, known_cells = false;
  uint64_t points = 0, cells = 0;
};

PieceCounts piece_counts(const XmlTag& piece, const std::string& path) {
  PieceCounts counts;
  if (const std::string* p = piece.find("NumberOfPoints")) {
    if (!parse_u64(*p, counts.points))
      fail(ExitCode::invalid_input, "{}:{}: NumberOfPoints '{}' is not a count", path, piece.line,
           *p);
    counts.known_points = true;
  }
  if (const std::string* c = piece.find("NumberOfCells")) {
    if (!parse_u64(*c, counts.cells))
      fail(ExitCode::invalid_input, "{}:{}: NumberOfCells '{}' is not a count", path, piece.line,
           *c);
    counts.known_cells = true;
  }
  if (const std::string* e = piece.find("Extent")) {
    std::istringstream in(*e);
    long long ext[6];
    for (long long& v : ext)
      if (!(in >> v))
        fail(ExitCode::invalid_input, "{}:{}: Extent '{}' needs six integers", path, piece.line,
             *e);
    counts.points = counts.cells = 1;
    for (int a = 0; a < 3; ++a) {
      const long long n = ext[2 * a + 1] - ext[2 * a] + 1;
      if (n < 1 || n > (1 << 24))
        fail(ExitCode::invalid_input, "{}:{}: Extent '{}' is empty or implausible", path,
             piece.line, *e);
      counts.points *= static_cast<uint64_t>(n);
      counts.cells *= static_cast<uint64_t>(std::max(n - 1, 1LL));
    }
    counts.known_points = counts.known_cells = true;
  }
  return counts;
}

}  // namespace

VtkXmlFile scan_vtk_xml(const std::string& path, const std::string& expected_type,
                        const std::string& what) {
  VtkXmlFile file;
  file.path = path;
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) fail(ExitCode::invalid_input, "{}: cannot open {} (missing or unreadable)", path, what);
  file.file_size = static_cast<uint64_t>(in.tellg());
  if (file.file_size == 0) fail(ExitCode::invalid_input, "{}: {} is an empty file", path, what);

  std::string text = read_range(in, 0, std::min(file.file_size, kFirstRead));
  std::vector<std::string> open;
  std::vector<int> open_lines;
  while (true) {
    file.tags.clear();
    file.has_appended = false;
    MarkupParser parser(text, file);
    const bool complete = parser.run();
    if (complete || text.size() >= file.file_size) {
      if (!complete)
        fail(ExitCode::invalid_input, "{}: {} is truncated (the markup ends inside a tag)", path,
             what);
      open = parser.open();
      open_lines = parser.open_lines();
      break;
    }
    text = read_range(in, 0, file.file_size);
  }
  if (file.tags.empty() || file.tags.front().name != "VTKFile")
    fail(ExitCode::invalid_input, "{}: {} is not a VTK XML file (no <VTKFile> element)", path,
         what);
  const XmlTag& root = file.tags.front();
  file.type = root.require("type", path);
  if (!expected_type.empty() && file.type != expected_type)
    fail(ExitCode::invalid_input, "{}: {} has dataset type '{}', expected '{}'", path, what,
         file.type, expected_type);
  if (const std::string* header = root.find("header_type")) {
    if (*header == "UInt64")
      file.header_bytes = 8;
    else if (*header != "UInt32")
      fail(ExitCode::invalid_input, "{}:{}: unknown header_type '{}'", path, root.line, *header);
  }
  if (const std::string* compressor = root.find("compressor")) {
    file.compressed = true;
    file.compressor = *compressor;
  }
  if (const std::string* order = root.find("byte_order"))
    file.little_endian = *order != "BigEndian";

  if (file.has_appended) {
    const XmlTag& appended = file.tags.back();
    file.appended_encoding = appended.find("encoding") ? *appended.find("encoding") : "base64";
    // The closing tags sit after the data: look for them in the file's tail.
    const uint64_t tail_size = std::min<uint64_t>(file.file_size - file.appended_begin, 4096);
    const std::string tail = read_range(in, file.file_size - tail_size, tail_size);
    const size_t close = tail.rfind("</AppendedData>");
    if (close == std::string::npos || tail.find("</VTKFile>", close) == std::string::npos)
      fail(ExitCode::invalid_input,
           "{}: {} is truncated (no closing </AppendedData> and </VTKFile> after the appended "
           "data; {} bytes)",
           path, what, file.file_size);
    file.appended_end = file.file_size - tail_size + close;
    // The whitespace VTK puts before the closing tag counts as data here: raw binary may end
    // in bytes that look like whitespace, so the bound stays a few bytes loose instead.
  } else if (!open.empty()) {
    fail(ExitCode::invalid_input, "{}: {} is truncated (<{}> opened at line {} is never closed)",
         path, what, open.back(), open_lines.back());
  }
  return file;
}

namespace {

// How far each compressor VTK writes can expand a block: deflate at most 1032:1, LZ4 about
// 255:1; LZMA has no small limit and 16384:1 is taken for it. A block that claims more than
// this of its compressed bytes (plus 64 bytes of slack for tiny blocks) has a corrupt header:
// VTK allocates what the header claims before it decompresses anything.
uint64_t expansion_bound(const std::string& compressor) {
  if (compressor == "vtkZLibDataCompressor") return 1032;
  if (compressor == "vtkLZ4DataCompressor") return 255;
  if (compressor == "vtkLZMADataCompressor") return 16384;
  return 0;
}

// One compressed block of `size` bytes decoded with the file's compressor; "" when the data
// is corrupt (does not decode to exactly `size` bytes).
std::string decompress_block(const std::string& compressor, const std::string& in, uint64_t size) {
  std::string out(static_cast<size_t>(size), '\0');
  if (compressor == "vtkZLibDataCompressor") {
    uLongf got = static_cast<uLongf>(size);
    if (uncompress(reinterpret_cast<Bytef*>(out.data()), &got,
                   reinterpret_cast<const Bytef*>(in.data()),
                   static_cast<uLong>(in.size())) != Z_OK ||
        got != size)
      return {};
  } else if (compressor == "vtkLZ4DataCompressor") {
    if (size > uint64_t(INT32_MAX) || in.size() > size_t(INT32_MAX) ||
        LZ4_decompress_safe(in.data(), out.data(), static_cast<int>(in.size()),
                            static_cast<int>(size)) != static_cast<int>(size))
      return {};
  } else {
    uint64_t memlimit = uint64_t(1) << 30;
    size_t in_pos = 0, out_pos = 0;
    if (lzma_stream_buffer_decode(
            &memlimit, 0, nullptr, reinterpret_cast<const uint8_t*>(in.data()), &in_pos, in.size(),
            reinterpret_cast<uint8_t*>(out.data()), &out_pos, out.size()) != LZMA_OK ||
        out_pos != size)
      return {};
  }
  return out;
}

}  // namespace

void check_vtk_xml_sizes(const VtkXmlFile& file) {
  const std::string& path = file.path;
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ExitCode::invalid_input, "{}: cannot open the file", path);
  const uint64_t ratio = file.compressed ? expansion_bound(file.compressor) : 0;
  if (file.compressed && ratio == 0)
    fail(ExitCode::invalid_input,
         "{}: unknown compressor '{}' (VTK writes vtkZLibDataCompressor, vtkLZ4DataCompressor "
         "and vtkLZMADataCompressor)",
         path, file.compressor);
  PieceCounts counts;
  std::string section;
  // VTK sizes a piece's connectivity by the last value of its cell offsets, before it reads
  // the connectivity: that value must not exceed the entries the connectivity holds.
  struct CellArrays {
    bool have_connectivity = false, have_last_offset = false;
    uint64_t connectivity = 0, last_offset = 0;
    std::string offsets_where;
  } cells;
  for (size_t t = 0; t < file.tags.size(); ++t) {
    const XmlTag& tag = file.tags[t];
    if (tag.closing) {
      if (tag.name == section) section.clear();
      if (tag.name == "Piece") {
        if (cells.have_connectivity && cells.have_last_offset &&
            cells.last_offset > cells.connectivity)
          fail(ExitCode::invalid_input,
               "{}: its last offset is {}, but the connectivity holds {} entries (declared "
               "counts and data disagree)",
               cells.offsets_where, cells.last_offset, cells.connectivity);
        cells = CellArrays{};
      }
      continue;
    }
    if (tag.name == "Piece") {
      counts = piece_counts(tag, path);
      continue;
    }
    if (tag.name != "DataArray") {
      if (!tag.self_closing) section = tag.name;
      continue;
    }
    const std::string array_name = tag.find("Name") ? *tag.find("Name") : std::string("?");
    const std::string where = fmt::format("{}:{}: DataArray '{}'", path, tag.line, array_name);
    // VTK reads a DataArray with an `offset` from the appended data whatever its `format` says
    // (or when it has none: a fuzzing finding, where the pre-scan took such an array for ASCII and
    // VTK then allocated what its compression header claimed).
    const std::string format = tag.find("offset")   ? std::string("appended")
                               : tag.find("format") ? *tag.find("format")
                                                    : std::string("ascii");

    // Expected bytes: tuples implied by the section times components times the type's size.
    const std::string type = tag.find("type") ? *tag.find("type") : "?";
    const int type_size = vtk_xml_type_size(type);
    // VTK's reader goes on past an array of a type it cannot create (a fuzzed file then made
    // it allocate 7.5 GB for a block list): only the numeric types, strings and bits pass.
    if (type_size == 0 && type != "String" && type != "Bit")
      fail(ExitCode::invalid_input, "{}: type '{}' is not a VTK XML data type", where, type);
    uint64_t components = 1;
    if (const std::string* nc = tag.find("NumberOfComponents"))
      if (!parse_u64(*nc, components) || components == 0 || components > 1024)
        fail(ExitCode::invalid_input, "{}: NumberOfComponents '{}' is implausible", where, *nc);
    bool known = false;
    uint64_t tuples = 0;
    if (const std::string* nt = tag.find("NumberOfTuples")) {
      known = parse_u64(*nt, tuples);
    } else if ((section == "Points" || section == "PointData") && counts.known_points) {
      known = true;
      tuples = counts.points;
    } else if (section == "CellData" && counts.known_cells) {
      known = true;
      tuples = counts.cells;
    } else if (section == "Cells" && array_name == "types" && counts.known_cells) {
      known = true;
      tuples = counts.cells;
    }
    // Saturated products: a count this large is refused below, and never wraps.
    constexpr uint64_t kHuge = uint64_t(1) << 62;
    const uint64_t values = tuples > kHuge / components ? kHuge : tuples * components;
    const uint64_t expected =
        values > kHuge / 8 ? kHuge : values * static_cast<uint64_t>(std::max(type_size, 0));

    // Inline data runs from the end of the DataArray tag to the next tag (its closing tag, or
    // an InformationKey VTK writes after the data).
    const uint64_t inline_begin = tag.end;
    const uint64_t inline_end = tag.self_closing           ? tag.end
                                : t + 1 < file.tags.size() ? file.tags[t + 1].begin
                                                           : file.file_size;
    if (format == "ascii") {
      // VTK sizes the array from the declared counts before it parses the text; each value
      // takes at least one character and a separator.
      const uint64_t chars = inline_end > inline_begin ? inline_end - inline_begin : 0;
      if (known && values > chars / 2 + 1)
        fail(ExitCode::invalid_input,
             "{}: declares {} values ({} tuples of {}), but its {} characters of text hold at "
             "most {} (declared counts and data disagree)",
             where, values, tuples, components, chars, chars / 2 + 1);
      continue;
    }
    if (format != "appended" && format != "binary")
      fail(ExitCode::invalid_input, "{}: unknown format '{}' (ascii, binary or appended)", where,
           format);

    // The array's stored bytes: appended ones from its offset to the end of the appended data
    // (raw or base64); inline ones base64, whitespace removed.
    bool base64 = true;
    uint64_t available = 0, start = 0;
    std::string inline_text;
    if (format == "appended") {
      if (!file.has_appended)
        fail(ExitCode::invalid_input, "{} is appended but the file has no <AppendedData>", where);
      uint64_t offset = 0;
      if (!parse_u64(tag.require("offset", path), offset))
        fail(ExitCode::invalid_input, "{}: offset '{}' is not a count", where, *tag.find("offset"));
      const uint64_t data_size = file.appended_end - file.appended_begin;
      if (offset >= data_size)
        fail(ExitCode::invalid_input,
             "{}: offset {} lies past the end of the appended data ({} bytes); the file is "
             "truncated",
             where, offset, data_size);
      base64 = file.appended_encoding != "raw";
      available = data_size - offset;
      start = file.appended_begin + offset;
    } else {
      const std::string raw =
          inline_end > inline_begin ? read_range(in, inline_begin, inline_end - inline_begin) : "";
      for (char c : raw)
        if (!std::isspace(static_cast<unsigned char>(c))) inline_text += c;
      available = inline_text.size();
    }
    // What the stored bytes decode to: base64 holds 3 bytes in 4 characters. VTK encodes a
    // compressed array's header as base64 of its own, and an uncompressed one in one stream
    // with its data; either way the header decodes from the first characters, and the data
    // need at least `capacity` (the one-stream reading) to be present.
    const uint64_t capacity = base64 ? available / 4 * 3 : available;
    const uint64_t hb = static_cast<uint64_t>(file.header_bytes);
    auto words = [&](uint64_t count) {
      const uint64_t size = base64 ? (count * hb + 2) / 3 * 4 : count * hb;
      if (size > available)
        fail(ExitCode::invalid_input,
             "{}: its header ({} words of {} bytes) runs past the end of its data ({} bytes "
             "stored); the file is truncated or corrupt",
             where, count, hb, available);
      const std::string bytes = format == "appended"
                                    ? read_range(in, start, size)
                                    : inline_text.substr(0, static_cast<size_t>(size));
      return base64 ? decode_base64(bytes, where) : bytes;
    };
    auto word = [&](const std::string& bytes, uint64_t index) {
      return read_word(bytes, static_cast<size_t>(index * hb), file.header_bytes,
                       file.little_endian);
    };
    // Bytes [from, from + count) of the stream that starts at stored byte `stream` (base64: 3
    // bytes in each 4 characters from there); the caller has checked they are present.
    auto stream_bytes = [&](uint64_t stream, uint64_t from, uint64_t count) {
      const uint64_t first = base64 ? stream + from / 3 * 4 : stream + from;
      const uint64_t size = base64 ? ((from % 3 + count + 2) / 3) * 4 : count;
      if (first > available || size > available - first)
        fail(ExitCode::invalid_input, "{}: its data run past the end of the file", where);
      const std::string bytes =
          format == "appended"
              ? read_range(in, start + first, size)
              : inline_text.substr(static_cast<size_t>(first), static_cast<size_t>(size));
      if (!base64) return bytes;
      return decode_base64(bytes, where)
          .substr(static_cast<size_t>(from % 3), static_cast<size_t>(count));
    };
    const bool offsets = section == "Cells" && array_name == "offsets" && type_size >= 4;
    auto last_value = [&](const std::string& bytes) {
      if (bytes.size() < static_cast<size_t>(type_size))
        fail(ExitCode::invalid_input, "{}: its data end inside a value", where);
      return read_word(bytes, bytes.size() - static_cast<size_t>(type_size), type_size,
                       file.little_endian);
    };
    uint64_t uncompressed = 0;
    if (!file.compressed) {
      uncompressed = word(words(1), 0);
      if (uncompressed > capacity - hb)
        fail(ExitCode::invalid_input,
             "{}: its header declares {} bytes of data, but only {} are present; the file is "
             "truncated or the header corrupt",
             where, uncompressed, capacity - hb);
      // An uncompressed array is one stream, header and data.
      if (offsets && uncompressed >= uint64_t(type_size)) {
        cells.last_offset = last_value(
            stream_bytes(0, hb + uncompressed - uint64_t(type_size), uint64_t(type_size)));
        cells.have_last_offset = true;
        cells.offsets_where = where;
      }
    } else {
      const std::string head = words(3);
      const uint64_t blocks = word(head, 0), block_size = word(head, 1), last_size = word(head, 2);
      if (blocks > capacity / hb - 3 || block_size > (uint64_t(1) << 32) ||
          last_size > block_size || (blocks == 0 && last_size != 0))
        fail(ExitCode::invalid_input,
             "{}: corrupt compression header ({} blocks of {} bytes, last {} bytes, in {} bytes "
             "of data)",
             where, blocks, block_size, last_size, capacity);
      const std::string sizes = words(3 + blocks);
      const uint64_t header_size = (3 + blocks) * hb;
      uint64_t compressed_total = 0;
      for (uint64_t b = 0; b < blocks; ++b) {
        const uint64_t compressed = word(sizes, 3 + b);
        const uint64_t size = b + 1 < blocks || last_size == 0 ? block_size : last_size;
        if (compressed > capacity - header_size - compressed_total)
          fail(ExitCode::invalid_input,
               "{}: its {} compressed blocks need more bytes than the {} present (block {} "
               "declares {} compressed bytes); the file is truncated or the header corrupt",
               where, blocks, capacity - header_size, b, compressed);
        if (size > ratio * compressed + 64)
          fail(ExitCode::invalid_input,
               "{}: block {} declares {} uncompressed bytes from {} compressed ones, more than "
               "{} can expand to (a corrupt compression header)",
               where, b, size, compressed, file.compressor);
        compressed_total += compressed;
        uncompressed += size;
      }
      // The last block, decompressed: a compressed array's header is stored (base64: encoded)
      // apart from its blocks.
      if (offsets && blocks > 0) {
        const uint64_t last_compressed = word(sizes, 3 + blocks - 1);
        const uint64_t size = last_size == 0 ? block_size : last_size;
        if (size % uint64_t(type_size) != 0)
          fail(ExitCode::invalid_input,
               "{}: its last block of {} bytes does not hold whole values (corrupt header)", where,
               size);
        const uint64_t stream = base64 ? (header_size + 2) / 3 * 4 : header_size;
        const std::string block = decompress_block(
            file.compressor,
            stream_bytes(stream, compressed_total - last_compressed, last_compressed), size);
        if (block.empty() && size > 0)
          fail(ExitCode::invalid_input,
               "{}: its last compressed block does not decompress to the {} bytes its header "
               "declares (corrupt data)",
               where, size);
        if (size > 0) {
          cells.last_offset = last_value(block);
          cells.have_last_offset = true;
          cells.offsets_where = where;
        }
      }
    }
    if (section == "Cells" && array_name == "connectivity" && type_size > 0) {
      cells.connectivity = uncompressed / uint64_t(type_size);
      cells.have_connectivity = true;
    }
    if (known && type_size > 0 && uncompressed != expected)
      fail(ExitCode::invalid_input,
           "{}: holds {} bytes, but {} tuples of {} {} values need {} bytes (declared counts and "
           "data disagree)",
           where, uncompressed, tuples, components, type, expected);
  }
}

}  // namespace hv
