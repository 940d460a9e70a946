#include "import/vtk_xml_scan.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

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
  file.compressed = root.find("compressor") != nullptr;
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

void check_vtk_xml_sizes(const VtkXmlFile& file) {
  const std::string& path = file.path;
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ExitCode::invalid_input, "{}: cannot open the file", path);
  PieceCounts counts;
  std::string section;
  for (const XmlTag& tag : file.tags) {
    if (tag.closing) {
      if (tag.name == section) section.clear();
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
    const std::string format = tag.find("format") ? *tag.find("format") : "ascii";
    if (format != "appended") continue;  // inline data ends before its closing tag (checked)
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
    const bool base64 = file.appended_encoding != "raw";

    // Expected bytes: tuples implied by the section times components times the type's size.
    const int type_size = vtk_xml_type_size(tag.find("type") ? *tag.find("type") : "");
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
    const uint64_t expected = tuples * components * static_cast<uint64_t>(type_size);

    // Header words, raw or base64 (VTK encodes a block's header as one base64 unit, so its
    // first bytes decode from the first characters either way). Sizes are in stored bytes:
    // base64 stores 4 characters per 3 bytes.
    const uint64_t hb = static_cast<uint64_t>(file.header_bytes);
    const uint64_t at = file.appended_begin + offset;
    auto stored = [&](uint64_t bytes) { return base64 ? (bytes + 2) / 3 * 4 : bytes; };
    auto header_bytes = [&](uint64_t count) {
      const uint64_t size = stored(count * hb);
      if (offset + size > data_size)
        fail(ExitCode::invalid_input,
             "{}: its header ({} bytes at offset {}) runs past the end of the appended data ({} "
             "bytes); the file is truncated or corrupt",
             where, size, offset, data_size);
      const std::string raw = read_range(in, at, size);
      return base64 ? decode_base64(raw, where) : raw;
    };
    auto need = [&](uint64_t bytes, const char* part) {
      if (offset + bytes > data_size)
        fail(ExitCode::invalid_input,
             "{}: its {} ({} bytes at offset {}) runs past the end of the appended data ({} "
             "bytes); the file is truncated or corrupt",
             where, part, bytes, offset, data_size);
    };
    uint64_t uncompressed = 0;
    if (!file.compressed) {
      uncompressed = read_word(header_bytes(1), 0, file.header_bytes, file.little_endian);
      need(base64 ? stored(hb) + uncompressed / 3 * 4 : hb + uncompressed, "data");
    } else {
      const std::string head = header_bytes(3);
      const uint64_t blocks = read_word(head, 0, file.header_bytes, file.little_endian);
      const uint64_t block_size = read_word(head, hb, file.header_bytes, file.little_endian);
      const uint64_t last_size = read_word(head, 2 * hb, file.header_bytes, file.little_endian);
      if (blocks > data_size / hb || block_size > (uint64_t(1) << 32) || last_size > block_size)
        fail(ExitCode::invalid_input,
             "{}: corrupt compression header ({} blocks of {} bytes, last {} bytes)", where, blocks,
             block_size, last_size);
      const std::string sizes = header_bytes(3 + blocks);
      uint64_t compressed_total = 0;
      for (uint64_t b = 0; b < blocks; ++b)
        compressed_total += read_word(sizes, static_cast<size_t>((3 + b) * hb), file.header_bytes,
                                      file.little_endian);
      need(stored((3 + blocks) * hb) + (base64 ? compressed_total / 3 * 4 : compressed_total),
           "compressed data");
      uncompressed =
          blocks == 0 ? 0 : (blocks - 1) * block_size + (last_size ? last_size : block_size);
      // zlib and lz4 expand at most about 1000:1; a larger claim is a corrupt header.
      if (!known && uncompressed > 1100 * compressed_total + block_size)
        fail(ExitCode::invalid_input,
             "{}: declares {} uncompressed bytes from {} compressed ones (corrupt header)", where,
             uncompressed, compressed_total);
    }
    if (known && type_size > 0 && uncompressed != expected)
      fail(ExitCode::invalid_input,
           "{}: holds {} bytes, but {} tuples of {} {} values need {} bytes (declared counts and "
           "data disagree)",
           where, uncompressed, tuples, components, tag.find("type") ? *tag.find("type") : "?",
           expected);
  }
}

}  // namespace hv
